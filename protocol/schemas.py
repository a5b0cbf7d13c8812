"""JSON Schemas of every wire model, exported to files and checked against the code.

The committed files under protocol/schemas/ make every change to the wire a visible diff;
tests/protocol/test_schemas.py fails when the code and the files disagree.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

from protocol.flat_schema import flat_json_schema, model_definitions
from protocol.json_types import JsonSchemaValue, is_json_object
from protocol.messages import MESSAGE_MODELS, WireModel
from protocol.version import PROTOCOL_VERSION

COMMITTED_SCHEMA_DIR = Path(__file__).parent / "schemas"


def schema_of(model: type[WireModel]) -> JsonSchemaValue:
    """The flat, self-contained JSON Schema of one model (protocol/flat_schema.py), named and versioned."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": model.SCHEMA_NAME,
        "x-protocol-version": PROTOCOL_VERSION,
        **flat_json_schema(model),
    }


def schema_documents() -> dict[str, str]:
    """File name -> JSON text of each model's schema: what a sender sends and a receiver accepts,
    in a form Foxglove reads (the recorder embeds exactly these)."""
    return dict(_documents())


@lru_cache(maxsize=1)
def _documents() -> tuple[tuple[str, str], ...]:
    """Built once per process (about half a second: every model flattened and checked)."""
    return tuple(
        (f"{name}.json", json.dumps(schema_of(model), indent=2, sort_keys=True) + "\n")
        for name, model in sorted(MESSAGE_MODELS.items())
    )


def schema_for(schema_name: str) -> str:
    """The JSON Schema text of one schema name (what the recorder embeds in MCAP)."""
    return schema_documents()[f"{schema_name}.json"]


def export_schemas(directory: Path) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for file_name, text in schema_documents().items():
        path = directory / file_name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written


def diff_schemas(directory: Path) -> list[str]:
    """Human-readable differences between the code's schemas and the files in ``directory``."""
    expected = schema_documents()
    problems: list[str] = []
    present: set[str] = {p.name for p in directory.glob("*.json")} if directory.is_dir() else set()
    for file_name, text in expected.items():
        path = directory / file_name
        if file_name not in present:
            problems.append(f"missing: {path}")
        elif path.read_text(encoding="utf-8") != text:
            problems.append(f"differs: {path}")
    for file_name in sorted(present - expected.keys()):
        problems.append(f"not in the code: {directory / file_name}")
    return problems


REFERENCE_BEGIN = "<!-- BEGIN GENERATED MESSAGE REFERENCE (anchoring schemas reference --write docs/protocol.md) -->"
REFERENCE_END = "<!-- END GENERATED MESSAGE REFERENCE -->"


def _type_text(prop: JsonSchemaValue) -> str:
    if "const" in prop:
        return f"`{json.dumps(prop['const'])}`"
    if "oneOf" in prop:
        return " \\| ".join(f"`{o['const']}` {o.get('title', '')}".rstrip() for o in prop["oneOf"])
    if "enum" in prop:
        return " \\| ".join(f"`{json.dumps(v)}`" for v in prop["enum"])
    kind = prop.get("type", "any")
    if kind == "object":
        return prop.get("title", "object")
    if kind == "array":
        return f"list of {_type_text(prop.get('items', {}))}"
    if kind == "string" and prop.get("contentEncoding") == "base64":
        return "bytes (base64)"
    return kind


def _constraints_text(prop: JsonSchemaValue) -> str:
    parts: list[str] = []
    for key, symbol in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<")):
        if key in prop:
            parts.append(f"{symbol} {prop[key]}")
    for key in ("minItems", "maxItems", "minLength", "maxLength"):
        if key in prop:
            parts.append(f"{key} {prop[key]}")
    if "pattern" in prop:
        parts.append(f"pattern `{prop['pattern']}`")
    items = prop.get("items")
    if is_json_object(items) and items.get("type") != "object":
        inner = _constraints_text(items)
        if inner:
            parts.append(f"each {inner}")
    return ", ".join(parts)


def _fields_table(schema: JsonSchemaValue, model_docs: dict[str, str]) -> list[str]:
    required = set(schema.get("required", []))
    lines = ["| field | type | required / default | constraints | meaning |", "|---|---|---|---|---|"]
    for name, prop in schema.get("properties", {}).items():
        if name in required:
            need = "required"
        elif "default" in prop:
            need = f"default `{json.dumps(prop['default'])}`"
        else:
            need = "optional, absent when none"
        description = prop.get("description") or ""
        if description == model_docs.get(prop.get("title", "")):
            description = ""  # a nested type's own docstring: its section says it
        description = " ".join(description.split()).replace("|", "\\|")
        lines.append(f"| `{name}` | {_type_text(prop)} | {need} | {_constraints_text(prop)} | {description} |")
    return lines


def _nested_objects(schema: JsonSchemaValue, found: dict[str, JsonSchemaValue]) -> None:
    for prop in schema.get("properties", {}).values():
        for node in (prop, prop.get("items")):
            if is_json_object(node) and node.get("type") == "object":
                found.setdefault(node.get("title", "object"), node)
                _nested_objects(node, found)


def message_reference_markdown() -> str:
    """Every key family, its messages, and every field of every message, from the flat schemas."""
    from protocol.messages import FAMILIES

    out = [REFERENCE_BEGIN, "", "### Families", "", "| family | messages | carried |", "|---|---|---|"]
    for family in FAMILIES.values():
        names = ", ".join(f"`{m.SCHEMA_NAME}`" for m in family.models)
        out.append(f"| `{family.name}` | {names} | {family.description} |")
    out.append("")
    nested: dict[str, JsonSchemaValue] = {}
    model_docs: dict[str, str] = {}
    schemas = {name: flat_json_schema(model) for name, model in sorted(MESSAGE_MODELS.items())}
    for name, model in MESSAGE_MODELS.items():
        _nested_objects(schemas[name], nested)
        model_docs.update(model_definitions(model))
    for name, model in sorted(MESSAGE_MODELS.items()):
        doc = " ".join((model.__doc__ or "").split())
        out += [f"### `{name}`", "", *([doc, ""] if doc else []), *_fields_table(schemas[name], model_docs), ""]
    out += ["### Nested types", ""]
    for title in sorted(nested):
        if title in MESSAGE_MODELS:
            continue
        doc = " ".join(model_docs.get(title, "").split())
        out += [f"#### {title}", "", *([doc, ""] if doc else []), *_fields_table(nested[title], model_docs), ""]
    out.append(REFERENCE_END)
    return "\n".join(out) + "\n"


def replace_reference(document: str) -> str:
    """``document`` with its generated block replaced by the current reference."""
    start, end = document.find(REFERENCE_BEGIN), document.find(REFERENCE_END)
    if start < 0 or end < 0:
        raise ValueError("no generated message reference block in the document")
    return document[:start] + message_reference_markdown() + document[end + len(REFERENCE_END) + 1 :]
