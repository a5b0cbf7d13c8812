"""Every wire model survives encode -> decode unchanged, on its own key family too, and what
the codec sends is valid under the model's committed JSON Schema (what `anchoring validate`
checks a recording with)."""

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from jsonschema import Draft202012Validator

from protocol.codec import decode, encode, encoding_for
from protocol.messages import FAMILIES, MESSAGE_MODELS
from protocol.schemas import schema_for
from tests.protocol.strategies import for_model

MODELS = sorted(MESSAGE_MODELS.items())


@pytest.mark.parametrize("schema_name,model", MODELS, ids=[name for name, _ in MODELS])
def test_round_trip(schema_name, model):
    families = [family for family in FAMILIES.values() if family.accepts(model)]
    assert families, f"{schema_name} is carried on no key family"
    validator = Draft202012Validator(json.loads(schema_for(schema_name)))

    @settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
    @given(for_model(model), st.sampled_from(families))
    def check(message, family):
        payload, encoding = encode(message)
        assert encoding == encoding_for(model) == f"application/json;{schema_name}"
        assert decode(payload, encoding, family.name) == message
        assert decode(payload, encoding) == message
        errors = [error.message for error in validator.iter_errors(json.loads(payload))]
        assert not errors, errors

    check()


def test_anchoring_messages_decode_by_kind_without_encoding():
    """A payload whose transport lost the encoding still decodes, by its ``kind``."""
    from protocol.messages import Header, ShowRequest

    message = ShowRequest(header=Header(sender="observer", conversation_id="c1", seq=3, stamp_ns=10), symbol="car")
    payload, _ = encode(message)
    assert decode(payload, None, "link") == message
