"""Foxglove's rules for reading a ``jsonschema`` channel, restated in Python.

A port of ``parseJsonSchema`` in packages/mcap-support/src/parseJsonSchema.ts of Lichtblick
(github.com/lichtblick-suite/lichtblick, v1.28.1, commit 66adecb99ca4363b1028c750919c9046609f5c85;
the file last changed in faa210118b525c5f4b25f8b99f4b3afb68a5ddb4), the same function
Foxglove Studio used before it closed its source. Foxglove and Lichtblick call it on the
schema of every ``jsonschema`` channel; when it throws, the channel does not load. Hand
written because no Python package carries these rules; it follows the TypeScript branch for
branch, including what it ignores (``required``, ``additionalProperties``, bounds, ``enum``,
``const``, ``anyOf`` next to a valid ``type``) and its error messages.

``parse_json_schema`` returns the datatypes Foxglove would build (type name -> fields) or
raises UnsupportedSchema with Foxglove's message.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, TypeGuard

from protocol.json_types import JsonSchemaValue, is_json_array, is_json_object


class UnsupportedSchema(ValueError):
    """What Foxglove's parseJsonSchema throws: the channel would not load."""


@dataclass(frozen=True)
class Field:
    """One field of a Foxglove datatype (MessageDefinitionField)."""

    name: str
    type: str
    is_array: bool = False
    is_complex: bool = False
    is_constant: bool = False
    value: int | None = None


def _is_js_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _integer_type(schema: JsonSchemaValue) -> str:
    minimum, exclusive = schema.get("minimum"), schema.get("exclusiveMinimum")
    unsigned = (_is_js_number(minimum) and minimum >= 0) or (_is_js_number(exclusive) and exclusive >= 0)
    return "uint32" if unsigned else "int32"


def _js(value: Any) -> str:
    """JSON.stringify as the messages show it (undefined for a missing key)."""
    return "undefined" if value is _MISSING else json.dumps(value, separators=(",", ":"))


_MISSING = object()


def parse_json_schema(root_schema: JsonSchemaValue, root_type_name: str) -> dict[str, list[Field]]:
    """The datatypes Foxglove builds from ``root_schema``; UnsupportedSchema where it throws."""
    datatypes: dict[str, list[Field]] = {}

    def add_fields(schema: object, type_name: str, key_path: list[str]) -> None:
        if not is_json_object(schema) or schema.get("type") != "object":
            got = schema.get("type", _MISSING) if is_json_object(schema) else _MISSING
            raise UnsupportedSchema(f'Expected "type": "object" for schema {type_name}, got {_js(got)}')
        fields: list[Field] = []
        properties: JsonSchemaValue = schema.get("properties") or {}
        for field_name, field_schema in properties.items():
            path = ".".join([*key_path, field_name])
            if not is_json_object(field_schema):
                raise UnsupportedSchema(f"Unsupported type undefined for {path}")
            one_of = field_schema.get("oneOf")
            if is_json_array(one_of):
                if all(is_json_object(alt) and _is_js_number(alt.get("const")) for alt in one_of):
                    for alternative in one_of:
                        fields.append(
                            Field(alternative.get("title"), "uint32", is_constant=True, value=alternative["const"])
                        )
                    fields.append(Field(field_name, "uint32"))
                    continue
                raise UnsupportedSchema(f"Unsupported type for {path}: oneOf alternatives must have number values")
            kind = field_schema.get("type", _MISSING)
            if kind == "boolean":
                fields.append(Field(field_name, "bool"))
            elif kind == "string":
                encoding = field_schema.get("contentEncoding", _MISSING)
                if encoding is _MISSING:
                    fields.append(Field(field_name, "string"))
                elif encoding == "base64":
                    fields.append(Field(field_name, "uint8", is_array=True))
                else:
                    raise UnsupportedSchema(f"Unsupported contentEncoding {_js(encoding)} in {path}")
            elif kind == "number":
                fields.append(Field(field_name, "float64"))
            elif kind == "integer":
                fields.append(Field(field_name, _integer_type(field_schema)))
            elif kind == "object":
                nested = f"{type_name}.{field_name}"
                add_fields(field_schema, nested, [*key_path, field_name])
                fields.append(Field(field_name, nested, is_complex=True))
            elif kind == "array":
                items = field_schema.get("items", _MISSING)
                if not is_json_object(items):
                    # TypeScript reads ``itemSchema.type`` of undefined here: a TypeError, same effect
                    raise UnsupportedSchema(f"Cannot read properties of undefined (reading 'type') at {path}")
                item_kind = items.get("type", _MISSING)
                if item_kind == "boolean":
                    fields.append(Field(field_name, "bool", is_array=True))
                elif item_kind == "string":
                    if items.get("contentEncoding") is not None:
                        raise UnsupportedSchema(
                            f"Unsupported contentEncoding {_js(items['contentEncoding'])} for array item {path}"
                        )
                    fields.append(Field(field_name, "string", is_array=True))
                elif item_kind == "number":
                    fields.append(Field(field_name, "float64", is_array=True))
                elif item_kind == "integer":
                    fields.append(Field(field_name, _integer_type(items), is_array=True))
                elif item_kind == "object":
                    nested = f"{type_name}.{field_name}"
                    add_fields(items, nested, [*key_path, field_name])
                    fields.append(Field(field_name, nested, is_array=True, is_complex=True))
                else:
                    raise UnsupportedSchema(f"Unsupported type {_js(item_kind)} for array item {path}")
            else:
                raise UnsupportedSchema(f"Unsupported type {_js(kind)} for {path}")
        datatypes[type_name] = fields

    add_fields(root_schema, root_type_name, [])
    return datatypes


def foxglove_problem(schema: JsonSchemaValue, name: str) -> str | None:
    """None when Foxglove loads a channel with this schema, else its error message."""
    try:
        parse_json_schema(schema, name)
    except UnsupportedSchema as error:
        return str(error)
    return None
