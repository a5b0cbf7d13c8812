"""`anchoring health [AGENT ...] [--world] [--clock]`: exit 0 when the bus answers as expected.

For container healthchecks and scripts: opening the session checks the router (a Zenoh
client cannot open one without it); each AGENT must have its liveliness token on the bus;
``--world`` waits for the world to answer its prior-map query (P-6.8), which it does from the
start; ``--clock`` waits for one Clock from the world, which comes only once the session has
begun (at the first task, P-4.14).
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def _health(args: argparse.Namespace) -> int:
    from protocol.bus_config import BusConfigError, bus_config_from_args
    from protocol.zenoh_bus import ZenohBus

    try:
        config = bus_config_from_args(args, os.environ)
    except BusConfigError as error:
        print(f"health: {error}", file=sys.stderr)
        return 2
    try:
        bus = ZenohBus(config)
    except Exception as error:  # noqa: BLE001 - zenoh's own error type; the message says enough
        print(f"health: no router at {config.connect}: {error}", file=sys.stderr)
        return 1
    with bus:
        deadline = time.monotonic() + args.timeout_s
        clock = bus.subscribe(bus.keys.clock(), capacity=1) if args.clock else None
        presence = bus.watch_presence(bus.keys.presence_all())
        missing = set(args.agents)
        if args.world:
            from agents.runtime.world_model import StartupError, fetch_prior_map

            try:
                fetch_prior_map(bus, args.timeout_s)
            except StartupError as error:
                print(f"health: {error}", file=sys.stderr)
                return 1
        while missing or (clock is not None and clock.inbox.received == 0):
            remaining_s = deadline - time.monotonic()
            if remaining_s <= 0:
                what = sorted(missing) + (
                    ["the world's clock"] if clock is not None and clock.inbox.received == 0 else []
                )
                print(f"health: not seen within {args.timeout_s:g} s: {', '.join(what)}", file=sys.stderr)
                return 1
            event = presence.get(timeout_s=min(0.1, remaining_s))
            if event is not None and event.alive:
                missing.discard(event.agent_id)
    return 0


def register(registry) -> None:
    from protocol.bus_config import add_bus_arguments

    parser = registry.add(
        "health", "check the router, agents' presence and the world's clock (for healthchecks)", _health
    )
    parser.add_argument("agents", nargs="*", metavar="AGENT", help="agent ids whose liveliness token must be present")
    parser.add_argument("--world", action="store_true", help="also wait for the world to answer (its prior map)")
    parser.add_argument(
        "--clock", action="store_true", help="also wait for a Clock from the world (it ticks from the first task on)"
    )
    parser.add_argument("--timeout-s", type=float, default=5.0, help="wall seconds to wait (5)")
    add_bus_arguments(parser)
