"""Types for decoded JSON (JSON Schemas, schema files), so typed code can walk it.

``json.loads`` and pydantic's ``model_json_schema`` give ``dict[str, Any]``; an ``isinstance``
check on one of its values narrows only to ``dict[Unknown, Unknown]``, which a strict type
checker cannot follow. These guards narrow to what decoded JSON truly holds: objects with
string keys, arrays of any JSON value.
"""

from __future__ import annotations

from typing import Any, TypeGuard

from pydantic.json_schema import JsonSchemaValue

__all__ = ["JsonSchemaValue", "is_json_array", "is_json_object"]


def is_json_object(value: object) -> TypeGuard[JsonSchemaValue]:
    """True for a decoded JSON object (a dict; JSON keys are always strings)."""
    return isinstance(value, dict)


def is_json_array(value: object) -> TypeGuard[list[Any]]:
    """True for a decoded JSON array (a list)."""
    return isinstance(value, list)
