"""The wait for a message's tick: what an agent takes in stamped after its current Clock is
held until that Clock arrives, and refused once a Clock shows nobody honest could have sent it.

The world publishes a tick's state messages just before that tick's Clock, and a peer may
already be at a tick this agent has not seen: acting on such a message at the older time
would stamp (and time) the reaction by which of the two arrived first, so the run would
depend on the machine's timing. Held items are released once the clock reaches their stamp.

The bounded-stamp rule (P-4.15): every honest stamp ``s`` comes from a Clock the world
published before the message (a peer stamps with the Clock it has seen; the world publishes a
tick's state just before that tick's Clock), and one router forwards what it receives in
order. So every Clock that arrives *after* an honest message is at or after its stamp. A held
message overtaken by a Clock still before its stamp (a new tick, or the world re-sending the
current one while it waits) is refused at once: a far-future stamp costs at most one Clock
interval and never freezes time. There is no wall-clock limit. While anything is held the
agent owes no lockstep report: the world cannot move past the tick of a wake message it has
not been told was handled. Pure: the caller passes simulation time and arrival counts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class Released(Generic[T]):
    """One pass's outcome: ``due`` items in arrival order, and ``refused`` ones (bogus stamps)."""

    due: list[T]
    refused: list[T]


@dataclass
class TickWait(Generic[T]):
    """Items with their simulation stamps and arrival counts, released when the clock reaches
    them and refused when a later-arrived Clock is still before them.

    ``in_order``: release only the longest due prefix, in arrival order (an agent that handles
    a pass's wake messages as one batch keeps its batches in order); otherwise every due item,
    in arrival order. A refused item never blocks the ones behind it.
    """

    in_order: bool = False
    _held: list[tuple[int, int, T]] = field(default_factory=list)

    def hold(self, item: T, stamp_ns: int, arrival: int) -> None:
        """Keep ``item`` (stamped ``stamp_ns``, the session's ``arrival``-th sample) until due."""
        self._held.append((stamp_ns, arrival, item))

    def release(self, now_ns: int, clock_arrival: int) -> Released[T]:
        """What is due at simulation time ``now_ns`` (the Clock that arrived ``clock_arrival``-th;
        ``now_ns`` -1 before the first Clock) and what that Clock proves bogus."""
        refused = [
            item
            for stamp_ns, arrival, item in self._held
            if stamp_ns > now_ns and now_ns >= 0 and clock_arrival > arrival
        ]
        kept = [held for held in self._held if not (held[0] > now_ns and now_ns >= 0 and clock_arrival > held[1])]
        due = [stamp_ns <= now_ns for stamp_ns, _, _ in kept]
        if self.in_order:
            count = due.index(False) if False in due else len(due)
            due = [index < count for index in range(len(due))]
        released = [item for (_, _, item), ready in zip(kept, due) if ready]
        self._held = [held for held, ready in zip(kept, due) if not ready]
        return Released(released, refused)

    def flush(self) -> list[T]:
        """Everything held, in arrival order, and nothing held after (no Clock will come)."""
        flushed, self._held = [item for _, _, item in self._held], []
        return flushed

    @property
    def waiting(self) -> bool:
        return bool(self._held)
