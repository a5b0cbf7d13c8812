"""The `anchoring` command: one entry point, subcommands contributed by each package.

Each module in COMMAND_MODULES exposes ``register(registry)`` and adds its subcommands
(and its ``bench`` targets) to the registry. Registration only builds argparse parsers;
heavy imports happen inside the handlers so that ``anchoring --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from anchoring import package_version

COMMAND_MODULES: tuple[str, ...] = (
    "anchoring.commands",
    "anchoring.operate",
    "anchoring.health",
    "anchoring.security",
    "protocol.cli",
    "world_sim.cli",
    "agents.gesturer.node_cli",
    "agents.observer.node_cli",
    "recordings.cli",
    "conformance.cli",
    "lab.figures.cli",
    "lab.gesturer_training.cli",
    "lab.observer_calibration.cli",
    "lab.benches.cli",
    "lab.families.cli",
    "lab.campaign.cli",
)

Handler = Callable[[argparse.Namespace], int]


@dataclass
class CommandRegistry:
    """Collects subcommands; `bench` targets share one `anchoring bench NAME` parent."""

    subparsers: argparse._SubParsersAction
    bench_subparsers: argparse._SubParsersAction
    names: list[str] = field(default_factory=list)

    def add(self, name: str, help_text: str, handler: Handler) -> argparse.ArgumentParser:
        parser = self.subparsers.add_parser(name, help=help_text, description=help_text)
        parser.set_defaults(handler=handler)
        self.names.append(name)
        return parser

    def add_group(self, name: str, help_text: str) -> argparse._SubParsersAction:
        """A subcommand with its own sub-subcommands (``anchoring schemas export``)."""
        parser = self.subparsers.add_parser(name, help=help_text, description=help_text)
        self.names.append(name)
        group = parser.add_subparsers(dest=f"{name}_command", metavar="COMMAND", required=True)
        return group

    def add_bench(self, name: str, help_text: str, handler: Handler) -> argparse.ArgumentParser:
        parser = self.bench_subparsers.add_parser(name, help=help_text, description=help_text)
        parser.add_argument("--json", action="store_true", help="print one JSON object only")
        parser.set_defaults(handler=handler)
        return parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="anchoring",
        description="Gesture-based symbol anchoring between heterogeneous robots.",
    )
    parser.add_argument("--version", action="version", version=f"anchoring {package_version()}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    bench = subparsers.add_parser("bench", help="speed benchmarks, each measured against a baseline in the same run")
    bench_subparsers = bench.add_subparsers(dest="bench_target", metavar="TARGET", required=True)
    registry = CommandRegistry(subparsers, bench_subparsers, names=["bench"])
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(registry)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Handler | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return 2
    try:
        return int(handler(args) or 0)
    except KeyboardInterrupt:
        return 130
    except RuntimeError as error:
        if type(error).__name__ != "BusUnavailable":  # protocol.zenoh_bus, not imported here (--help stays fast)
            raise
        print(f"anchoring {args.command}: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
