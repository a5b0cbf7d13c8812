"""Subcommands of this package for the `anchoring` CLI (see anchoring/cli.py).

- ``anchoring train-detector --scenario S --out DIR``: render, train and write detector models
  (``--colour-only MODELS`` fits only the colour stage onto existing HOG stages).
- ``anchoring bench detector [--json]``: AP, localization error and speed on a held-out set.
"""

from __future__ import annotations

import argparse
import json
import sys


def _train(args: argparse.Namespace) -> int:
    from agents.gesturer.perception.model import ModelFileError
    from agents.gesturer.training_render import TrainPlan, train_models
    from world_sim.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as error:
        print(error, file=sys.stderr)
        return 2
    plan = TrainPlan(
        train_images=args.train_images,
        validation_images=args.validation_images,
        seed=args.seed,
        workers=args.workers,
        symbols=tuple(args.symbols.split(",")) if args.symbols else None,
        svm_c=args.svm_c,
        colour_images=args.colour_images,
        colour_only_from=args.colour_only,
    )
    try:
        summary = train_models(scenario, args.out, plan, log=lambda line: print(line, file=sys.stderr, flush=True))
    except (ValueError, ModelFileError) as error:
        print(f"train-detector: {error}", file=sys.stderr)
        return 2
    print(json.dumps(summary, indent=2))
    return 0


def _bench(args: argparse.Namespace) -> int:
    from agents.gesturer.perception.model import ModelFileError
    from agents.gesturer.training_render import BenchPlan, run_benchmark
    from world_sim.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario)
        log = (lambda line: None) if args.json else (lambda line: print(line, file=sys.stderr, flush=True))
        result = run_benchmark(
            scenario, args.models, BenchPlan(test_images=args.images, seed=args.seed), log=log, figure=args.figure
        )
    except (ScenarioError, ModelFileError) as error:
        print(error, file=sys.stderr)
        return 2
    print(json.dumps(result, indent=None if args.json else 2))
    return 0


def register(registry) -> None:
    """Add ``train-detector`` and ``bench detector``."""
    from pathlib import Path

    shipped = str(Path(__file__).resolve().parent / "models")
    train = registry.add(
        "train-detector", "render a scenario's known objects and train the GA's detector models", _train
    )
    train.add_argument("--scenario", required=True, help="scenario YAML whose gesturer.known_symbols are trained")
    train.add_argument("--out", required=True, help="directory for the <symbol>.npz model files")
    train.add_argument(
        "--train-images",
        type=int,
        default=500,
        help="rendered training images (default 500; mirrored copies are added)",
    )
    train.add_argument(
        "--validation-images", type=int, default=300, help="rendered images for threshold calibration (default 300)"
    )
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--workers", type=int, default=2, help="classes trained in parallel processes")
    train.add_argument("--symbols", default=None, help="comma-separated subset of the known symbols (default: all)")
    train.add_argument(
        "--svm-c", type=float, default=None, help="the linear SVM's C (default: TrainingConfig.svm_c, 0.01)"
    )
    train.add_argument(
        "--colour-images", type=int, default=600, help="rendered images the colour stage is fitted on (default 600)"
    )
    train.add_argument(
        "--colour-only",
        default=None,
        metavar="DIR",
        help="no HOG training: fit only the colour stage onto the HOG stages of DIR's model files "
        "(format 1 or 2, e.g. the shipped ones) and write complete models to --out",
    )
    bench = registry.add_bench(
        "detector", "detector AP, localization error and speed on a held-out rendered set", _bench
    )
    bench.add_argument("--scenario", default="scenarios/demo.yaml")
    bench.add_argument("--models", default=shipped, help="model directory (default: the shipped models)")
    bench.add_argument("--images", type=int, default=200, help="held-out test images")
    bench.add_argument("--seed", type=int, default=12345, help="test-set seed (training uses other streams)")
    bench.add_argument("--figure", default=None, help="also write a PNG of detections on test images")
