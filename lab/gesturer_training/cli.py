"""`anchoring train-detector --scenario S --out DIR` (see anchoring/cli.py): render, train and
write the GA's detector models (``--colour-only MODELS`` fits only the colour stage onto
existing HOG stages). `anchoring train-shape-stage --models DIR --out DIR` fits the shape
stage onto existing models. ``anchoring bench detector`` is in lab/benches/cli.py.
"""

from __future__ import annotations

import argparse
import json
import sys


def _train(args: argparse.Namespace) -> int:
    from agents.gesturer.perception.model import ModelFileError
    from lab.gesturer_training.render import TrainPlan, train_models
    from world_sim.scenario import ScenarioError, load_scenario

    if args.look_alikes < 0:
        print(f"train-detector: --look-alikes must be 0 or more, not {args.look_alikes}", file=sys.stderr)
        return 2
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
        look_alikes_per_class=args.look_alikes,
    )
    try:
        summary = train_models(scenario, args.out, plan, log=lambda line: print(line, file=sys.stderr, flush=True))
    except (ValueError, ModelFileError) as error:
        print(f"train-detector: {error}", file=sys.stderr)
        return 2
    print(json.dumps(summary, indent=2))
    return 0


def _train_shape(args: argparse.Namespace) -> int:
    from agents.gesturer.perception.model import ModelFileError
    from lab.gesturer_training.shape_training import ShapePlan, train_shape_stages

    try:
        plan = ShapePlan(layouts=args.layouts, first_seed=args.first_seed, views=args.views)
        summary = train_shape_stages(
            args.models, args.out, plan, log=lambda line: print(line, file=sys.stderr, flush=True)
        )
    except (ValueError, ModelFileError) as error:
        print(f"train-shape-stage: {error}", file=sys.stderr)
        return 2
    print(json.dumps(summary, indent=2))
    return 0


def register(registry) -> None:
    """Add ``train-detector`` and ``train-shape-stage``."""
    shape = registry.add(
        "train-shape-stage",
        "fit the shape stage (object against look-alikes) onto the GA's detector models",
        _train_shape,
    )
    shape.add_argument("--models", required=True, help="directory of the <symbol>.npz model files to start from")
    shape.add_argument("--out", required=True, help="directory for the model files with their shape stages")
    shape.add_argument(
        "--layouts", type=int, default=400, help="generated similar-colour layouts rendered (default 400)"
    )
    shape.add_argument(
        "--first-seed", type=int, default=3000, help="the layouts' first seed (default 3000: no bench or campaign's)"
    )
    shape.add_argument("--views", type=int, default=10, help="GA views per layout (default 10)")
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
        "--look-alikes",
        type=int,
        default=0,
        metavar="N",
        help="N look-alikes per known object (its colour, another shape) in the HOG training renders,"
        " as hard negatives (default 0)",
    )
    train.add_argument(
        "--colour-only",
        default=None,
        metavar="DIR",
        help="no HOG training: fit only the colour stage onto the HOG stages of DIR's model files "
        "(format 1 or 2, e.g. the shipped ones) and write complete models to --out",
    )
