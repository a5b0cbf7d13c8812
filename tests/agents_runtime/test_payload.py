"""agents/runtime/payload.py: the header fields an agent reads from undecodable payloads."""

import json

from agents.runtime.payload import sender_of, stamp_of


def test_stamp_of_reads_a_non_negative_integer_stamp_only():
    assert stamp_of(json.dumps({"header": {"stamp_ns": 1500}}).encode()) == 1500
    assert stamp_of(json.dumps({"header": {"stamp_ns": -1}}).encode()) == 0
    assert stamp_of(json.dumps({"header": {"stamp_ns": True}}).encode()) == 0
    assert stamp_of(json.dumps({"header": {"stamp_ns": "9"}}).encode()) == 0
    assert stamp_of(b"\xff not json") == 0
    assert stamp_of(b"[1, 2]") == 0


def test_sender_of_refuses_reserved_ids():
    assert sender_of(json.dumps({"header": {"sender": "world"}}).encode()) is None
    assert sender_of(json.dumps({"header": {"sender": "gesturer-2"}}).encode()) == "gesturer-2"
