"""Base of every wire model: frozen, strict about extra fields, finite numbers, one header.

Bytes travel as base64 strings in JSON (DESIGN.md, "Messages"). Identifiers (agent ids,
symbols) are single key-expression chunks so they can be used inside key expressions.
"""

import base64
import binascii
from enum import IntEnum
from typing import Annotated, Any, ClassVar

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, PlainSerializer, WithJsonSchema

from protocol.identifiers import CONVERSATION_ID_PATTERN, IDENTIFIER_PATTERN
from protocol.version import PROTOCOL_VERSION, ProtocolVersion


def _b64_decode(value: object) -> bytes:
    if isinstance(value, bytes | bytearray):
        return bytes(value)
    if isinstance(value, memoryview):
        return value.tobytes()  # the same bytes as bytes(value), typed without the item format
    if isinstance(value, str):
        try:
            return base64.b64decode(value, validate=True)
        except (binascii.Error, ValueError) as error:
            raise ValueError(f"not valid base64: {error}") from None
    raise ValueError("expected base64 text")


Base64Bytes = Annotated[
    bytes,
    BeforeValidator(_b64_decode),
    PlainSerializer(lambda data: base64.b64encode(data).decode("ascii"), return_type=str, when_used="json"),
    WithJsonSchema({"type": "string", "contentEncoding": "base64"}),
]
"""Raw bytes in Python, standard base64 (no line breaks) in JSON."""


class WireIntEnum(IntEnum):
    """An integer enum on the wire, as Foxglove writes one in JSON Schema: ``oneOf`` of number
    constants titled by the member names, the enum titled by ``__schema_name__``."""

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema: Any, handler: Any) -> dict[str, Any]:
        return {
            "title": getattr(cls, "__schema_name__", cls.__name__),
            "oneOf": [{"title": member.name, "const": int(member.value)} for member in cls],
        }


AgentId = Annotated[str, Field(pattern=IDENTIFIER_PATTERN, description="agent id, one key-expression chunk")]
Symbol = Annotated[str, Field(pattern=IDENTIFIER_PATTERN, description="symbolic object name, e.g. 'car'")]
ConversationId = Annotated[str, Field(pattern=CONVERSATION_ID_PATTERN, max_length=64)]
NonNegativeInt = Annotated[int, Field(ge=0)]
StampNs = Annotated[int, Field(ge=0, description="simulation time, nanoseconds")]


def _schema_title(cls: type) -> str:
    return getattr(cls, "SCHEMA_NAME", cls.__name__)


class WireModel(BaseModel):
    """Frozen, no unknown fields, no NaN or infinity anywhere on the wire.

    In JSON Schema each model is titled by its schema name (``anchoring.Header``), as
    Foxglove titles its own (``foxglove.Pose``).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, model_title_generator=_schema_title)

    SCHEMA_NAME: ClassVar[str]


class Header(WireModel):
    """Carried by every anchoring message (not by the bare Foxglove visualization schemas)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.Header"

    sender: AgentId
    conversation_id: ConversationId = Field(default="", description="dialogue conversation, '' outside one")
    seq: NonNegativeInt = Field(description="per-sender sequence number, increasing by one")
    stamp_ns: StampNs
    protocol_version: ProtocolVersion = PROTOCOL_VERSION


class Message(WireModel):
    """An anchoring message: a header, and a ``kind`` that names its schema in JSON."""

    header: Header
