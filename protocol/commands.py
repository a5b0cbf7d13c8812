"""The shape of the `anchoring` command registry that each package's ``register`` receives.

``anchoring.cli`` builds the registry and finds each package's ``register(registry)`` by module
name; the packages sit below it in the layers (anchoring/architecture.py) and so cannot import
its class. They type their argument with these protocols instead, which the registry matches
structurally: only what the ``register`` functions call.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Protocol

Handler = Callable[[argparse.Namespace], int]
"""A subcommand: the parsed arguments in, the process exit code out (2 for bad arguments)."""


class SubcommandGroup(Protocol):
    """The sub-subcommands of one group (``anchoring schemas export``): argparse's subparsers."""

    def add_parser(self, name: str, *, help: str | None = ...) -> argparse.ArgumentParser: ...


class CommandRegistry(Protocol):
    """What ``register(registry)`` may call: add a subcommand, a group, or a bench target."""

    def add(self, name: str, help_text: str, handler: Handler) -> argparse.ArgumentParser: ...

    def add_group(self, name: str, help_text: str) -> SubcommandGroup: ...

    def add_bench(self, name: str, help_text: str, handler: Handler) -> argparse.ArgumentParser: ...
