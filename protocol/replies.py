"""The ProtocolError that answers an undecodable input (P-7.2), built in one place.

Every receiver that answers bad input (agents on link, tasks and info; the world on commands and
queries) says the same things about it: the code, the detail, the field, the rejected schema
when known and, when its header could be read, the rejected message's ``header.seq``.
"""

from __future__ import annotations

from protocol.codec import DecodeError
from protocol.messages import Header, ProtocolError

DETAIL_CHARS = 500


def decode_error_reply(header: Header, error: DecodeError) -> ProtocolError:
    """A ProtocolError with ``header`` (the answerer's next) answering ``error``."""
    return ProtocolError(
        header=header,
        code=error.code,
        detail=error.detail[:DETAIL_CHARS],
        field_path=error.field_path,
        in_reply_to_schema=error.schema_name,
        in_reply_to_seq=error.seq,
    )
