"""Run one agent node on a Zenoh session until a signal: the part of every agent's
``anchoring <agent>`` command that is not about the agent."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from protocol.bus_config import BusConfig


def serve_node(
    config: BusConfig,
    stop: threading.Event,
    make_node: Callable[[Any], Any],
    ready_line: Callable[[Any], str],
    log: Callable[[str], None],
) -> int:
    """Open the session, ``make_node(bus)``, open it, log ``ready_line(bus)``, run until
    ``stop``, close, log where simulation time stood. Exit status: 0, or 1 without a router or
    when ``make_node`` cannot learn the robot's body or map from the world (StartupError)."""
    from agents.runtime.world_model import StartupError
    from protocol.zenoh_bus import BusUnavailable, ZenohBus

    try:
        bus = ZenohBus(config)
    except BusUnavailable as error:
        log(str(error))
        return 1
    with bus:
        try:
            node = make_node(bus)
        except StartupError as error:
            log(str(error))
            return 1
        node.open()
        log(ready_line(bus))
        try:
            node.run(stop)
        finally:
            node.close()
        log(f"stopped at t = {node.shell.now_ns / 1e9:.2f} s sim; {dict(node.shell.counters)}")
    return 0
