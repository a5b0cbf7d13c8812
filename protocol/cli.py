"""Protocol subcommands: `router`, `schemas export|check|reference` and `echo` (`bench bus` is in lab/benches)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from protocol.bus_config import DEFAULT_ENDPOINT, add_bus_arguments
from protocol.commands import CommandRegistry


def _router(args: argparse.Namespace) -> int:
    import zenoh

    from protocol.router import run_router
    from protocol.shutdown import stop_on_signals

    if args.config is not None and not args.config.is_file():
        print(f"router: no Zenoh config file {args.config}", file=sys.stderr)
        return 2
    try:
        run_router(args.listen or [], stop_on_signals(), args.multicast_scouting, args.config)
    except zenoh.ZError as error:
        print(f"router: {error}", file=sys.stderr)
        return 2
    return 0


def _schemas_export(args: argparse.Namespace) -> int:
    from protocol.schemas import export_schemas

    written = export_schemas(Path(args.directory))
    print(f"wrote {len(written)} schemas to {args.directory}")
    return 0


def _schemas_check(args: argparse.Namespace) -> int:
    from protocol.schemas import COMMITTED_SCHEMA_DIR, diff_schemas

    directory = Path(args.directory) if args.directory else COMMITTED_SCHEMA_DIR
    problems = diff_schemas(directory)
    for problem in problems:
        print(problem)
    if problems:
        print(f"{len(problems)} schema file(s) out of date; run: anchoring schemas export {directory}", file=sys.stderr)
        return 1
    print(f"schemas in {directory} match the code")
    return 0


def _schemas_reference(args: argparse.Namespace) -> int:
    from protocol.schemas import message_reference_markdown, replace_reference

    if args.write is None:
        print(message_reference_markdown(), end="")
        return 0
    path = Path(args.write)
    updated = replace_reference(path.read_text(encoding="utf-8"))
    path.write_text(updated, encoding="utf-8")
    print(f"updated the message reference in {path}")
    return 0


def _echo(args: argparse.Namespace) -> int:
    from protocol.bus_config import BusConfigError, bus_config_from_args
    from protocol.echo import run_echo
    from protocol.shutdown import stop_on_signals
    from protocol.zenoh_bus import ZenohBus

    try:
        config = bus_config_from_args(args, os.environ)
    except BusConfigError as error:
        print(error, file=sys.stderr)
        return 2
    stop = stop_on_signals()
    with ZenohBus(config) as bus:
        key_expr = args.key_expr if args.key_expr.startswith(bus.keys.root) else f"{bus.keys.root}/{args.key_expr}"
        return run_echo(bus, key_expr, stop, args.count, args.full)


def register(registry: CommandRegistry) -> None:
    router = registry.add("router", "run a Zenoh router in this process", _router)
    router.add_argument("--listen", action="append", metavar="ENDPOINT", help=f"default {DEFAULT_ENDPOINT}")
    router.add_argument("--multicast-scouting", action="store_true", help="answer multicast scouting (off by default)")
    router.add_argument(
        "--config", type=Path, metavar="FILE", help="a native Zenoh JSON5 config (auth, ACL, TLS: docs/security.md)"
    )

    schemas = registry.add_group("schemas", "export or check the JSON Schemas of every wire message")
    export = schemas.add_parser("export", help="write one <schema name>.json per message into DIR")
    export.add_argument("directory", metavar="DIR")
    export.set_defaults(handler=_schemas_export)
    check = schemas.add_parser("check", help="compare DIR (default: the committed protocol/schemas) with the code")
    check.add_argument("directory", metavar="DIR", nargs="?")
    check.set_defaults(handler=_schemas_check)

    reference = schemas.add_parser("reference", help="the Markdown reference of every message, from the code")
    reference.add_argument("--write", metavar="FILE", help="replace the generated block in FILE (docs/protocol.md)")
    reference.set_defaults(handler=_schemas_reference)

    echo = registry.add("echo", "print decoded messages on KEYEXPR as they arrive", _echo)
    echo.add_argument(
        "key_expr", metavar="KEYEXPR", help="key expression, absolute or relative to the root (e.g. 'link/*')"
    )
    echo.add_argument("--count", type=int, help="stop after this many messages")
    echo.add_argument("--full", action="store_true", help="do not shorten long fields")
    add_bus_arguments(echo)
