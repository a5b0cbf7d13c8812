"""Subcommands of this package for the `anchoring` CLI (see anchoring/cli.py).

- ``anchoring figures --out DIR``: the paper's planning figures and figures.json.
- ``anchoring bench planning [--json]``: planner speed against the naive per-cell A*.
- ``anchoring planning synthetic-trials --out CSV``: the labelled synthetic detection dataset.
- ``anchoring planning fit-detection --trials CSV --out MODEL.json``: fit the P(D) GP.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _figures(args: argparse.Namespace) -> int:
    from agents.planning.detection_gp import DetectionModelError, load_detection_model
    from agents.planning.figures import default_detection_model_path, default_scenario_dir, make_figures
    from world_sim.scenario import ScenarioError

    try:
        model_path = Path(args.detection_model) if args.detection_model else default_detection_model_path()
        print(f"[figures] P(D) model: {model_path}", file=sys.stderr)
        model = load_detection_model(model_path)
        scenario_dir = Path(args.scenario_dir) if args.scenario_dir else default_scenario_dir()
        document = make_figures(
            Path(args.out), scenario_dir, model, progress=lambda s: print(f"[figures] {s}", file=sys.stderr, flush=True)
        )
    except (DetectionModelError, ScenarioError, ValueError) as error:
        print(f"anchoring figures: {error}", file=sys.stderr)
        return 1
    print(json.dumps(document["qualitative_checks"], indent=1))
    return 0


def _bench(args: argparse.Namespace) -> int:
    from agents.planning.bench import print_progress, run_benchmark
    from agents.planning.figures import default_scenario_dir

    scenario_dir = Path(args.scenario_dir) if args.scenario_dir else default_scenario_dir()
    result = run_benchmark(scenario_dir, args.naive_cells, progress=(lambda s: None) if args.json else print_progress)
    if args.json:
        print(json.dumps(result))
    else:
        width = max(len(k) for k in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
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
    """Add this package's subcommands and bench targets to the registry."""
    figures = registry.add("figures", "write the paper's planning figures (PNG) and figures.json", _figures)
    figures.add_argument("--out", required=True, help="output directory")
    figures.add_argument("--scenario-dir", help="folder with the paper_*.yaml scenarios (default: the repository's)")
    figures.add_argument(
        "--detection-model",
        help="P(D) model JSON (default: the observer's calibrated model, else the synthetic one)",
    )

    bench = registry.add_bench("planning", "GA/OA planning, FOV table and GP fit against per-cell A*", _bench)
    bench.add_argument("--scenario-dir", help="folder with the paper_*.yaml scenarios")
    bench.add_argument(
        "--naive-cells",
        type=int,
        default=400,
        help="measure the naive per-cell A* on this many seeded random cells and extrapolate to all "
        "(default 400 of 1600; 1600 or more measures every cell, about a minute)",
    )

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
