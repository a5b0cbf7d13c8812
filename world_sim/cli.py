"""Subcommands of this package for the `anchoring` CLI (see anchoring/cli.py)."""

from __future__ import annotations

import argparse
import sys


def _parse_rate(text: str) -> float | str:
    if text == "max":
        return "max"
    try:
        rate = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--rate: a real-time factor > 0 or 'max', not {text!r}") from None
    if not 0.0 < rate <= 1000.0:
        raise argparse.ArgumentTypeError(f"--rate: a real-time factor in (0, 1000] or 'max', not {text!r}")
    return rate


def _world(args: argparse.Namespace) -> int:
    from world_sim.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as error:
        print(error, file=sys.stderr)
        return 2
    if args.snapshot:
        from world_sim.sim import World
        from world_sim.snapshot import write_snapshot

        with World.from_scenario(scenario, args.seed) as world:
            path = write_snapshot(world, args.snapshot)
        print(f"wrote {path}")
        return 0
    try:
        from world_sim.node import run_world_process
    except ImportError as error:  # pragma: no cover - only while the node is missing
        print(f"the world process is not available: {error}", file=sys.stderr)
        return 2
    return run_world_process(scenario, args)


def register(registry) -> None:
    """Add `anchoring world` (`bench world` is in lab/benches)."""
    parser = registry.add("world", "run the world simulator (or render a scenario overview with --snapshot)", _world)
    parser.add_argument("--scenario", required=True, help="scenario YAML file (docs/scenarios.md)")
    parser.add_argument("--snapshot", metavar="PNG", help="write an overview image and exit (no bus)")
    parser.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    parser.add_argument(
        "--rate", type=_parse_rate, default=None, help="real-time factor, or 'max' (default: the scenario's)"
    )
    parser.add_argument(
        "--lockstep",
        default="auto",
        help="agent ids the clock waits for, comma-separated; 'auto' (both robots, once present) or 'none'",
    )
    parser.add_argument(
        "--wait-for",
        default="",
        metavar="IDS",
        help="agent ids whose presence the first tick waits for, comma-separated",
    )
    parser.add_argument(
        "--start",
        choices=["first-task", "now"],
        default="first-task",
        help="publish tick 0 when the first task (or link message) to an agent is seen, so the session "
        "does not depend on when its operator connects (default), or at once (P-4.14)",
    )
    parser.add_argument("--max-sim-s", type=float, default=None, help="stop after this much simulation time")
    try:
        from protocol.bus_config import add_bus_arguments
    except ImportError:  # pragma: no cover
        pass
    else:
        add_bus_arguments(parser)
