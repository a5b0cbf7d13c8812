"""How a process reaches the bus: one settings model from defaults, file, environment, flags.

Precedence, lowest first: defaults, a YAML/JSON file (``--bus-config``), environment
variables (``ANCHORING_ZENOH_MODE``, ``ANCHORING_ZENOH_CONNECT``, ``ANCHORING_ZENOH_LISTEN``
comma-separated, ``ANCHORING_ZENOH_MULTICAST`` true/false, ``ANCHORING_ROOT``,
``ANCHORING_ZENOH_CONFIG`` a native Zenoh JSON5 file), then command-line flags. The default
is a client of a router on 127.0.0.1:7447 with multicast scouting off: loopback only.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal, cast

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from protocol.keys import DEFAULT_ROOT

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


class BusConfigError(ValueError):
    """A bus configuration that cannot be used; the message says which source and field."""


class BusConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["peer", "client", "router"] = "client"
    connect: list[str] = Field(default_factory=lambda: [DEFAULT_ENDPOINT])
    listen: list[str] = Field(default_factory=list)
    multicast_scouting: bool = False
    root: str = DEFAULT_ROOT
    zenoh_config_file: Path | None = Field(default=None, description="a native Zenoh JSON5 config, applied first")


_ENV: dict[str, tuple[str, Callable[[str], Any]]] = {
    "ANCHORING_ZENOH_MODE": ("mode", str),
    "ANCHORING_ZENOH_CONNECT": ("connect", lambda v: [e for e in v.split(",") if e]),
    "ANCHORING_ZENOH_LISTEN": ("listen", lambda v: [e for e in v.split(",") if e]),
    "ANCHORING_ZENOH_MULTICAST": ("multicast_scouting", lambda v: v.strip().lower() in ("1", "true", "yes")),
    "ANCHORING_ROOT": ("root", str),
    "ANCHORING_ZENOH_CONFIG": ("zenoh_config_file", str),
}


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags every bus-using subcommand accepts."""
    group = parser.add_argument_group("bus")
    group.add_argument("--bus-config", type=Path, help="YAML/JSON file with BusConfig fields")
    group.add_argument("--mode", choices=["peer", "client", "router"], help="Zenoh session mode")
    group.add_argument(
        "--connect", action="append", metavar="ENDPOINT", help=f"connect endpoint (default {DEFAULT_ENDPOINT})"
    )
    group.add_argument("--listen", action="append", metavar="ENDPOINT", help="listen endpoint")
    group.add_argument("--root", help=f"key-expression root (default {DEFAULT_ROOT})")
    group.add_argument("--zenoh-config", type=Path, help="native Zenoh JSON5 configuration file")


def load_bus_config(
    file: Path | None = None, env: Mapping[str, str] | None = None, overrides: Mapping[str, Any] | None = None
) -> BusConfig:
    values: dict[str, Any] = {}
    if file is not None:
        try:
            document = yaml.safe_load(Path(file).read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as error:
            raise BusConfigError(f"{file}: cannot read bus config: {error}") from None
        if not isinstance(document, dict):
            raise BusConfigError(f"{file}: a bus config is a mapping")
        values.update(cast("dict[str, Any]", document))  # keys are checked by BusConfig (extra="forbid")
    for name, (field_name, parse) in _ENV.items():
        if env and env.get(name):
            values[field_name] = parse(env[name])
    values.update({k: v for k, v in (overrides or {}).items() if v is not None})
    try:
        return BusConfig.model_validate(values)
    except ValidationError as error:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in error.errors())
        raise BusConfigError(f"bus config: {problems}") from None


def bus_config_from_args(args: argparse.Namespace, env: Mapping[str, str]) -> BusConfig:
    return load_bus_config(
        getattr(args, "bus_config", None),
        env,
        {
            "mode": getattr(args, "mode", None),
            "connect": getattr(args, "connect", None),
            "listen": getattr(args, "listen", None),
            "root": getattr(args, "root", None),
            "zenoh_config_file": getattr(args, "zenoh_config", None),
        },
    )


def to_zenoh_json5(config: BusConfig) -> dict[str, str]:
    """The Zenoh config entries (path -> JSON5 value) this BusConfig sets."""
    entries = {
        "mode": json.dumps(config.mode),
        "scouting/multicast/enabled": json.dumps(config.multicast_scouting),
    }
    if config.connect and config.mode != "router":
        entries["connect/endpoints"] = json.dumps(config.connect)
    if config.listen or config.mode == "router":
        entries["listen/endpoints"] = json.dumps(config.listen or [DEFAULT_ENDPOINT])
    return entries
