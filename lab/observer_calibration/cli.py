"""The observer's calibration commands (see anchoring/cli.py).

- ``anchoring calibrate --out DATA``: the perception calibration (gesture-detection trials,
  the detection GP, the object-model study) and the model files the observer ships.
- ``anchoring planning synthetic-trials --out CSV``: the labelled synthetic detection dataset.
- ``anchoring planning fit-detection --trials CSV --out MODEL.json``: fit the P(D) GP.

``anchoring bench perception`` is in lab/benches/cli.py.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

DEMO_SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"


def _calibrate(args: argparse.Namespace) -> int:
    from agents.observer.perception.params import MODELS_DIR
    from lab.observer_calibration.run import CalibrationSettings, calibrate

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


def _synthetic_trials(args: argparse.Namespace) -> int:
    import numpy as np

    from agents.planning.detection_gp import save_trials, synthetic_trials

    trials = synthetic_trials(np.random.default_rng(args.seed))
    save_trials(trials, args.out)
    print(f"wrote {len(trials)} SYNTHETIC trials to {args.out}", file=sys.stderr)
    return 0


def _fit_detection(args: argparse.Namespace) -> int:
    import time

    from agents.planning.detection_gp import DetectionModelError, fit_detection_model, load_trials, save_detection_model

    try:
        trials = load_trials(args.trials)
    except DetectionModelError as error:
        print(f"anchoring planning fit-detection: {error}", file=sys.stderr)
        return 1
    trials = type(trials)(trials.distance_m, trials.direction_rad, trials.arm, trials.success, synthetic=args.synthetic)
    start = time.perf_counter()
    model = fit_detection_model(trials, mirror=not args.no_mirror, source=str(args.trials))
    save_detection_model(model, args.out)
    print(f"fitted {len(trials)} trials in {time.perf_counter() - start:.2f} s; wrote {args.out}", file=sys.stderr)
    return 0


def register(registry) -> None:
    """Add ``calibrate`` and the ``planning`` data tools."""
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

    group = registry.add_group("planning", "planning-model data tools")
    synth = group.add_parser("synthetic-trials", help="write the labelled SYNTHETIC gesture-detection trials (CSV)")
    synth.add_argument("--out", required=True)
    synth.add_argument("--seed", type=int, default=0)
    synth.set_defaults(handler=_synthetic_trials)
    fit = group.add_parser("fit-detection", help="fit the gesture-detection GP from a trials CSV")
    fit.add_argument("--trials", required=True, help="CSV: distance_m,direction_rad,arm,success")
    fit.add_argument("--out", required=True, help="model JSON to write")
    fit.add_argument("--no-mirror", action="store_true", help="fit each arm separately instead of mirroring")
    fit.add_argument("--synthetic", action="store_true", help="mark the model as trained on synthetic data")
    fit.set_defaults(handler=_fit_detection)
