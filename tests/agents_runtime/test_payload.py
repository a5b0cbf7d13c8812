"""agents/runtime/payload.py: the header fields an agent reads from a sample, from the codec's
one parse; bad input of any shape (deep nesting included, issue 18) gives a default, never an
exception."""

import json

import pytest

from agents.runtime.payload import sender_of, stamp_of
from protocol.bus import Received
from protocol.codec import DecodeError, decode, encode
from protocol.messages import Header, ShowRequest

SHOW = "application/json;anchoring.ShowRequest"
DEEP = [b"[" * 1000, b'{"header": ' + b"[" * 1000, b'{"header": {"sender": ' + b"[" * 100_000, b'{"a":' * 5000]


def _sample(payload: bytes, encoding: str | None = SHOW) -> Received:
    return Received("anchoring/link/gesturer", payload, encoding, 0)


def _error(payload: bytes, encoding: str | None = SHOW) -> DecodeError:
    with pytest.raises(DecodeError) as caught:
        decode(payload, encoding, "link")
    return caught.value


def test_stamp_of_reads_a_non_negative_integer_stamp_only():
    assert stamp_of(_sample(json.dumps({"header": {"stamp_ns": 1500}}).encode()), "link") == 1500
    assert stamp_of(_sample(json.dumps({"header": {"stamp_ns": -1}}).encode()), "link") == 0
    assert stamp_of(_sample(json.dumps({"header": {"stamp_ns": True}}).encode()), "link") == 0
    assert stamp_of(_sample(json.dumps({"header": {"stamp_ns": "9"}}).encode()), "link") == 0
    assert stamp_of(_sample(b"\xff not json"), "link") == 0
    assert stamp_of(_sample(b"[1, 2]"), "link") == 0


def test_stamp_of_a_good_message_is_its_header_stamp_and_the_sample_is_parsed_once():
    message = ShowRequest(header=Header(sender="observer", seq=3, stamp_ns=7_000), symbol="car")
    sample = _sample(*encode(message))
    assert stamp_of(sample, "link") == 7_000
    assert sample.decode("link") is sample.decode("link")  # the kept outcome, not a second parse
    assert sample.decode("link") == message


def test_sender_of_reads_a_plausible_sender_only():
    assert sender_of(_error(json.dumps({"header": {"sender": "observer"}, "symbol": 3}).encode())) == "observer"
    assert sender_of(_error(json.dumps({"header": {"sender": "world"}}).encode())) is None  # reserved
    assert sender_of(_error(json.dumps({"header": {"sender": "gesturer-2"}}).encode())) == "gesturer-2"
    assert sender_of(_error(json.dumps({"header": {"sender": "Not An Id"}}).encode())) is None
    assert sender_of(_error(b"\xff not json")) is None
    assert sender_of(_error(json.dumps([1, 2]).encode())) is None


@pytest.mark.parametrize("payload", DEEP, ids=["1000 [", "header then 1000 [", "sender then 1e5 [", "5000 {"])
@pytest.mark.parametrize("encoding", [SHOW, None])
def test_deep_nesting_is_not_json_and_reads_as_no_header(payload, encoding):
    error = _error(payload, encoding)
    assert error.code == "not_json"
    assert sender_of(error) is None
    assert stamp_of(_sample(payload, encoding), "link") == 0


def test_a_deep_value_beside_a_readable_header_keeps_the_header():
    nested = "[" * 150 + "]" * 150  # within both parsers' limits: JSON, but no symbol
    header = '{"header": {"sender": "observer", "seq": 1, "stamp_ns": 40}, "kind": "ShowRequest"'
    payload = (header + ', "symbol": ' + nested + "}").encode()
    error = _error(payload)
    assert (error.code, error.field_path) == ("invalid", "symbol")
    assert sender_of(error) == "observer"
    assert stamp_of(_sample(payload), "link") == 40
