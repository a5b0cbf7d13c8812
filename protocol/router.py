"""A Zenoh router inside a Python process (the embedded default, and the compose service)."""

from __future__ import annotations

import json
import sys
import threading

import zenoh

from protocol.bus_config import DEFAULT_ENDPOINT


def router_config(listen: list[str], multicast_scouting: bool = False) -> zenoh.Config:
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("router"))
    config.insert_json5("listen/endpoints", json.dumps(listen or [DEFAULT_ENDPOINT]))
    config.insert_json5("scouting/multicast/enabled", json.dumps(multicast_scouting))
    return config


def run_router(listen: list[str], stop: threading.Event, multicast_scouting: bool = False) -> None:
    """Serve until ``stop`` is set. Prints one ``router ready`` line once listening."""
    session = zenoh.open(router_config(listen, multicast_scouting))
    try:
        print(f"router ready: listening on {', '.join(listen or [DEFAULT_ENDPOINT])}", flush=True)
        while not stop.wait(0.5):
            pass
    finally:
        session.close()
        print("router stopped", file=sys.stderr, flush=True)
