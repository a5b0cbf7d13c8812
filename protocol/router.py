"""A Zenoh router inside a Python process (the embedded default, and the compose service).

``config_file``: a native Zenoh JSON5 configuration (authentication, access control, TLS:
docs/security.md), applied first; the mode, the listen endpoints when given and multicast
scouting are set over it.
"""

from __future__ import annotations

import json
import sys
import threading
from pathlib import Path
from typing import cast

import zenoh

from protocol.bus_config import DEFAULT_ENDPOINT


def router_config(listen: list[str], multicast_scouting: bool = False, config_file: Path | None = None) -> zenoh.Config:
    config = zenoh.Config.from_file(str(config_file)) if config_file is not None else zenoh.Config()
    # zenoh's stubs give insert_json5 and close no return type (both return None)
    config.insert_json5("mode", json.dumps("router"))  # pyright: ignore[reportUnknownMemberType]
    if listen or config_file is None:
        config.insert_json5("listen/endpoints", json.dumps(listen or [DEFAULT_ENDPOINT]))  # pyright: ignore[reportUnknownMemberType]
    config.insert_json5("scouting/multicast/enabled", json.dumps(multicast_scouting))  # pyright: ignore[reportUnknownMemberType]
    return config


def run_router(
    listen: list[str], stop: threading.Event, multicast_scouting: bool = False, config_file: Path | None = None
) -> None:
    """Serve until ``stop`` is set. Prints one ``router ready`` line once listening."""
    config = router_config(listen, multicast_scouting, config_file)
    session = zenoh.open(config)
    try:
        configured = json.loads(config.get_json("listen/endpoints"))  # a list, or one per mode
        endpoints: list[str] = (
            cast("dict[str, list[str]]", configured).get("router", []) if isinstance(configured, dict) else configured
        )
        secured = " (with " + config_file.name + ")" if config_file is not None else ""
        print(f"router ready: listening on {', '.join(endpoints)}{secured}", flush=True)
        while not stop.wait(0.5):
            pass
    finally:
        session.close()  # pyright: ignore[reportUnknownMemberType]  (no return type in zenoh's stubs)
        print("router stopped", file=sys.stderr, flush=True)
