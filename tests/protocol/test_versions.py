"""Protocol 1.1 and 1.0 work together (P-8.2, P-8.4): what a 1.1 party sends without 1.1
features is a 1.0 message (checked against the 1.0 schemas kept in protocol/schemas/1.0),
1.0 messages decode as 1.1, and the minor version is told only to whoever asks for it.
(tests/conformance/test_kit.py runs a frozen 1.0 gesturer against the 1.1 kit; tests/test_demo.py
checks every message of a 1.1 session against the 1.0 schemas.)"""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
from hypothesis import HealthCheck, given, settings

from protocol.codec import decode, encode
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import MESSAGE_MODELS, AgentInfo, InfoRequest
from protocol.schemas import COMMITTED_SCHEMA_DIR
from protocol.version import PROTOCOL_MINOR
from tests.protocol.strategies import for_model

V1_0 = COMMITTED_SCHEMA_DIR / "1.0"
DATA = Path(__file__).resolve().parents[1] / "data"
OLD = sorted(p.stem for p in V1_0.glob("*.json"))


def validator_1_0(schema_name: str) -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(json.loads((V1_0 / f"{schema_name}.json").read_text(encoding="utf-8")))


def test_1_1_adds_and_removes_nothing_of_1_0():
    assert set(OLD) <= set(MESSAGE_MODELS), sorted(set(OLD) - set(MESSAGE_MODELS))
    assert len(OLD) == 40


def _uses_1_1_fields(message) -> bool:
    """The optional fields 1.1 added (P-8.5): the minor version, Foxglove's scene triangles and
    models; what 1.2 added (P-8.6): the place and bring tasks, a place's ``at``, a
    TaskResult without a symbol, the place truth event; what 1.3 added (P-8.7): FollowPath's
    ``frame``; and what 1.4 added (P-8.8): PerceptionInput's ``set_aside_xy_m``."""
    if getattr(message, "protocol_minor", None) is not None:
        return True
    if message.SCHEMA_NAME == "anchoring.PerceptionInput" and message.set_aside_xy_m is not None:
        return True
    if message.SCHEMA_NAME == "anchoring.FollowPath" and message.frame is not None:
        return True
    if message.SCHEMA_NAME == "anchoring.TaskRequest" and (message.action != "pick_up" or message.at is not None):
        return True
    if message.SCHEMA_NAME == "anchoring.TaskResult" and message.symbol is None:
        return True
    if message.SCHEMA_NAME == "anchoring.TruthEvent" and (message.event == "place" or message.at is not None):
        return True
    entities = getattr(message, "entities", None) or []
    return any(e.triangles is not None or e.models is not None for e in entities)


@pytest.mark.parametrize("schema_name", OLD)
def test_a_1_1_message_without_1_1_fields_is_a_valid_1_0_message(schema_name):
    model = MESSAGE_MODELS[schema_name]
    validator = validator_1_0(schema_name)

    @settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
    @given(for_model(model).filter(lambda m: not _uses_1_1_fields(m)))
    def check(message):
        document = json.loads(encode(message)[0])
        errors = [e.message for e in validator.iter_errors(document)]
        assert not errors, errors

    check()


def test_1_0_messages_decode_as_1_1():
    from recordings.reader import read_recording

    recording = read_recording(DATA / "golden.mcap")  # written by protocol 1.0
    decoded = [decode(m.data, m.encoding) for m in recording.messages if m.schema_name.startswith("anchoring.")]
    assert len(decoded) >= 20


def test_the_minor_version_only_goes_to_who_asks():
    """A 1.0 requester (empty payload, plain InfoRequest) gets an AgentInfo it can read; a 1.1
    requester learns the minor (P-8.4); the 1.0 schema refuses the 1.1 field (why P-2.7 says
    leave it out)."""
    from agents.runtime.shell import AgentShell
    from protocol.messages import Header

    network = MemoryNetwork()
    agent, asker = MemoryBus(network), MemoryBus(network)
    shell = AgentShell(agent, "gesturer", "gesturer")
    shell.open()
    try:
        header = Header(sender="tool", seq=0, stamp_ns=0)
        requests = {
            "empty": None,
            "1.0": InfoRequest(header=header),
            "1.1": InfoRequest(header=header, protocol_minor=1),
        }
        replies = {}
        for name, request in requests.items():
            import threading

            from protocol.bus import poll_until

            asked = threading.Thread(
                target=lambda n=name, r=request: replies.setdefault(
                    n, asker.request(agent.keys.info("gesturer"), r, 5.0)
                )
            )
            asked.start()
            assert poll_until(lambda n=name: shell.serve_info(False) or n in replies, 10.0)
            asked.join()
            (replies[name],) = replies[name]
        validator = validator_1_0("anchoring.AgentInfo")
        for name in ("empty", "1.0"):
            assert isinstance(replies[name].message, AgentInfo) and replies[name].message.protocol_minor is None
            assert b"protocol_minor" not in replies[name].payload
            assert not list(validator.iter_errors(json.loads(replies[name].payload)))
        assert replies["1.1"].message.protocol_minor == PROTOCOL_MINOR
        assert list(validator.iter_errors(json.loads(replies["1.1"].payload)))
    finally:
        shell.close()
