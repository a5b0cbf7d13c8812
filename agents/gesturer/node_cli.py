"""The `anchoring gesturer` subcommand: run the gesturer agent as its own process.

    anchoring gesturer [--config FILE] [--scenario S | --workspace X0,X1,Y0,Y1] [settings flags]
                       [--mode client --connect tcp/127.0.0.1:7447 ...]

Settings come from defaults < ``--config`` < ``ANCHORING_GESTURER_*`` < flags
(agents/gesturer/settings.py). The planner needs the bounds of the GA's map: the settings'
``workspace_m``, else ``--workspace``, else the workspace of ``--scenario`` (only its bounds
are read, never its objects). SIGINT/SIGTERM end the open conversation and close the session.
"""

from __future__ import annotations

import argparse
import os
import sys


def _workspace(args: argparse.Namespace) -> tuple[float, float, float, float] | None:
    if args.workspace:
        parts = [p.strip() for p in args.workspace.split(",")]
        try:
            values = tuple(float(p) for p in parts)
        except ValueError:
            values = ()
        if len(values) != 4:
            raise ValueError(f"--workspace: expected X_MIN,X_MAX,Y_MIN,Y_MAX in metres, got {args.workspace!r}")
        return values  # type: ignore[return-value]
    if args.scenario:
        from world_sim.scenario import load_scenario

        bounds = load_scenario(args.scenario).workspace
        return (bounds.x_min_m, bounds.x_max_m, bounds.y_min_m, bounds.y_max_m)
    return None


def _run(args: argparse.Namespace) -> int:
    from agents.gesturer.node import GesturerNode, NodeOptions
    from agents.gesturer.perception.model import ModelFileError, load_models
    from agents.gesturer.settings import SettingsError, settings_from_args
    from agents.runtime.serve import serve_node
    from protocol.shutdown import stop_on_signals
    from world_sim.scenario import ScenarioError

    def log(text: str) -> None:
        print(f"gesturer: {text}", file=sys.stderr, flush=True)

    try:
        settings = settings_from_args(args, os.environ)
        scene = settings.scene_params(_workspace(args))
        models = load_models(settings.model_dir, settings.known_symbols)
        options = NodeOptions(positioning_samples=args.positioning_samples)
    except (SettingsError, ScenarioError, ModelFileError, ValueError) as error:
        print(f"gesturer: {error}", file=sys.stderr)
        return 2
    return serve_node(
        settings.bus,
        stop_on_signals(),
        lambda bus: GesturerNode(bus, settings.policy_config(frozenset(models)), models, scene, options, progress=log),
        lambda bus: f"{settings.agent_id} serving symbols {', '.join(sorted(models))}, root {bus.keys.root!r}; ready",
        log,
    )


def _bench(args: argparse.Namespace) -> int:
    import json

    from agents.gesturer.gesture_bench import BenchPlan, run_gesture_benchmark
    from agents.gesturer.perception.model import ModelFileError, load_models
    from agents.gesturer.settings import SettingsError, load_settings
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


def add_gesturer_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of agents/gesturer/settings.add_settings_arguments, spelled out here because
    importing that module (the planner, scipy) at CLI build time would slow `anchoring --help`;
    tests/gesturer_node/test_node_cli.py checks that both parse the same."""
    from pathlib import Path

    from protocol.bus_config import add_bus_arguments

    parser.add_argument("--config", type=Path, help="YAML/JSON file with GesturerSettings fields")
    parser.add_argument("--agent-id", help="this gesturer's agent id (default gesturer)")
    parser.add_argument("--model-dir", type=Path, help="directory of the detector's <symbol>.npz models")
    parser.add_argument("--kappa", type=float, help="vMF concentration of the pointing model (default 65)")
    parser.add_argument("--hold-s", type=float, help="how long the arm holds the pointing pose (sim s)")
    parser.add_argument("--linear-speed", type=float, dest="linear_speed_m_s", help="driving speed, m/s")
    parser.add_argument("--angular-speed", type=float, dest="angular_speed_rad_s", help="turning speed, rad/s")
    parser.add_argument(
        "--planner",
        choices=["expected-time", "max-probability", "stay"],
        help="where to point from (default expected-time; agents/planning/planners.py)",
    )
    add_bus_arguments(parser)


def register(registry) -> None:
    """Add ``anchoring gesturer`` and ``anchoring bench gesturer``."""
    parser = registry.add("gesturer", "run the gesturing agent (GA) process on the bus", _run)
    add_gesturer_arguments(parser)
    parser.add_argument(
        "--scenario", help="scenario YAML whose workspace bounds are the GA's map (objects are not read)"
    )
    parser.add_argument("--workspace", help="X_MIN,X_MAX,Y_MIN,Y_MAX of the GA's map in metres (overrides --scenario)")
    parser.add_argument(
        "--positioning-samples",
        type=int,
        default=8,
        help="positioning readings averaged, standing still, for the GA's own pose (default 8)",
    )
    from pathlib import Path

    bench = registry.add_bench(
        "gesturer", "executed pointing error per symbol (world + GA in-process, checked against truth)", _bench
    )
    bench.add_argument("--scenario", default="scenarios/demo.yaml")
    bench.add_argument("--config", type=Path, help="gesturer settings file")
    bench.add_argument("--symbols", help="comma-separated symbols (default: the scenario's known symbols)")
    bench.add_argument("--seed", type=int, default=None, help="world seed (default: the scenario's)")
