"""The `anchoring` command: one entry point, subcommands contributed by each package.

Each module in COMMAND_MODULES exposes ``register(registry)`` and adds its subcommands
(and its ``bench`` targets) to the registry. Registration only builds argparse parsers;
heavy imports happen inside the handlers so that ``anchoring --help`` stays fast. A process
started as ``anchoring world ...`` registers only the module of its command (COMMANDS): every
session starts five of them, and registering all modules cost each, the router included,
about a second of imports it never used (agents' settings, pydantic models, numpy).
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

COMMANDS: dict[str, str] = {
    "demo": "anchoring.commands",
    "version": "anchoring.commands",
    "operate": "anchoring.operate",
    "health": "anchoring.health",
    "security": "anchoring.security",
    "router": "protocol.cli",
    "schemas": "protocol.cli",
    "echo": "protocol.cli",
    "world": "world_sim.cli",
    "gesturer": "agents.gesturer.node_cli",
    "observer": "agents.observer.node_cli",
    "task": "agents.observer.node_cli",
    "record": "recordings.cli",
    "info": "recordings.cli",
    "validate": "recordings.cli",
    "replay": "recordings.cli",
    "view": "recordings.cli",
    "layout": "recordings.cli",
    "analyze": "recordings.cli",
    "evaluate": "recordings.cli",
    "figures": "lab.figures.cli",
    "train-detector": "lab.gesturer_training.cli",
    "train-shape-stage": "lab.gesturer_training.cli",
    "calibrate": "lab.observer_calibration.cli",
    "planning": "lab.observer_calibration.cli",
    "scenarios": "lab.families.cli",
    "campaign": "lab.campaign.cli",
}
"""Which module registers each subcommand (``bench`` takes them all); tests/test_cli.py checks
it against what the modules register. Not here, so registering every module as before:
``conformance`` (FULL_REGISTRATION)."""

FULL_REGISTRATION: frozenset[str] = frozenset({"conformance"})
"""Commands that still register every module. The kit's case 3.13 after a restarted
implementation (tests/conformance/test_broken.py, crash-on-malformed) failed 2 of 2 runs when
the kit registered only conformance.cli and passed when it registered all: a verdict that
depends on what the kit's process imported (or on how long that took) is a fault of its own,
not yet found; until it is, the kit starts as it always did."""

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


class _VersionAction(argparse.Action):
    """``--version``, with the version looked up only when asked for."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=str(kwargs.get("help", "")))

    def __call__(self, parser: argparse.ArgumentParser, *_args: object) -> None:
        print(f"anchoring {package_version()}")  # on stdout, as argparse's own version action
        parser.exit()


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or with ``command`` (a COMMANDS name) of its module's only."""
    parser = argparse.ArgumentParser(
        prog="anchoring",
        description="Gesture-based symbol anchoring between heterogeneous robots.",
    )
    parser.add_argument("--version", action=_VersionAction, help="show the program's version number and exit")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    bench = subparsers.add_parser("bench", help="speed benchmarks, each measured against a baseline in the same run")
    bench_subparsers = bench.add_subparsers(dest="bench_target", metavar="TARGET", required=True)
    registry = CommandRegistry(subparsers, bench_subparsers, names=["bench"])
    modules = (COMMANDS[command],) if command in COMMANDS else COMMAND_MODULES
    for module_name in modules:
        importlib.import_module(module_name).register(registry)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The subcommand named by ``argv``: its first word that is not an option."""
    return next((word for word in argv if not word.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command_of(argv))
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
