"""The wait for a message's tick: what an agent takes in stamped after its current Clock is
held until that Clock arrives.

The world publishes a tick's state messages just before that tick's Clock, and a peer may
already be at a tick this agent has not seen: acting on such a message at the older time
would stamp (and time) the reaction by which of the two arrived first, so the run would
depend on the machine's timing. Held items are released once the clock reaches their stamp;
the wall-clock bound only guards against a peer's bogus future stamp (a Clock is always close
behind a true one). While anything is held the agent owes no lockstep report: the world cannot
move past the tick of a wake message it has not been told was handled. Pure: the caller
passes simulation and wall time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass
class TickWait(Generic[T]):
    """Items with their simulation stamps, released when the clock reaches them.

    ``in_order``: release only the longest due prefix, in arrival order (an agent that handles
    a pass's wake messages as one batch keeps its batches in order); otherwise every due item,
    in arrival order. ``wall_limit_s``: after this much wall time an item is released anyway.
    """

    wall_limit_s: float = 2.0
    in_order: bool = False
    _held: list[tuple[int, float, T]] = field(default_factory=list)

    def hold(self, item: T, stamp_ns: int, wall_s: float) -> None:
        """Keep ``item`` (stamped ``stamp_ns``, taken in at wall time ``wall_s``) until due."""
        self._held.append((stamp_ns, wall_s + self.wall_limit_s, item))

    def release(self, now_ns: int, wall_s: float) -> list[T]:
        """The held items due at simulation time ``now_ns`` (or given up on at ``wall_s``)."""
        due = [stamp_ns <= now_ns or wall_s > give_up_s for stamp_ns, give_up_s, _ in self._held]
        if self.in_order:
            count = due.index(False) if False in due else len(due)
            due = [index < count for index in range(len(due))]
        released = [item for (_, _, item), ready in zip(self._held, due) if ready]
        self._held = [held for held, ready in zip(self._held, due) if not ready]
        return released

    @property
    def waiting(self) -> bool:
        return bool(self._held)
