"""The lockstep rule: when the world may advance from one tick to the next. Pure.

Simulation time must not race an agent that is still computing (DESIGN.md, "Time"). The
world publishes ``Clock(tick=k)`` and may then advance to ``k + 1`` only when every
*participant* allows it. A participant ``A`` allows it when both hold:

1. **Done with tick k.** A's latest lockstep message is ``TickAck(tick >= k)``, or an
   ``IdleUntil(until_ns)`` with ``until_ns`` null (idle until woken) or greater than the
   stamp of tick ``k`` (A needs no tick before ``until_ns``; the tick at or after it is
   waited for like any other).
2. **Nothing unread.** That message's ``wake_seen`` is at least the number of *wake messages*
   the world knows were sent to A: every message on A's state keys (``world/A/state/**``:
   the world's own, counted as it publishes them, and any other process's it sees there) and
   every message it saw on ``link/A`` and ``tasks/A``. An agent
   counts each message it consumes on those keys and reports the total. So a message sent to
   A at tick k is handled by A at tick k, whether it arrived before or after A's first ack.

Participants are the configured agent ids that are present (liveliness token). An agent that
disappears stops counting at once; one that appears is counted from the current tick (the
world re-sends the clock so it can answer), with its wake count from zero, so a restarted
agent (counting from zero itself) is not waited for forever. An agent must therefore declare
its subscriptions to its wake keys before its liveliness token.

A reconnect is not a restart (P-4.17): when a process's session drops and comes back (SIGSTOP
past the lease, a paused router), its token appears again but the agent keeps its running
count. So the first report after an appearance that counts more than the world does since
the appearance is taken as that agent's count from then on. Nothing is counted twice: one
router forwards in order, so every wake the agent counted before that report reached the world
before it (and the world counts a pass's wakes before its reports). Nothing here reads a
clock: the caller passes stamps, so the rule is tested without a bus or time.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class LockstepReport:
    """One agent's latest lockstep message, decoded: an ack or an idle declaration."""

    agent_id: str
    tick: int
    wake_seen: int
    idle: bool = False
    until_ns: int | None = None


@dataclass
class Lockstep:
    """Tracks participants, their reports and the wake messages sent to them.

    ``candidates`` None means any agent that declares presence takes part; otherwise only
    those ids do. ``enabled`` False disables waiting altogether (a world with no agents).
    """

    candidates: frozenset[str] | None = None
    enabled: bool = True
    present: set[str] = field(default_factory=set)
    reports: dict[str, LockstepReport] = field(default_factory=dict)
    wake_sent: dict[str, int] = field(default_factory=dict)
    rejoined: set[str] = field(default_factory=set)

    def appeared(self, agent_id: str) -> bool:
        """Returns True when the agent becomes a participant (the caller re-sends the clock).

        Its wake count starts from zero: what was sent before it was there is not its to read.
        A report that arrived just before its presence did is kept.
        """
        if self.candidates is not None and agent_id not in self.candidates:
            return False
        if agent_id in self.present:
            return False
        self.present.add(agent_id)
        self.wake_sent[agent_id] = 0
        self.rejoined.add(agent_id)
        return True

    def disappeared(self, agent_id: str) -> None:
        """The agent (this instance of it) is gone: forget its reports."""
        self.present.discard(agent_id)
        self.reports.pop(agent_id, None)
        self.rejoined.discard(agent_id)

    @property
    def participants(self) -> list[str]:
        return sorted(self.present) if self.enabled else []

    def wake(self, agent_id: str, count: int = 1) -> None:
        """The world published (or saw) ``count`` wake messages addressed to ``agent_id``."""
        self.wake_sent[agent_id] = self.wake_sent.get(agent_id, 0) + count

    def report(self, message: LockstepReport) -> None:
        """Keep the newest report: a later tick, or the same tick with more wakes consumed."""
        if message.agent_id in self.present and message.agent_id in self.rejoined:
            self.rejoined.discard(message.agent_id)  # the first report since it appeared (P-4.17)
            if message.wake_seen > self.wake_sent.get(message.agent_id, 0):
                self.wake_sent[message.agent_id] = message.wake_seen  # reconnected, not restarted
        old = self.reports.get(message.agent_id)
        if old is None or (message.tick, message.wake_seen) >= (old.tick, old.wake_seen):
            self.reports[message.agent_id] = message

    def allows(self, agent_id: str, tick: int, tick_stamp_ns: int) -> bool:
        """Whether ``agent_id`` lets the world advance from ``tick`` (stamped ``tick_stamp_ns``)."""
        report = self.reports.get(agent_id)
        if report is None or report.wake_seen < self.wake_sent.get(agent_id, 0):
            return False
        if report.idle:
            return report.until_ns is None or report.until_ns > tick_stamp_ns
        return report.tick >= tick

    def blocking(self, tick: int, tick_stamp_ns: int) -> list[str]:
        """Participants that do not yet allow advancing from ``tick``; empty means go."""
        return [a for a in self.participants if not self.allows(a, tick, tick_stamp_ns)]
