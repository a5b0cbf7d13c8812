"""Flat, self-contained JSON Schemas of the wire models: what Foxglove reads and jsonschema checks.

pydantic's own output uses ``$ref``/``$defs`` and ``anyOf [X, null]``, which Foxglove's
parseJsonSchema rejects (protocol/foxglove_jsonschema.py), so no channel of a recording
loaded. This is the one generator of the schemas the project commits and the recorder embeds:

- every nested model is written out in place (no ``$ref``/``$defs``), titled by its schema name;
- every property has exactly one ``type``; an optional field is simply not required, and
  absent when it has no value: null is never sent (the codec drops None fields), so a
  ``X | None = None`` field becomes the schema of X;
- string enums are ``type: string`` with ``enum``; integer enums ``oneOf`` of number constants
  with titles, as Foxglove writes its own (WireIntEnum names them; a bare integer Literal is
  titled by its values);
- bytes are strings with ``contentEncoding: base64``; ``additionalProperties: false``,
  patterns and bounds stay as pydantic states them, so validation is as strict as the models.

Whatever cannot be said that way (a union of two types, a required field that may be null, a
null whose default is not null, a tuple, a map, a list of lists) raises FlatSchemaError naming
the field, so a new model either passes Foxglove's rules or fails at export with a reason.
"""

from __future__ import annotations

from pydantic import BaseModel
from pydantic.json_schema import GenerateJsonSchema

from protocol.foxglove_jsonschema import foxglove_problem
from protocol.json_types import JsonSchemaValue, is_json_object

_NULL: JsonSchemaValue = {"type": "null"}
_ALLOWED_TYPES = frozenset({"boolean", "string", "number", "integer", "object", "array"})


class FlatSchemaError(ValueError):
    """A model has a field that a flat, single-type JSON Schema cannot describe."""


class _WireJsonSchema(GenerateJsonSchema):
    """pydantic's generator with no field titles (models are titled by their schema names)."""

    def field_title_should_be_set(self, schema: object) -> bool:
        return False


def _resolve(
    node: JsonSchemaValue, defs: dict[str, JsonSchemaValue], where: str, stack: tuple[str, ...]
) -> tuple[JsonSchemaValue, bool]:
    """``node`` without references or null alternatives, and whether it allowed null."""
    siblings = {k: v for k, v in node.items() if k not in ("$ref", "allOf", "anyOf")}
    if "$ref" in node or ("allOf" in node and len(node["allOf"]) == 1):
        reference = node["$ref"] if "$ref" in node else node["allOf"][0].get("$ref")
        if reference is None:
            raise FlatSchemaError(f"{where}: allOf is not supported")
        name = reference.rsplit("/", 1)[-1]
        if name in stack:
            raise FlatSchemaError(f"{where}: {name} contains itself; a flat schema cannot")
        inner, nullable = _resolve(defs[name], defs, where, (*stack, name))
        return _flatten({**inner, **siblings}, defs, where, (*stack, name)), nullable
    if "anyOf" in node:
        options = node["anyOf"]
        others = [option for option in options if option != _NULL]
        if len(others) != 1:
            raise FlatSchemaError(
                f"{where}: a union of {len(others)} types cannot be one Foxglove type (split the field, or one model)"
            )
        inner, _ = _resolve(others[0], defs, where, stack)
        merged = {**inner, **siblings}
        return _flatten(merged, defs, where, stack), len(others) < len(options)
    return _flatten(node, defs, where, stack), False


def _flatten(
    node: JsonSchemaValue, defs: dict[str, JsonSchemaValue], where: str, stack: tuple[str, ...]
) -> JsonSchemaValue:
    node = dict(node)
    if "$ref" in node or "anyOf" in node or "allOf" in node:
        resolved, nullable = _resolve(node, defs, where, stack)
        if nullable:
            raise FlatSchemaError(f"{where}: null inside a list or a union is not supported")
        return resolved
    if "oneOf" in node:
        if not all(isinstance(o.get("const"), int) and not isinstance(o["const"], bool) for o in node["oneOf"]):
            raise FlatSchemaError(f"{where}: oneOf is only for integer enums")
        node.pop("type", None)
        return node
    if "enum" in node and "type" not in node:
        values = node["enum"]
        if all(isinstance(v, str) for v in values):
            node["type"] = "string"
        else:
            raise FlatSchemaError(f"{where}: enum of {values!r} needs one type")
    if "const" in node and "type" not in node:
        node["type"] = "string" if isinstance(node["const"], str) else None
    kind = node.get("type")
    if not isinstance(kind, str) or kind not in _ALLOWED_TYPES:
        raise FlatSchemaError(f"{where}: type {kind!r} is not one of {sorted(_ALLOWED_TYPES)}")
    if kind == "integer" and "enum" in node:
        node = {
            **{k: v for k, v in node.items() if k not in ("enum", "type")},
            "oneOf": [{"title": str(value), "const": value} for value in node["enum"]],
        }
        return node
    if kind == "array":
        if "prefixItems" in node:
            raise FlatSchemaError(f"{where}: a tuple (prefixItems) is not supported; use a model")
        items = node.get("items")
        if not is_json_object(items):
            raise FlatSchemaError(f"{where}: a list needs one item type")
        flat_items = _flatten(items, defs, f"{where}[]", stack)
        if flat_items.get("type") == "array" or "oneOf" in flat_items:
            raise FlatSchemaError(f"{where}: Foxglove reads no list of lists nor of enums")
        if flat_items.get("contentEncoding"):
            raise FlatSchemaError(f"{where}: Foxglove reads no list of bytes")
        node["items"] = flat_items
    if kind == "object":
        if isinstance(node.get("additionalProperties"), dict):
            raise FlatSchemaError(f"{where}: a map (dict) is not supported; use a list of a model")
        required = set(node.get("required", []))
        properties: dict[str, JsonSchemaValue] = {}
        for name, prop in node.get("properties", {}).items():
            flat, nullable = _resolve(prop, defs, f"{where}.{name}", stack)
            if nullable:
                if name in required:
                    raise FlatSchemaError(f"{where}.{name}: required but may be null; give it the default None")
                if flat.get("default", None) is not None:
                    raise FlatSchemaError(f"{where}.{name}: may be null but defaults to {flat['default']!r}")
                flat.pop("default", None)
            properties[name] = flat
        node["properties"] = properties
    return node


def flat_json_schema(model: type[BaseModel]) -> JsonSchemaValue:
    """The model's validation schema, flat and self-contained; FlatSchemaError if it cannot be.

    Also checked against Foxglove's parser rules: what this returns, Foxglove loads.
    """
    raw = model.model_json_schema(mode="validation", schema_generator=_WireJsonSchema)
    defs = raw.pop("$defs", {})
    name = getattr(model, "SCHEMA_NAME", model.__name__)
    flat = _flatten(raw, defs, name, ())
    problem = foxglove_problem(flat, name)
    if problem is not None:
        raise FlatSchemaError(f"{name}: Foxglove would reject it: {problem}")
    return flat


def model_definitions(model: type[BaseModel]) -> dict[str, str]:
    """Title -> docstring of every model nested in ``model`` (for the reference's nested types)."""
    raw = model.model_json_schema(mode="validation", schema_generator=_WireJsonSchema)
    return {d.get("title", name): d.get("description", "") for name, d in raw.get("$defs", {}).items()}
