"""The `anchoring` entry point: subcommands listed, versions printed, errors as exit codes."""

import json
import subprocess
import sys

from anchoring.cli import build_parser, main


def _subcommands() -> set[str]:
    parser = build_parser()
    (action,) = [a for a in parser._actions if a.dest == "command"]
    return set(action.choices)


def test_help_lists_the_foundation_subcommands():
    assert {"router", "schemas", "version", "echo", "bench"} <= _subcommands()
    result = subprocess.run(
        [sys.executable, "-m", "anchoring.cli", "--help"], capture_output=True, text=True, check=True
    )
    for name in ("router", "schemas", "version", "echo", "bench"):
        assert name in result.stdout


def test_version_json(capsys):
    assert main(["version", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["protocol"] == 1


def test_schemas_check_passes_on_the_committed_files(capsys):
    assert main(["schemas", "check"]) == 0


def test_schemas_check_fails_on_a_stale_directory(tmp_path, capsys):
    assert main(["schemas", "export", str(tmp_path)]) == 0
    (tmp_path / "anchoring.Clock.json").write_text("{}")
    assert main(["schemas", "check", str(tmp_path)]) == 1


def test_no_subcommand_prints_help(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_a_command_without_a_router_says_what_to_start():
    from pathlib import Path

    from anchoring.processes import free_tcp_port

    golden = Path(__file__).resolve().parent / "data" / "golden.mcap"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "anchoring.cli",
            "replay",
            str(golden),
            "--rate",
            "max",
            "--connect",
            f"tcp/127.0.0.1:{free_tcp_port()}",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert "Is a router running there" in result.stderr and "Traceback" not in result.stderr


def test_the_command_index_names_the_module_of_every_subcommand():
    """anchoring.cli.COMMANDS (a process registers only its command's module) is what the
    modules register: a subcommand added or moved shows up here."""
    import argparse
    import importlib

    from anchoring.cli import COMMAND_MODULES, COMMANDS, FULL_REGISTRATION, CommandRegistry

    registered: dict[str, str] = {}
    parser = argparse.ArgumentParser()
    subparsers = parser.add_subparsers()
    bench = subparsers.add_parser("bench").add_subparsers()
    registry = CommandRegistry(subparsers, bench, names=["bench"])
    for module_name in COMMAND_MODULES:
        before = len(registry.names)
        importlib.import_module(module_name).register(registry)
        registered |= dict.fromkeys(registry.names[before:], module_name)
    assert {name: module for name, module in registered.items() if name not in FULL_REGISTRATION} == COMMANDS


def test_a_command_parses_with_its_module_only():
    from anchoring.cli import build_parser

    args = build_parser("router").parse_args(["router", "--listen", "tcp/127.0.0.1:7447"])
    assert args.command == "router" and callable(args.handler)


def test_every_warm_module_exists():
    """The warm launcher's preload skips a module that does not import (multiprocessing's
    forkserver ignores ImportError): a renamed module would silently go cold."""
    import importlib.util

    from anchoring.processes import WARM_MODULES

    assert [name for name in WARM_MODULES if importlib.util.find_spec(name) is None] == []
