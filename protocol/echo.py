"""`anchoring echo KEYEXPR`: print every message on matching keys as it arrives (like ros2 topic echo)."""

from __future__ import annotations

import json
import sys
import threading
from typing import TextIO

from protocol.bus import Bus, Received
from protocol.codec import DecodeError
from protocol.json_types import is_json_array, is_json_object

_MAX_FIELD_CHARS = 120


def _shorten(value: object) -> object:
    """``value`` (decoded JSON) with long strings and lists cut, for one readable line."""
    if isinstance(value, str) and len(value) > _MAX_FIELD_CHARS:
        return f"{value[:40]}...<{len(value)} chars>"
    if is_json_object(value):
        return {k: _shorten(v) for k, v in value.items()}
    if is_json_array(value):
        shortened = [_shorten(v) for v in value[:20]]
        return shortened + ([f"...<{len(value)} items>"] if len(value) > 20 else [])
    return value


def format_sample(sample: Received, bus: Bus, full: bool = False) -> str:
    """One line: key, schema, and the decoded message (or the decode error), long fields cut."""
    family = bus.keys.family_of(sample.key)
    try:
        message = sample.decode(family)
    except DecodeError as error:
        return f"{sample.key}  !! {error.code}: {error}  ({len(sample.payload)} bytes)"
    body = message.model_dump(mode="json")
    return f"{sample.key}  [{message.SCHEMA_NAME}]  {json.dumps(body if full else _shorten(body))}"


def run_echo(
    bus: Bus, key_expr: str, stop: threading.Event, count: int | None, full: bool, out: TextIO = sys.stdout
) -> int:
    subscription = bus.subscribe(key_expr, capacity=10_000)
    printed = 0
    seen = bus.doorbell.rings
    while not stop.is_set() and (count is None or printed < count):
        seen = bus.wait_for_input(0.2, seen)
        for sample in subscription.drain():
            print(format_sample(sample, bus, full), file=out, flush=True)
            printed += 1
            if count is not None and printed >= count:
                break
    if subscription.inbox.dropped:
        print(f"(dropped {subscription.inbox.dropped} samples: printing was slower than the stream)", file=sys.stderr)
    return 0
