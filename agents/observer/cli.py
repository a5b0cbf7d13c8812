"""Subcommands of the observer package for the `anchoring` CLI (see anchoring/cli.py).

- ``anchoring calibrate --out DATA``: the perception calibration (gesture-detection trials,
  the detection GP, the object-model study) and the model files the observer ships.
- ``anchoring bench perception [--json]``: gesture pipeline speed, selection accuracy and
  object re-identification.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

DEMO_SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"


def _calibrate(args: argparse.Namespace) -> int:
    from agents.observer.calibration.run import CalibrationSettings, calibrate
    from agents.observer.perception.params import MODELS_DIR

    if args.trials_per_cell < 1 or args.workers < 1:
        print("calibrate: --trials-per-cell and --workers must be at least 1")
        return 2
    if not args.scenario.exists():
        print(f"calibrate: scenario file {args.scenario} not found")
        return 2
    settings = CalibrationSettings(
        out_dir=args.out,
        scenario=args.scenario,
        seed=args.seed,
        workers=args.workers,
        size_px=(args.width, args.height),
        trials_per_cell=args.trials_per_cell,
        study_views=args.views,
        test_views=args.test_views,
        gesture=not args.skip_gesture,
        objects=not args.skip_objects,
        install_dir=None if args.no_install else (args.models_dir or MODELS_DIR),
    )
    summary = calibrate(settings)
    print(json.dumps(summary, indent=2))
    return 0


def _bench(args: argparse.Namespace) -> int:
    from agents.observer.calibration.bench import run_bench

    result = run_bench(
        trials=args.trials, views=args.views, workers=args.workers, repeats=args.repeats, progress=not args.json
    )
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>28}: {value}")
    return 0


def register(registry) -> None:
    """Add ``calibrate`` and ``bench perception``."""
    parser = registry.add(
        "calibrate",
        "observer perception calibration: gesture-detection trials and GP, object-model bins and theta",
        _calibrate,
    )
    parser.add_argument("--out", type=Path, required=True, help="directory for data, models and figures")
    parser.add_argument("--scenario", type=Path, default=DEMO_SCENARIO, help="scenario file (default: the demo)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2, help="processes, one simulator each")
    parser.add_argument("--trials-per-cell", type=int, default=10, help="trials per distance, direction and arm")
    parser.add_argument("--views", type=int, default=200, help="object views for the bins and theta study")
    parser.add_argument("--test-views", type=int, default=100, help="new object views for precision and recall")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--skip-gesture", action="store_true", help="leave out the gesture experiment")
    parser.add_argument("--skip-objects", action="store_true", help="leave out the object-model study")
    parser.add_argument("--models-dir", type=Path, default=None, help="where to install the model files")
    parser.add_argument("--no-install", action="store_true", help="write to --out only")

    bench = registry.add_bench(
        "perception", "observer perception: gesture ms per frame, selection accuracy, re-identification", _bench
    )
    bench.add_argument("--trials", type=int, default=448, help="calibration trials for selection accuracy")
    bench.add_argument("--views", type=int, default=60, help="object views (models) and as many new views")
    bench.add_argument("--workers", type=int, default=2)
    bench.add_argument("--repeats", type=int, default=30, help="timed repetitions per frame size")
