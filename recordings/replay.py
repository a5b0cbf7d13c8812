"""`anchoring replay FILE`: republish a recording on Zenoh with its timing, keys and encodings.

Replay paces to the wall clock on purpose (the recorded log times, divided by ``rate``);
waits use the stop Event, so Ctrl-C ends it at once. ``rate`` None publishes as fast as
possible. Key filtering uses Zenoh's own key-expression rules.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from protocol.bus import Bus
from recordings.reader import RecordedMessage, Recording
from recordings.view import FoxgloveBridge


@dataclass
class ReplayStats:
    published: int = 0
    loops: int = 0


def select_messages(recording: Recording, key_expr: str | None, start_offset_s: float) -> list[RecordedMessage]:
    if not recording.messages:
        return []
    start_ns = recording.messages[0].log_time_ns + int(start_offset_s * 1e9)
    selector = zenoh.KeyExpr(key_expr) if key_expr else None
    return [
        m
        for m in recording.messages
        if m.log_time_ns >= start_ns and (selector is None or selector.intersects(zenoh.KeyExpr(m.key)))
    ]


def replay(
    messages: list[RecordedMessage],
    bus: Bus | None,
    stop: threading.Event,
    rate: float | None = 1.0,
    loop: bool = False,
    resume: threading.Event | None = None,
    progress: Callable[[int, int], None] | None = None,
    view: FoxgloveBridge | None = None,
) -> ReplayStats:
    """Publish ``messages`` in order on ``bus`` and/or serve them on ``view``; with ``resume``
    given, wait for it first (start paused)."""
    stats = ReplayStats()
    if resume is not None:
        while not stop.is_set() and not resume.wait(0.1):
            pass
    while messages and not stop.is_set():
        origin_ns = messages[0].log_time_ns
        wall_start = time.monotonic()
        for index, message in enumerate(messages):
            if rate is not None:
                due = wall_start + (message.log_time_ns - origin_ns) / 1e9 / rate
                if stop.wait(max(0.0, due - time.monotonic())):
                    return stats
            elif stop.is_set():
                return stats
            if bus is not None:
                bus.publish_raw(message.key, message.data, message.encoding)
            if view is not None:
                view.feed(message.key, message.data, message.encoding)
            stats.published += 1
            if progress is not None:
                progress(index + 1, len(messages))
        stats.loops += 1
        if not loop:
            break
    return stats
