"""The recorder process: every key under the root into one MCAP file per session.

A thin shell: drain the inbox, hand each sample to the SessionWriter, report progress.
It subscribes with a large bounded inbox and reports any drops; on SIGINT/SIGTERM it
finishes the file (summary and footer) before exiting.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path
from typing import TextIO

from protocol.bus import Bus
from recordings.session_writer import SessionWriter

INBOX_CAPACITY = 200_000


def run_recorder(
    bus: Bus,
    writer: SessionWriter,
    stop: threading.Event,
    report: TextIO = sys.stderr,
    report_period_s: float = 5.0,
    recorder_id: str = "recorder",
) -> dict[str, int]:
    subscription = bus.subscribe(bus.keys.everything(), capacity=INBOX_CAPACITY)
    # declared after the subscriber on the same session: whoever sees the token knows
    # that the router has the subscription too
    token = bus.declare_presence(recorder_id)
    print("recorder ready", file=report, flush=True)
    seen = bus.doorbell.rings
    last_report = time.monotonic()
    try:
        while not stop.is_set():
            seen = bus.wait_for_input(0.1, seen)
            for sample in subscription.drain():
                writer.write(sample)
            writer.maybe_flush()
            if time.monotonic() - last_report >= report_period_s:
                last_report = time.monotonic()
                print(
                    f"recorder: {writer.stats.messages} messages, {writer.stats.bytes} bytes, "
                    f"{subscription.inbox.dropped} dropped",
                    file=report,
                    flush=True,
                )
        for sample in subscription.drain():
            writer.write(sample)
    finally:
        token.close()
        subscription.close()
        dropped = subscription.inbox.dropped
        writer.add_metadata("anchoring.recorder.drops", {"dropped": str(dropped)})
        writer.close()
    result = {
        "messages": writer.stats.messages,
        "bytes": writer.stats.bytes,
        "undecodable": writer.stats.undecodable,
        "dropped": dropped,
    }
    print(
        f"recorder: wrote {result['messages']} messages ({result['bytes']} bytes, "
        f"{result['undecodable']} undecodable), dropped {dropped}",
        file=report,
        flush=True,
    )
    return result


def git_revision(repo: Path) -> str:
    import subprocess

    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
