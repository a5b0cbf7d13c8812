"""Malformed input of every kind gives the one typed DecodeError, never another exception."""

import contextlib
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.codec import MAX_PAYLOAD_BYTES, DecodeError, decode, encode
from protocol.messages import FAMILIES, MESSAGE_MODELS, FollowPath, Header, Point2D, ShowRequest

GOOD = ShowRequest(header=Header(sender="observer", conversation_id="c1", seq=1, stamp_ns=5), symbol="car")
GOOD_BYTES, GOOD_ENCODING = encode(GOOD)
ENCODINGS = [None, "", "text/plain", GOOD_ENCODING, "application/json;anchoring.Nope", "application/json;"] + [
    f"application/json;{name}" for name in MESSAGE_MODELS
]


def _code(payload, encoding=GOOD_ENCODING, family="link"):
    with pytest.raises(DecodeError) as caught:
        decode(payload, encoding, family)
    return caught.value


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=512), st.sampled_from(ENCODINGS), st.sampled_from([None, *FAMILIES]))
def test_random_bytes_only_raise_decode_error(payload, encoding, family):
    try:
        decode(payload, encoding, family)
    except DecodeError as error:
        assert error.code in ("not_json", "invalid", "unknown_schema", "wrong_key", "unsupported_version")


@settings(max_examples=200, deadline=None)
@given(
    st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3),
        max_leaves=12,
    ),
    st.sampled_from(ENCODINGS),
)
def test_random_json_only_raises_decode_error(document, encoding):
    with contextlib.suppress(DecodeError):
        decode(json.dumps(document).encode(), encoding, None)


@pytest.mark.parametrize("cut", [1, 10, len(GOOD_BYTES) // 2, len(GOOD_BYTES) - 1])
def test_truncated_json(cut):
    assert _code(GOOD_BYTES[:cut]).code == "not_json"


def test_wrong_type_names_the_field():
    error = _code(GOOD_BYTES.replace(b'"car"', b"42"))
    assert (error.code, error.field_path) == ("invalid", "symbol")


def test_numeric_string_is_not_a_number():
    document = json.loads(GOOD_BYTES)
    document["header"]["seq"] = "1"
    error = _code(json.dumps(document).encode())
    assert (error.code, error.field_path) == ("invalid", "header.seq")


def test_extra_field_rejected():
    document = json.loads(GOOD_BYTES)
    document["colour"] = "red"
    error = _code(json.dumps(document).encode())
    assert (error.code, error.field_path) == ("invalid", "colour")


def test_missing_field_rejected():
    document = json.loads(GOOD_BYTES)
    del document["header"]["stamp_ns"]
    error = _code(json.dumps(document).encode())
    assert (error.code, error.field_path) == ("invalid", "header.stamp_ns")


def test_unknown_schema_name():
    assert _code(GOOD_BYTES, "application/json;anchoring.Teleport").code == "unknown_schema"


def test_kind_contradicting_encoding():
    assert _code(GOOD_BYTES, "application/json;anchoring.PleasePoint").code == "invalid"


def test_message_on_the_wrong_key_family():
    assert _code(GOOD_BYTES, GOOD_ENCODING, "cmd").code == "wrong_key"


@pytest.mark.parametrize("version", [0, 2, 99])
def test_unsupported_protocol_version(version):
    document = json.loads(GOOD_BYTES)
    document["header"]["protocol_version"] = version
    error = _code(json.dumps(document).encode())
    assert (error.code, error.field_path) == ("unsupported_version", "header.protocol_version")


def test_future_version_with_unknown_fields_reports_the_version():
    document = json.loads(GOOD_BYTES)
    document["header"]["protocol_version"] = 2
    document["new_in_v2"] = True
    assert _code(json.dumps(document).encode()).code == "unsupported_version"


def test_nan_and_infinity_rejected():
    for token in (b"NaN", b"Infinity", b"-Infinity"):
        payload = encode(
            FollowPath(
                header=GOOD.header,
                command_id=1,
                waypoints=[Point2D(x_m=1.0, y_m=0.0)],
                linear_speed_m_s=0.4,
                angular_speed_rad_s=0.1,
            )
        )[0].replace(b"1.0", token, 1)
        assert _code(payload, "application/json;anchoring.FollowPath", "cmd").code == "invalid"


def test_too_large_payload():
    assert _code(b" " * (MAX_PAYLOAD_BYTES + 1)).code == "too_large"


def test_not_an_object():
    for payload in (b"[]", b"1", b'"x"', b"null"):
        assert _code(payload).code == "invalid"


def test_deeply_nested_json():
    assert _code(b"[" * 100_000 + b"]" * 100_000, None, None).code in ("not_json", "invalid")


def test_invalid_base64():
    payload = b'{"timestamp":{"sec":0,"nsec":0},"frame_id":"cam","data":"not base64!","format":"png"}'
    assert _code(payload, "application/json;foxglove.CompressedImage", "viz").field_path == "data"


def test_decode_error_carries_the_rejected_seq():
    """P-7.2: an answer to bad input names the rejected message's seq when its header is readable."""
    assert _code(GOOD_BYTES.replace(b'"car"', b"42")).seq == 1
    assert _code(GOOD_BYTES[:10]).seq is None  # no header to read
    document = json.loads(GOOD_BYTES)
    document["header"]["seq"] = -3
    assert _code(json.dumps(document).encode()).seq is None  # not a valid seq: nothing claimed


def test_lone_surrogate_names_its_field():
    payload = GOOD_BYTES.replace(b'"car"', b'"ca\\ud800r"')
    error = _code(payload)
    assert (error.code, error.field_path) == ("invalid", "symbol")
    assert "surrogate" in error.detail
