"""The view process (`anchoring view`): every key under the root, live, to Foxglove.

A thin shell like the recorder's: Zenoh's callback only copies each sample into a bounded
inbox (the oldest dropped and counted when the view falls behind), and this loop feeds the
inbox to the FoxgloveBridge. The view publishes nothing, declares no presence and takes no
part in the lockstep, so the session never waits for it (P-4.x counts participants only).
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO

from protocol.bus import Bus
from recordings.view import FoxgloveBridge

VIEW_INBOX_CAPACITY = 4096


def run_view(
    bus: Bus,
    bridge: FoxgloveBridge,
    stop: threading.Event,
    report: TextIO = sys.stderr,
    report_period_s: float = 5.0,
    host: str = "127.0.0.1",
) -> dict[str, int]:
    subscription = bus.subscribe(bus.keys.everything(), capacity=VIEW_INBOX_CAPACITY)
    presence = bus.watch_presence(bus.keys.presence_all())
    print(
        f"view ready: ws://{host}:{bridge.port} (Foxglove: Open connection, Foxglove WebSocket)",
        file=report,
        flush=True,
    )
    seen = bus.doorbell.rings
    last_report = time.monotonic()
    try:
        while not stop.is_set():
            seen = bus.wait_for_input(0.1, seen)
            for event in presence.drain():
                if event.alive and event.agent_id is not None:
                    bridge.prepare_agent(event.agent_id)
            for sample in subscription.drain():
                bridge.feed(sample.key, sample.payload, sample.encoding)
            if time.monotonic() - last_report >= report_period_s:
                last_report = time.monotonic()
                print(
                    f"view: {bridge.stats.bridged} bridged on {bridge.stats.channels} channels, "
                    f"{subscription.inbox.dropped} dropped, sim time {bridge.sim_time_ns / 1e9:.2f} s",
                    file=report,
                    flush=True,
                )
    finally:
        presence.close()
        subscription.close()
    result = {
        "bridged": bridge.stats.bridged,
        "not_bridged": bridge.stats.not_bridged,
        "dropped": subscription.inbox.dropped,
        "channels": bridge.stats.channels,
        "cpu_ms": round(time.process_time() * 1000),
    }
    print(
        f"view: bridged {result['bridged']} messages on {result['channels']} channels, "
        f"{result['not_bridged']} not bridged (no known schema), {result['dropped']} dropped, "
        f"{result['cpu_ms']} ms of CPU",
        file=report,
        flush=True,
    )
    return result
