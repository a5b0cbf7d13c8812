"""What an agent asks the world once at start-up: its own body and the room's prior map
(protocol 1.1, P-6.7 and P-6.8), as a real robot reads its URDF and its map file.

Both are queries with an empty payload; they are answered whatever the world's clock (before
tick 0 too). The world may start after the agent (a launcher, docker-compose), so an
unanswered query is repeated until ``timeout_s`` of wall time has passed (start-up is outside
the simulation). A ProtocolError answer or a reply of the wrong kind is final.
"""

from __future__ import annotations

import threading
import time
from typing import TypeVar

from protocol.bus import Bus
from protocol.messages import PriorMap, ProtocolError, RobotDescription, WireModel

WORLD_WAIT_S = 120.0
RETRY_S = 2.0  # wall seconds one query may take
RETRY_PAUSE_S = 0.05
"""Wall seconds between unanswered tries: a query that no world serves yet comes back at once,
so asking again soon costs little, and the agent is up within this much of the world (at 0.5 s,
a quarter of RETRY_S, each agent's start-up waited 0.25 s for it on average)."""


W = TypeVar("W", bound=WireModel)


class StartupError(RuntimeError):
    """The world did not describe the robot or the room; the message says what to check."""


def _ask(bus: Bus, key: str, kind: type[W], what: str, timeout_s: float, stop: threading.Event | None) -> W:
    deadline = time.monotonic() + timeout_s
    pause = stop or threading.Event()  # wait between tries, cut short by a stop signal
    while True:
        remaining_s = deadline - time.monotonic()
        if remaining_s <= 0 or (stop is not None and stop.is_set()):
            raise StartupError(
                f"no {what} from the world on {key} within {timeout_s:g} s: is a protocol 1.1 world running "
                "on this bus (same router and root)?"
            )
        for reply in bus.request(key, None, min(RETRY_S, remaining_s)):
            if isinstance(reply.message, kind):
                return reply.message
            if isinstance(reply.message, ProtocolError):
                raise StartupError(
                    f"the world refused the {what} on {key}: {reply.message.code}: {reply.message.detail}"
                )
            raise StartupError(f"the world answered {key} with {reply.message or reply.error}, not a {what}")
        pause.wait(min(RETRY_PAUSE_S, max(deadline - time.monotonic(), 0.0)))  # no world yet: ask again soon


def fetch_description(
    bus: Bus, agent_id: str, timeout_s: float = WORLD_WAIT_S, stop: threading.Event | None = None
) -> RobotDescription:
    """Robot ``agent_id``'s RobotDescription from the world (P-6.7); StartupError if none comes."""
    description = _ask(bus, bus.keys.description(agent_id), RobotDescription, "robot description", timeout_s, stop)
    if description.agent_id != agent_id:
        raise StartupError(f"the world described {description.agent_id!r} when asked for {agent_id!r}")
    return description


def fetch_prior_map(bus: Bus, timeout_s: float = WORLD_WAIT_S, stop: threading.Event | None = None) -> PriorMap:
    """The room's PriorMap from the world (P-6.8); StartupError if none comes."""
    return _ask(bus, bus.keys.prior_map(), PriorMap, "prior map", timeout_s, stop)
