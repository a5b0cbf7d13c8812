"""What an agent may read from a payload without decoding it into a message: the header's
sender (to answer an undecodable message, P-7.2) and its stamp (to wait for that tick)."""

from __future__ import annotations

import json

from protocol.keys import check_agent_id


def _header(payload: bytes) -> dict:
    try:
        document = json.loads(payload)
    except (ValueError, UnicodeDecodeError):
        return {}
    header = document.get("header") if isinstance(document, dict) else None
    return header if isinstance(header, dict) else {}


def sender_of(payload: bytes) -> str | None:
    """The ``header.sender`` of a payload, if it is a plausible agent id; else None."""
    sender = _header(payload).get("sender")
    if not isinstance(sender, str):
        return None
    try:
        return check_agent_id(sender)
    except ValueError:
        return None


def stamp_of(payload: bytes) -> int:
    """The ``header.stamp_ns`` of a payload (simulation ns), 0 when it has none."""
    stamp = _header(payload).get("stamp_ns")
    return stamp if isinstance(stamp, int) and not isinstance(stamp, bool) and stamp >= 0 else 0
