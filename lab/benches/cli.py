"""The `anchoring bench TARGET` commands (see anchoring/cli.py): speed and accuracy
benchmarks, each measured against a baseline in the same run.

- ``bench bus``: round trip and throughput of the Bus + codec against raw Zenoh (bus.py);
- ``bench world``: camera frame cost and real-time factor of the world simulator (world.py);
- ``bench planning``: the planners against the naive per-cell A* (planning.py);
- ``bench detector``: the GA detector's AP, localization error and speed
  (lab/gesturer_training/render.py);
- ``bench gesturer``: executed pointing error per symbol, checked against truth (gesturer.py);
- ``bench perception``: the observer's gesture pipeline speed, selection accuracy and object
  re-identification (perception.py);
- ``bench view``: the live Foxglove view's throughput, added lag and cost to the demo (view.py).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def _print_table(result: dict, width: int) -> None:
    for key, value in result.items():
        print(f"{key:>{width}}: {value}")


def _bench_bus(args: argparse.Namespace) -> int:
    from lab.benches.bus import run_bench_bus

    result = run_bench_bus(round_trips=args.round_trips, flood_messages=args.flood)
    if args.json:
        print(json.dumps(result))
    else:
        _print_table(result, 26)
    return 0


def _bench_world(args: argparse.Namespace) -> int:
    from lab.benches.world import DEMO_SCENARIO, run_bench

    progress = (lambda _msg: None) if args.json else (lambda msg: print(msg, file=sys.stderr))
    results = run_bench(
        Path(args.scenario) if args.scenario else DEMO_SCENARIO, sim_seconds=args.sim_seconds, progress=progress
    )
    if args.json:
        print(json.dumps(results))
    else:
        _print_table(results, 26)
    return 0


def _bench_planning(args: argparse.Namespace) -> int:
    from lab.benches.planning import print_progress, run_benchmark
    from lab.figures.planning import default_scenario_dir

    scenario_dir = Path(args.scenario_dir) if args.scenario_dir else default_scenario_dir()
    result = run_benchmark(scenario_dir, args.naive_cells, progress=(lambda s: None) if args.json else print_progress)
    if args.json:
        print(json.dumps(result))
    else:
        width = max(len(k) for k in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    return 0


def _bench_detector(args: argparse.Namespace) -> int:
    from agents.gesturer.perception.model import ModelFileError, shipped_models_dir
    from lab.gesturer_training.render import BenchPlan, run_benchmark
    from world_sim.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario)
        log = (lambda line: None) if args.json else (lambda line: print(line, file=sys.stderr, flush=True))
        result = run_benchmark(
            scenario,
            args.models or str(shipped_models_dir()),
            BenchPlan(test_images=args.images, seed=args.seed),
            log=log,
            figure=args.figure,
        )
    except (ScenarioError, ModelFileError) as error:
        print(error, file=sys.stderr)
        return 2
    print(json.dumps(result, indent=None if args.json else 2))
    return 0


def _bench_gesturer(args: argparse.Namespace) -> int:
    from agents.gesturer.perception.model import ModelFileError, load_models
    from agents.gesturer.settings import SettingsError, load_settings
    from lab.benches.gesturer import BenchPlan, run_gesture_benchmark
    from world_sim.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario)
        settings = load_settings(args.config, os.environ)
        models = load_models(settings.model_dir, settings.known_symbols)
    except (ScenarioError, SettingsError, ModelFileError) as error:
        print(f"bench gesturer: {error}", file=sys.stderr)
        return 2
    symbols = tuple(s.strip() for s in args.symbols.split(",") if s.strip()) if args.symbols else None
    log = (lambda line: None) if args.json else (lambda line: print(line, file=sys.stderr, flush=True))
    result = run_gesture_benchmark(scenario, settings, models, BenchPlan(symbols=symbols, seed=args.seed), log)
    print(json.dumps(result, indent=None if args.json else 2))
    return 0


def _bench_perception(args: argparse.Namespace) -> int:
    from lab.benches.perception import run_bench

    result = run_bench(
        trials=args.trials, views=args.views, workers=args.workers, repeats=args.repeats, progress=not args.json
    )
    if args.json:
        print(json.dumps(result))
    else:
        _print_table(result, 28)
    return 0


def _bench_view(args: argparse.Namespace) -> int:
    from lab.benches.view import run_bench_view

    result = run_bench_view(messages=args.messages, rate_hz=args.rate_hz, demo_runs=args.demo_runs)
    print(json.dumps(result, indent=None if args.json else 2))
    return 0


def register(registry) -> None:
    """Add every ``bench`` target."""
    bus = registry.add_bench("bus", "round trip and throughput of Bus + codec vs raw Zenoh, two processes", _bench_bus)
    bus.add_argument("--round-trips", type=int, default=2000)
    bus.add_argument("--flood", type=int, default=20_000, help="messages in the one-way throughput run")

    world = registry.add_bench("world", "camera frame cost and real-time factor of the world simulator", _bench_world)
    world.add_argument("--scenario", default=None, help="scenario YAML (default: scenarios/demo.yaml)")
    world.add_argument("--sim-seconds", type=float, default=60.0, help="simulated seconds for the real-time factor")

    planning = registry.add_bench(
        "planning", "GA/OA planning, FOV table and GP fit against per-cell A*", _bench_planning
    )
    planning.add_argument("--scenario-dir", help="folder with the paper_*.yaml scenarios")
    planning.add_argument(
        "--naive-cells",
        type=int,
        default=400,
        help="measure the naive per-cell A* on this many seeded random cells and extrapolate to all "
        "(default 400 of 1600; 1600 or more measures every cell, about a minute)",
    )

    detector = registry.add_bench(
        "detector", "detector AP, localization error and speed on a held-out rendered set", _bench_detector
    )
    detector.add_argument("--scenario", default="scenarios/demo.yaml")
    detector.add_argument("--models", default=None, help="model directory (default: the shipped models)")
    detector.add_argument("--images", type=int, default=200, help="held-out test images")
    detector.add_argument("--seed", type=int, default=12345, help="test-set seed (training uses other streams)")
    detector.add_argument("--figure", default=None, help="also write a PNG of detections on test images")

    gesturer = registry.add_bench(
        "gesturer", "executed pointing error per symbol (world + GA in-process, checked against truth)", _bench_gesturer
    )
    gesturer.add_argument("--scenario", default="scenarios/demo.yaml")
    gesturer.add_argument("--config", type=Path, help="gesturer settings file")
    gesturer.add_argument("--symbols", help="comma-separated symbols (default: the scenario's known symbols)")
    gesturer.add_argument("--seed", type=int, default=None, help="world seed (default: the scenario's)")

    perception = registry.add_bench(
        "perception",
        "observer perception: gesture ms per frame, selection accuracy, re-identification",
        _bench_perception,
    )
    perception.add_argument("--trials", type=int, default=448, help="calibration trials for selection accuracy")
    perception.add_argument("--views", type=int, default=60, help="object views (models) and as many new views")
    perception.add_argument("--workers", type=int, default=2)
    perception.add_argument("--repeats", type=int, default=30, help="timed repetitions per frame size")

    view = registry.add_bench(
        "view", "the live view: messages/s bridged, added lag, the demo's wall time with and without it", _bench_view
    )
    view.add_argument("--messages", type=int, default=2000, help="messages in the paced run (twice that flooded)")
    view.add_argument("--rate-hz", type=float, default=500.0, help="rate of the paced run")
    view.add_argument("--demo-runs", type=int, default=3, help="demo runs with and without --view each (0: none)")
