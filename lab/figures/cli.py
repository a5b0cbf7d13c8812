"""`anchoring figures --out DIR` (see anchoring/cli.py): the paper's planning figures and
figures.json (lab/figures/planning.py).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _figures(args: argparse.Namespace) -> int:
    from agents.planning.detection_gp import DetectionModelError, load_detection_model
    from lab.figures.planning import default_detection_model_path, default_scenario_dir, make_figures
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


def register(registry) -> None:
    """Add ``figures``."""
    figures = registry.add("figures", "write the paper's planning figures (PNG) and figures.json", _figures)
    figures.add_argument("--out", required=True, help="output directory")
    figures.add_argument("--scenario-dir", help="folder with the paper_*.yaml scenarios (default: the repository's)")
    figures.add_argument(
        "--detection-model",
        help="P(D) model JSON (default: the observer's calibrated model, else the synthetic one)",
    )
