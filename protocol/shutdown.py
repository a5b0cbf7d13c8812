"""Stop on SIGINT/SIGTERM: handlers only set an Event; the main loop sees it and closes cleanly."""

from __future__ import annotations

import signal
import threading


def stop_on_signals(stop: threading.Event | None = None) -> threading.Event:
    """Install SIGINT and SIGTERM handlers (main thread only) that set and return ``stop``."""
    stop = stop or threading.Event()

    def _handler(_signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    return stop
