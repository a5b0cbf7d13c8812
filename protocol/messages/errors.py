"""The typed error: every rejected input is answered or logged with one of these (P-7.x)."""

from typing import ClassVar, Literal

from pydantic import Field

from protocol.messages.base import Message, NonNegativeInt

ErrorCode = Literal[
    "not_json",
    "unknown_schema",
    "invalid",
    "unsupported_version",
    "too_large",
    "wrong_key",
    "unknown_agent",
    "bad_command",
    "out_of_order",
    "busy",
    "internal",
]


class ProtocolError(Message):
    """Why an input was rejected; ``field_path`` points into the offending message (a.b[2].c)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ProtocolError"
    kind: Literal["ProtocolError"] = "ProtocolError"
    code: ErrorCode
    detail: str
    field_path: str = ""
    in_reply_to_schema: str = ""
    in_reply_to_seq: NonNegativeInt | None = Field(default=None, description="header.seq of the rejected message")
