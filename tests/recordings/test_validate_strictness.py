"""`anchoring validate` is as strict with the flat schemas as it was with pydantic's.

The schemas pydantic emitted before (kept in tests/data/golden-pydantic-schemas.mcap) and the
flat ones the recorder embeds now must reject the same broken messages, and the codec must
reject them too. The one intended difference: a field without a value is absent, so the flat
schemas reject an explicit null where the old ones took it (docs/protocol.md, P-2.5).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator

from protocol.codec import DecodeError, decode, encode
from protocol.messages import Clock, Header, ShowReply
from protocol.schemas import schema_for
from recordings.reader import read_recording

OLD = read_recording(Path(__file__).resolve().parents[1] / "data" / "golden-pydantic-schemas.mcap").schemas


def _document(message) -> dict:
    return json.loads(encode(message)[0])


CLOCK = _document(
    Clock(
        header=Header(sender="world", seq=3, stamp_ns=150), tick=3, sim_time_ns=150, tick_period_ns=50, target_rtf=1.0
    )
)
REPLY = _document(
    ShowReply(
        header=Header(sender="gesturer", conversation_id="c-1", seq=0, stamp_ns=0),
        symbol="car",
        accepted=False,
        reason="busy",
    )
)


def _set(document: dict, path: str, value) -> dict:
    changed = copy.deepcopy(document)
    *parents, last = path.split(".")
    node = changed
    for part in parents:
        node = node[part]
    if value is _DELETE:
        del node[last]
    else:
        node[last] = value
    return changed


_DELETE = object()

BROKEN = [
    ("anchoring.Clock", CLOCK, "extra", 1),  # an unknown field
    ("anchoring.Clock", CLOCK, "header.extra", 1),  # an unknown field in a nested object
    ("anchoring.Clock", CLOCK, "tick", -1),  # a bound
    ("anchoring.Clock", CLOCK, "tick", "3"),  # a string for an integer
    ("anchoring.Clock", CLOCK, "tick", None),  # null where a value is required
    ("anchoring.Clock", CLOCK, "tick", _DELETE),  # a required field missing
    ("anchoring.Clock", CLOCK, "header.sender", "World!"),  # a pattern
    ("anchoring.Clock", CLOCK, "header.protocol_version", 2),  # a constant
    ("anchoring.Clock", CLOCK, "kind", "Tock"),  # the kind
    ("anchoring.Clock", CLOCK, "target_rtf", 0.0),  # an exclusive bound of an optional field
    ("anchoring.Clock", CLOCK, "target_rtf", "fast"),  # the type of an optional field
    ("anchoring.Clock", CLOCK, "participants", ["ok", "Not Ok"]),  # a pattern inside a list
    ("anchoring.ShowReply", REPLY, "reason", "tired"),  # a string enum
    ("anchoring.ShowReply", REPLY, "accepted", 1),  # an integer for a boolean
    ("anchoring.ShowReply", REPLY, "header.conversation_id", "c" * 65),  # a length
]


@pytest.mark.parametrize("name, valid", [("anchoring.Clock", CLOCK), ("anchoring.ShowReply", REPLY)])
def test_valid_messages_pass_old_and_new_schemas(name, valid):
    for schema in (json.loads(schema_for(name)), json.loads(OLD[name])):
        assert not list(Draft202012Validator(schema).iter_errors(valid))


@pytest.mark.parametrize("name, valid, path, value", BROKEN, ids=[f"{n}:{p}={v!r}" for n, _, p, v in BROKEN])
def test_what_the_old_schemas_rejected_the_new_ones_reject(name, valid, path, value):
    broken = _set(valid, path, value)
    assert list(Draft202012Validator(json.loads(OLD[name])).iter_errors(broken)), "the old schema rejected it"
    assert list(Draft202012Validator(json.loads(schema_for(name))).iter_errors(broken)), "so must the new one"
    with pytest.raises(DecodeError):
        decode(json.dumps(broken).encode(), f"application/json;{name}")


def test_null_for_an_optional_field_is_no_longer_valid_but_still_decodes():
    with_null = _set(CLOCK, "target_rtf", None)
    assert not list(Draft202012Validator(json.loads(OLD["anchoring.Clock"])).iter_errors(with_null))
    errors = list(Draft202012Validator(json.loads(schema_for("anchoring.Clock"))).iter_errors(with_null))
    assert [e.json_path for e in errors] == ["$.target_rtf"]
    # receivers still take a null as absent (P-2.5: senders before the rule wrote it)
    assert decode(json.dumps(with_null).encode(), "application/json;anchoring.Clock").target_rtf is None
    without = _set(CLOCK, "target_rtf", _DELETE)
    assert not list(Draft202012Validator(json.loads(schema_for("anchoring.Clock"))).iter_errors(without))


def test_the_codec_leaves_out_fields_without_a_value():
    clock = Clock(header=Header(sender="world", seq=0, stamp_ns=0), tick=0, sim_time_ns=0, tick_period_ns=50)
    document = json.loads(encode(clock)[0])
    assert "target_rtf" not in document and document["participants"] == []
    assert decode(encode(clock)[0], "application/json;anchoring.Clock") == clock
