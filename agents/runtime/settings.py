"""Layered settings for agent processes: one pydantic model per agent, one loader for all.

Precedence, lowest first: the model's defaults, a YAML/JSON file (``--config``), environment
variables ``<PREFIX><FIELD>`` (``__`` between nested names, values parsed as YAML scalars),
then command-line flags. The bus section follows protocol/bus_config.py: the file's ``bus:``
mapping < ``--bus-config`` < ANCHORING_ZENOH_* < the bus flags. Nothing is read at import time.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from protocol.bus_config import load_bus_config

Settings = TypeVar("Settings", bound=BaseModel)


class SettingsError(ValueError):
    """Settings that cannot be used; the message names the source and the field."""


def _set_path(values: dict[str, Any], path: list[str], value: Any, name: str) -> None:
    for part in path[:-1]:
        values = values.setdefault(part, {})
        if not isinstance(values, dict):
            raise SettingsError(f"environment: {name} goes through a non-mapping field")
    values[path[-1]] = value


def merge(base: dict[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """``top`` over ``base``; nested mappings merge instead of replacing each other."""
    merged = dict(base)
    for key, value in top.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), dict):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def load_layered(
    model: type[Settings],
    what: str,
    env_prefix: str,
    file: Path | None = None,
    env: Mapping[str, str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    bus_overrides: Mapping[str, Any] | None = None,
    bus_file: Path | None = None,
) -> Settings:
    """``model`` from its layers (None overrides skipped); SettingsError naming the source and
    field if anything is wrong. ``what`` names the settings in messages ("observer")."""
    values: dict[str, Any] = {}
    if file is not None:
        try:
            document = yaml.safe_load(Path(file).read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as error:
            raise SettingsError(f"{file}: cannot read {what} settings: {error}") from None
        if document is not None and not isinstance(document, dict):
            raise SettingsError(f"{file}: {what} settings are a mapping")
        values = dict(document or {})
    for name, raw in sorted((env or {}).items()):
        if name.startswith(env_prefix) and raw != "":
            path = name[len(env_prefix) :].lower().split("__")
            if path[0] == "bus":
                raise SettingsError(f"environment: {name}: set the bus with ANCHORING_ZENOH_* variables")
            try:
                parsed = yaml.safe_load(raw)
            except yaml.YAMLError as error:
                raise SettingsError(f"environment: {name}: not a YAML scalar ({error})") from None
            _set_path(values, path, parsed, name)
    values = merge(values, {k: v for k, v in (overrides or {}).items() if v is not None})
    file_bus = values.pop("bus", None) or {}
    if not isinstance(file_bus, dict):
        raise SettingsError("bus: must be a mapping")
    try:
        if bus_file is not None:
            file_bus = merge(file_bus, load_bus_config(bus_file).model_dump(exclude_unset=True))
        env_bus = load_bus_config(None, env or {}, None)
        layered = merge(dict(file_bus), env_bus.model_dump(include=env_bus.model_fields_set))
        bus = load_bus_config(
            None, None, merge(layered, {k: v for k, v in (bus_overrides or {}).items() if v is not None})
        )
        return model.model_validate({**values, "bus": bus})
    except ValidationError as error:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in error.errors())
        raise SettingsError(f"{what} settings: {problems}") from None
    except ValueError as error:
        raise SettingsError(str(error)) from None


def bus_flags(args: argparse.Namespace) -> dict[str, Any]:
    """The bus flags of protocol/bus_config.add_bus_arguments, as bus overrides."""
    return {
        "mode": getattr(args, "mode", None),
        "connect": getattr(args, "connect", None),
        "listen": getattr(args, "listen", None),
        "root": getattr(args, "root", None),
        "zenoh_config_file": getattr(args, "zenoh_config", None),
    }
