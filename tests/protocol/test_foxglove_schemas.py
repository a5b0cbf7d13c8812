"""The schemas load in Foxglove, and the foxglove.* ones are Foxglove's own, field for field.

Foxglove's reader is protocol/foxglove_jsonschema.py, a port of its parseJsonSchema. The port
is checked both ways: it accepts every schema Foxglove publishes (tests/data/foxglove_jsonschema)
and rejects every schema pydantic emitted before the schemas were flattened (kept in
tests/data/golden-pydantic-schemas.mcap, a recording made then). Our foxglove.* models are
compared with Foxglove's published JSON Schemas and with the protobuf definitions shipped by
the installed foxglove-sdk package.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from protocol.flat_schema import FlatSchemaError, flat_json_schema
from protocol.foxglove_jsonschema import UnsupportedSchema, foxglove_problem, parse_json_schema
from protocol.messages import MESSAGE_MODELS
from protocol.schemas import COMMITTED_SCHEMA_DIR
from recordings.reader import read_recording

DATA = Path(__file__).resolve().parents[1] / "data"
FOXGLOVE_PUBLISHED = DATA / "foxglove_jsonschema"
FOXGLOVE_MODELS = sorted(name for name in MESSAGE_MODELS if name.startswith("foxglove."))


def _published(name: str) -> dict:
    return json.loads((FOXGLOVE_PUBLISHED / f"{name.removeprefix('foxglove.')}.json").read_text())


# -- the parser port ----------------------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(FOXGLOVE_PUBLISHED.glob("*.json")), ids=lambda p: p.stem)
def test_the_port_accepts_every_schema_foxglove_publishes(path):
    schema = json.loads(path.read_text())
    datatypes = parse_json_schema(schema, schema["title"])
    assert datatypes[schema["title"]], "a datatype with fields"


def test_the_port_rejects_the_schemas_pydantic_emitted_before():
    recording = read_recording(DATA / "golden-pydantic-schemas.mcap")
    assert set(recording.schemas) == {"anchoring.Clock", "anchoring.ShowRequest", "anchoring.ShowReply"}
    for name, data in recording.schemas.items():
        problem = foxglove_problem(json.loads(data), name)
        assert problem is not None and problem.startswith("Unsupported type"), (name, problem)
    clock = json.loads(recording.schemas["anchoring.Clock"])
    with pytest.raises(UnsupportedSchema, match=r"^Unsupported type undefined for header$"):
        parse_json_schema(clock, "anchoring.Clock")


@pytest.mark.parametrize(
    "field_schema, message",
    [
        ({"type": ["number", "null"]}, 'Unsupported type ["number","null"] for f'),
        ({"anyOf": [{"type": "number"}, {"type": "null"}]}, "Unsupported type undefined for f"),
        ({"$ref": "#/$defs/Time"}, "Unsupported type undefined for f"),
        ({"type": "null"}, 'Unsupported type "null" for f'),
        ({"oneOf": [{"const": "a"}, {"const": 1}]}, "oneOf alternatives must have number values"),
        ({"oneOf": [{"const": True}]}, "oneOf alternatives must have number values"),
        ({"type": "string", "contentEncoding": "base16"}, 'Unsupported contentEncoding "base16" in f'),
        ({"type": "array", "items": {"type": "string", "contentEncoding": "base64"}}, "for array item f"),
        ({"type": "array", "items": {"type": "array", "items": {"type": "number"}}}, 'Unsupported type "array"'),
        ({"type": "array"}, "reading 'type'"),
        ({"type": "object", "properties": {"g": {"type": ["integer"]}}}, 'Unsupported type ["integer"] for f.g'),
    ],
)
def test_the_port_rejects_what_foxglove_throws_on(field_schema, message):
    with pytest.raises(UnsupportedSchema) as raised:
        parse_json_schema({"type": "object", "properties": {"f": field_schema}}, "T")
    assert message in str(raised.value)


def test_the_port_builds_foxglove_datatypes():
    schema = {
        "type": "object",
        "properties": {
            "level": {"oneOf": [{"title": "INFO", "const": 2}, {"title": "ERROR", "const": 4}]},
            "data": {"type": "string", "contentEncoding": "base64"},
            "count": {"type": "integer", "minimum": 0},
            "delta": {"type": "integer"},
            "points": {"type": "array", "items": {"type": "object", "properties": {"x": {"type": "number"}}}},
        },
    }
    types = parse_json_schema(schema, "T")
    fields = {f.name: f for f in types["T"]}
    assert fields["INFO"].is_constant and fields["INFO"].value == 2 and fields["level"].type == "uint32"
    assert fields["data"].type == "uint8" and fields["data"].is_array
    assert fields["count"].type == "uint32" and fields["delta"].type == "int32"
    assert fields["points"].type == "T.points" and fields["points"].is_array and fields["points"].is_complex
    assert [f.name for f in types["T.points"]] == ["x"]
    with pytest.raises(UnsupportedSchema, match='Expected "type": "object" for schema T, got "array"'):
        parse_json_schema({"type": "array"}, "T")


# -- our schemas ----------------------------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(COMMITTED_SCHEMA_DIR.glob("*.json")), ids=lambda p: p.stem)
def test_every_committed_schema_loads_in_foxglove_and_is_flat(path):
    text = path.read_text()
    schema = json.loads(text)
    assert foxglove_problem(schema, path.stem) is None
    for word in ('"$ref"', '"$defs"', '"anyOf"', '"allOf"', '"null"'):
        assert word not in text, (path.name, word)


def test_the_generator_refuses_what_foxglove_cannot_read():
    from typing import Annotated, ClassVar

    from pydantic import Field

    from protocol.messages.base import WireModel

    class Either(WireModel):
        SCHEMA_NAME: ClassVar[str] = "test.Either"
        value: int | str

    class NullableRequired(WireModel):
        SCHEMA_NAME: ClassVar[str] = "test.NullableRequired"
        value: int | None

    class NullIsNotTheDefault(WireModel):
        SCHEMA_NAME: ClassVar[str] = "test.NullIsNotTheDefault"
        value: int | None = 3

    class Matrix(WireModel):
        SCHEMA_NAME: ClassVar[str] = "test.Matrix"
        rows: list[list[float]]

    class Pair(WireModel):
        SCHEMA_NAME: ClassVar[str] = "test.Pair"
        pair: tuple[float, float]

    class Fine(WireModel):
        SCHEMA_NAME: ClassVar[str] = "test.Fine"
        value: Annotated[int, Field(ge=1)] | None = None

    for model, reason in (
        (Either, "a union of 2 types"),
        (NullableRequired, "required but may be null"),
        (NullIsNotTheDefault, "may be null but defaults to 3"),
        (Matrix, "no list of lists"),
        (Pair, "tuple"),
    ):
        with pytest.raises(FlatSchemaError, match=reason):
            flat_json_schema(model)
    assert flat_json_schema(Fine)["properties"]["value"] == {"minimum": 1, "type": "integer"}


# -- field for field against Foxglove's ----------------------------------------------------------


def _shape(schema: dict) -> object:
    """What Foxglove's definition says about a field: type, encoding, enum values, nested shape."""
    if "oneOf" in schema:
        return ("enum", schema.get("title"), tuple((o["title"], o["const"]) for o in schema["oneOf"]))
    kind = schema["type"]
    if kind == "object":
        return ("object", {name: _shape(prop) for name, prop in schema.get("properties", {}).items()})
    if kind == "array":
        return ("array", _shape(schema["items"]))
    return (kind, schema.get("contentEncoding"))


@pytest.mark.parametrize("name", FOXGLOVE_MODELS)
def test_our_foxglove_schemas_match_the_published_ones_field_for_field(name):
    ours = json.loads((COMMITTED_SCHEMA_DIR / f"{name}.json").read_text())
    theirs = _published(name)
    assert ours["title"] == theirs["title"] == name
    assert _shape(ours) == _shape(theirs)


def _protobuf_messages() -> dict[str, object]:
    """Every message type in the protobuf FileDescriptorSets the installed foxglove-sdk ships."""
    from google.protobuf import descriptor_pb2

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import foxglove.messages as sdk

    found = {}
    for name in FOXGLOVE_MODELS:
        schema = getattr(sdk, name.removeprefix("foxglove.")).get_schema()
        assert schema.name == name and schema.encoding == "protobuf"
        for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            for message in file.message_type:
                found[f"{file.package}.{message.name}"] = message
    return found


_TIME_SHAPE = ("object", {"sec": ("integer", None), "nsec": ("integer", None)})
"""google.protobuf.Timestamp and Duration are Foxglove's ``time`` and ``duration`` in JSON."""


def _protobuf_shape(message, messages: dict) -> object:
    """The same shape as ``_shape``, read from a protobuf descriptor by the rules Foxglove's own
    JSON Schema generator applies (typescript/schemas/src/internal/generateJsonSchema.ts)."""
    from google.protobuf.descriptor_pb2 import FieldDescriptorProto as F

    scalar = {
        F.TYPE_DOUBLE: ("number", None),
        F.TYPE_FLOAT: ("number", None),
        F.TYPE_FIXED32: ("integer", None),
        F.TYPE_UINT32: ("integer", None),
        F.TYPE_INT32: ("integer", None),
        F.TYPE_STRING: ("string", None),
        F.TYPE_BOOL: ("boolean", None),
        F.TYPE_BYTES: ("string", "base64"),
    }
    fields = {}
    for field in message.field:
        if field.type == F.TYPE_MESSAGE:
            nested = field.type_name.lstrip(".")
            well_known = nested in ("google.protobuf.Timestamp", "google.protobuf.Duration")
            shape = _TIME_SHAPE if well_known else _protobuf_shape(messages[nested], messages)
        elif field.type == F.TYPE_ENUM:
            enum_name = field.type_name.rsplit(".", 1)[-1]
            (enum,) = [e for e in message.enum_type if e.name == enum_name]
            shape = ("enum", tuple((v.name, v.number) for v in enum.value))
        else:
            shape = scalar[field.type]
        fields[field.name] = ("array", shape) if field.label == F.LABEL_REPEATED else shape
    return ("object", fields)


def _without_enum_titles(shape: object) -> object:
    """Enum titles are JSON Schema only (protobuf scopes the enum in its message)."""
    kind = shape[0]
    if kind == "enum":
        return ("enum", shape[2])
    if kind == "object":
        return ("object", {k: _without_enum_titles(v) for k, v in shape[1].items()})
    if kind == "array":
        return ("array", _without_enum_titles(shape[1]))
    return shape


@pytest.fixture(scope="module")
def sdk_messages() -> dict:
    return _protobuf_messages()


@pytest.mark.parametrize("name", FOXGLOVE_MODELS)
def test_our_foxglove_schemas_match_the_installed_foxglove_sdk(name, sdk_messages):
    ours = _without_enum_titles(_shape(json.loads((COMMITTED_SCHEMA_DIR / f"{name}.json").read_text())))
    assert ours == _protobuf_shape(sdk_messages[name], sdk_messages)
