"""What an agent reads from a sample's header before or instead of handling the message: the
sender of an undecodable payload (to answer it, P-7.2) and a sample's stamp (to wait for that
tick).

Both come from the codec's one parse (protocol/codec.py, with its size and nesting guards):
the decoded message's header, or for bad input the header object the codec read, kept on its
DecodeError. Nothing here parses a payload, so nothing here can fail on one (P-7.1).
"""

from __future__ import annotations

from protocol.bus import Received
from protocol.codec import DecodeError
from protocol.keys import check_agent_id
from protocol.messages import Family, Message


def sender_of(error: DecodeError) -> str | None:
    """The ``header.sender`` of an undecodable payload, if it is a plausible agent id; else None."""
    sender = error.header.get("sender")
    if not isinstance(sender, str):
        return None
    try:
        return check_agent_id(sender)
    except ValueError:
        return None


def stamp_of(sample: Received, family: str | Family) -> int:
    """The ``header.stamp_ns`` of a sample (simulation ns) decoded as ``family``, 0 when it has
    none; for an undecodable sample, the stamp its header gives, if a non-negative integer."""
    try:
        message = sample.decode(family)
    except DecodeError as error:
        stamp = error.header.get("stamp_ns")
        return stamp if isinstance(stamp, int) and not isinstance(stamp, bool) and stamp >= 0 else 0
    return message.header.stamp_ns if isinstance(message, Message) else 0
