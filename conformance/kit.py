"""The kit's side of the bus: lockstep participants that play the counterpart of the
implementation under test (IUT), their inboxes, waits, and the transcript of a case.

The kit speaks only the wire protocol: it encodes and decodes with protocol/ (the project's
own codec, strict as docs/protocol.md), but assumes nothing about how the IUT is built.

Time. Every kit participant takes part in the lockstep (P-4.x) through AgentShell. While a
case waits (``Kit.wait_for``) the participants report IdleUntil(the wait's simulation-time
bound, or null), so simulation time runs as fast as the IUT lets it, up to that bound; between
waits they *hold* the world at the tick the wait ended at (IdleUntil(now)), so what the case
sends next is seen by the IUT at that tick, whatever the machine's speed (P-4.6).
Every wait is bounded twice: in simulation time (what the spec's deadlines are about) and in
wall-clock time (so a stalled IUT ends a case as FAILED instead of hanging the run).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TypeVar

from agents.runtime.shell import AgentShell
from conformance.verdicts import CaseEnded, TranscriptLine, Verdict, short_json
from protocol.bus import Bus, ReplyResult
from protocol.codec import DecodeError, decode, encode
from protocol.messages import Message, MotionState, WireModel
from protocol.messages.foxglove import Log

MessageT = TypeVar("MessageT", bound=Message)

NS_PER_S = 1_000_000_000
CATCH_UP_WALL_S = 5.0  # how long the kit waits for a tick's Clock it knows is coming


@dataclass
class Inbound:
    """One sample the kit took from a key it listens to, decoded (or why it could not be)."""

    key: str
    raw: bytes
    encoding: str | None
    message: WireModel | None
    error: DecodeError | None
    taken_ns: int  # the kit's simulation time when it was taken
    index: int

    @property
    def kind(self) -> str:
        return getattr(self.message, "kind", type(self.message).__name__) if self.message is not None else "undecodable"

    @property
    def conversation_id(self) -> str | None:
        return self.message.header.conversation_id if isinstance(self.message, Message) else None


class KitShell(AgentShell):
    """AgentShell that can vanish (undeclare its token) and come back, for the peer-loss cases."""

    def vanish(self) -> None:
        self._token.close()

    def reappear(self) -> None:
        # The world counts this agent's wakes from zero when it appears again (P-4.4).
        for inbox in self.wake.values():
            inbox.take()
        self.wake_seen = 0
        self._token = self.bus.declare_presence(self.agent_id)


class Participant:
    """One agent id the kit plays: a lockstep participant with an inbox of its wake keys."""

    def __init__(self, kit: Kit, agent_id: str, role: str, symbols: tuple[str, ...] = ()) -> None:
        keys = kit.bus.keys
        self.kit = kit
        self.agent_id = agent_id
        self.shell = KitShell(
            kit.bus,
            agent_id,
            role,  # type: ignore[arg-type]
            wake_keys={"link": keys.link(agent_id), "state": keys.state_all(agent_id), "tasks": keys.task(agent_id)},
            symbols=lambda: list(symbols),
            implementation="anchoring conformance kit",
        )
        self.inbox: list[Inbound] = []
        self.consumed: set[int] = set()
        self.present = False
        self.reported_wake = 0
        self.newest_stamp_ns = 0  # of what it took in; its tick's Clock may still be on its way (P-4.12)

    def open(self) -> None:
        self.shell.open()
        self.present = True

    def close(self) -> None:
        self.shell.close()

    def vanish(self) -> None:
        self.take()
        self.shell.vanish()
        self.present = False
        self.kit.note(f"{self.agent_id} undeclared its liveliness token")

    def reappear(self) -> None:
        self.take()
        self.shell.reappear()
        self.present = True
        self.kit.note(f"{self.agent_id} declared its liveliness token again")

    # -- in ---------------------------------------------------------------------------------------
    def take(self) -> bool:
        """Take the clock and every wake message; True when something came."""
        clocked = self.shell.update_clock()
        took = False
        for name in ("link", "state", "tasks"):
            for sample in self.shell.take(name):
                took = True
                family = self.kit.bus.keys.family_of(sample.key)
                try:
                    message, error = decode(sample.payload, sample.encoding, family), None
                except DecodeError as problem:
                    message, error = None, problem
                entry = Inbound(
                    sample.key, sample.payload, sample.encoding, message, error, self.shell.now_ns, len(self.inbox)
                )
                if isinstance(message, Message):
                    self.newest_stamp_ns = max(self.newest_stamp_ns, message.header.stamp_ns)
                self.inbox.append(entry)
                self.kit.record_in(entry)
        self.shell.serve_info(busy=False)
        return clocked or took

    def report(self, holding: bool, until_ns: int | None = None) -> None:
        """Holding: IdleUntil(now), which keeps the world at the current tick (P-4.5: an
        until_ns not after the tick's stamp does not let it advance), so whatever the case sends
        next is taken in at this tick. Waiting: IdleUntil(``until_ns``), null for "wake me"."""
        if not self.present:
            return
        self.reported_wake = self.shell.wake_seen
        self.shell.idle_until(self.now_ns if holding else until_ns)

    def mark(self) -> int:
        return len(self.inbox)

    def since(self, mark: int) -> list[Inbound]:
        return self.inbox[mark:]

    def find(self, match: Callable[[Inbound], bool], since: int = 0) -> Inbound | None:
        for entry in self.inbox[since:]:
            if entry.index not in self.consumed and match(entry):
                return entry
        return None

    # -- out --------------------------------------------------------------------------------------
    @property
    def now_ns(self) -> int:
        return self.shell.now_ns

    def header(self, conversation_id: str = ""):
        return self.shell.header(conversation_id)

    def send(self, to_agent: str, cls: type[MessageT], conversation_id: str, **fields: object) -> MessageT:
        message = cls(header=self.header(conversation_id), **fields)
        self.publish(self.kit.bus.keys.link(to_agent), message)
        return message

    def publish(self, key: str, message: WireModel) -> None:
        payload, encoding = encode(message)
        self.publish_raw(key, payload, encoding)

    def publish_raw(self, key: str, payload: bytes, encoding: str | None, note: str = "") -> None:
        """Publish, then acknowledge the tick it was decided at (P-4.6)."""
        self.kit.bus.publish_raw(key, payload, encoding)
        self.kit.record(self.now_ns, "->", key, (encoding or "no encoding").split(";")[-1], note or short_json(payload))
        if self.kit.batching is not None:
            self.kit.batching.add(self.agent_id)
        else:
            self.report(holding=self.kit.holding, until_ns=self.kit.until_ns)


@dataclass
class Kit:
    """The kit's participants on one bus, the case transcript and the waits."""

    bus: Bus
    participants: dict[str, Participant] = field(default_factory=dict)
    transcript: list[TranscriptLine] = field(default_factory=list)
    holding: bool = True
    until_ns: int | None = None  # while waiting: the simulation time the wait ends at (None: no bound)
    wall_scale: float = 1.0  # multiplies every wall-clock bound (slow machines)
    watched: list = field(default_factory=list)  # (subscription, handler(Received))
    batching: set[str] | None = None  # agents that published inside ``batch()``, reported at its end

    @contextmanager
    def batch(self):
        """Publish several messages at one tick: each participant that publishes inside the
        block acknowledges once, after the last of them (P-4.6). Without it the first publish's
        acknowledgement could let the world take the second at the next tick."""
        self.batching = set()
        try:
            yield
        finally:
            published, self.batching = self.batching, None
            for agent_id in published:
                self.participants[agent_id].report(holding=self.holding, until_ns=self.until_ns)

    def watch(self, key_expr: str, handler) -> None:
        """Hand every sample on ``key_expr`` to ``handler`` at each pump (not a wake key)."""
        self.watched.append((self.bus.subscribe(key_expr, capacity=10_000), handler))

    def watch_log(self, agent_id: str) -> None:
        """Put the agent's foxglove.Log lines into the transcript (they help to read a case)."""

        def on_log(sample) -> None:
            try:
                record = decode(sample.payload, sample.encoding, "log")
            except DecodeError:
                return
            if not isinstance(record, Log):  # the log family holds foxglove.Log only
                return
            stamp_ns = record.timestamp.sec * NS_PER_S + record.timestamp.nsec
            self.record(stamp_ns, "..", sample.key, "log", str(record.message)[:300])

        self.watch(self.bus.keys.log(agent_id), on_log)

    def add(self, agent_id: str, role: str, symbols: tuple[str, ...] = ()) -> Participant:
        participant = Participant(self, agent_id, role, symbols)
        self.participants[agent_id] = participant
        return participant

    def open(self) -> None:
        for participant in self.participants.values():
            participant.open()

    def close(self) -> None:
        for participant in self.participants.values():
            participant.close()
        for subscription, _handler in self.watched:
            subscription.close()

    @property
    def now_ns(self) -> int:
        return max((p.now_ns for p in self.participants.values()), default=0)

    # -- transcript -------------------------------------------------------------------------------
    def record(self, stamp_ns: int, direction: str, key: str, kind: str, text: str) -> None:
        self.transcript.append(TranscriptLine(stamp_ns / NS_PER_S, direction, key, kind, text))

    def note(self, text: str) -> None:
        self.record(self.now_ns, "--", "", "note", text)

    def record_in(self, entry: Inbound) -> None:
        if isinstance(entry.message, MotionState) and entry.message.status not in (
            "arrived",
            "blocked",
            "preempted",
            "rejected",
        ):
            return
        if (
            entry.key.split("/")[-2:-1] == ["state"]
            and entry.message is not None
            and entry.kind == "JointState"
            and getattr(entry.message, "status", "") not in ("done", "rejected")
        ):
            return
        text = (
            short_json(entry.raw)
            if entry.error is None
            else f"UNDECODABLE ({entry.error.code}: {entry.error.detail}) {short_json(entry.raw, 200)}"
        )
        stamp = entry.message.header.stamp_ns if isinstance(entry.message, Message) else entry.taken_ns
        self.record(stamp, "<-", entry.key, entry.kind, text)

    # -- waiting ----------------------------------------------------------------------------------
    def pump(self) -> bool:
        news = False
        for participant in self.participants.values():
            news = participant.take() or news
        for subscription, handler in self.watched:
            for sample in subscription.drain():
                handler(sample)
        return news

    def report(self) -> None:
        for participant in self.participants.values():
            participant.report(self.holding, self.until_ns)

    def hold(self) -> None:
        """Stop simulation time at the current tick: a participant with a wake message it has
        not reported yet blocks the world already (the world waits for it to be reported); the
        others report IdleUntil(now). A wait that ended on its simulation time bound stopped the
        world at that tick (every participant reported IdleUntil(bound)); one that ended on a
        wake message stopped it at the wake's tick; only one that ended on something else (a
        watched key) finds the world wherever it ran to meanwhile."""
        self.holding = True
        self.until_ns = None
        for participant in self.participants.values():
            if participant.present and participant.shell.wake_seen <= participant.reported_wake:
                participant.report(holding=True)

    def wait_for(
        self, condition: Callable[[], bool], what: str, wall_timeout_s: float = 60.0, sim_until_ns: int | None = None
    ) -> bool:
        """Let simulation time run until ``condition`` holds (True) or the simulation reaches
        ``sim_until_ns`` (False); then hold the clock. A wall-clock timeout ends the case FAILED."""
        return self._wait(condition, what, wall_timeout_s, sim_until_ns, tick_by_tick=False)

    def step_until(
        self, condition: Callable[[], bool], what: str, wall_timeout_s: float = 60.0, sim_until_ns: int | None = None
    ) -> bool:
        """Like ``wait_for``, for a condition on something that is not a wake message of the kit
        (a watched key, such as a TaskResult): simulation time moves one tick at a time (every
        participant acknowledges each tick) and the condition is checked when a new tick has
        come, so the world is at most a tick or two past what the condition saw (Zenoh may
        deliver a message on one key after a later one on another)."""
        return self._wait(condition, what, wall_timeout_s, sim_until_ns, tick_by_tick=True)

    def _wait(
        self,
        condition: Callable[[], bool],
        what: str,
        wall_timeout_s: float,
        sim_until_ns: int | None,
        tick_by_tick: bool,
    ) -> bool:
        deadline = time.monotonic() + wall_timeout_s * self.wall_scale
        if tick_by_tick:
            self.holding, self.until_ns, report = True, None, self._ack_all
        else:
            self.holding, self.until_ns, report = False, sim_until_ns, self.report
        report()
        tick = self.now_ns
        seen = self.bus.doorbell.rings
        while True:
            news = self.pump()
            new_tick, tick = self.now_ns > tick, max(tick, self.now_ns)
            if new_tick or not tick_by_tick:
                if condition():
                    if not tick_by_tick:
                        self.catch_up()
                    self.hold()
                    return True
                if sim_until_ns is not None and self.now_ns >= sim_until_ns:
                    self.hold()
                    return False
            if news:
                report()
            if time.monotonic() > deadline:
                self.hold()
                raise CaseEnded(
                    Verdict.FAILED,
                    f"no {what} within {wall_timeout_s * self.wall_scale:g} s of wall-clock "
                    f"time (simulation at {self.now_ns / NS_PER_S:.2f} s; a lockstep "
                    f"participant that does not acknowledge stalls the clock)",
                )
            seen = self.bus.wait_for_input(0.05, seen)

    def catch_up(self, wall_timeout_s: float = CATCH_UP_WALL_S) -> None:
        """Until every participant has the Clock of the newest stamp it took in: the world
        publishes a tick's messages before its Clock, so a message stamped later than the
        participant's tick means that Clock is on its way (P-4.12), and what the case sends
        next is stamped the same on every run."""
        behind = lambda: any(p.present and p.now_ns < p.newest_stamp_ns for p in self.participants.values())
        deadline = time.monotonic() + wall_timeout_s * self.wall_scale
        while behind() and time.monotonic() < deadline:
            seen = self.bus.doorbell.rings
            self.pump()
            if behind():
                self.bus.wait_for_input(0.05, seen)

    def _ack_all(self) -> None:
        for participant in self.participants.values():
            if participant.present:
                participant.reported_wake = participant.shell.wake_seen
                participant.shell.ack()

    def settle(self, condition: Callable[[], bool], wall_timeout_s: float) -> bool:
        """Take what arrives, the clock held (no report), until ``condition`` holds or the
        wall timeout passes; True if it held."""
        self.hold()
        deadline = time.monotonic() + wall_timeout_s * self.wall_scale
        while True:
            seen = self.bus.doorbell.rings
            self.pump()
            if condition():
                return True
            if time.monotonic() > deadline:
                return False
            self.bus.wait_for_input(0.05, seen)

    def run_for(self, sim_s: float, wall_timeout_s: float = 60.0) -> None:
        """Let ``sim_s`` of simulation time pass (everything arriving meanwhile is taken)."""
        until = self.now_ns + int(sim_s * NS_PER_S)
        self.wait_for(lambda: False, f"{sim_s:g} s of simulation time", wall_timeout_s, until)

    # -- requests ---------------------------------------------------------------------------------
    def request(
        self, key: str, payload: bytes | None, encoding: str | None, timeout_s: float = 10.0, note: str = ""
    ) -> list[ReplyResult]:
        self.record(self.now_ns, "->", key, "query", note or (short_json(payload) if payload else "(empty payload)"))
        replies = self.bus.request_raw(key, payload, encoding, timeout_s * self.wall_scale)
        for reply in replies:
            if reply.message is not None:
                self.record(
                    self.now_ns,
                    "<-",
                    reply.key,
                    getattr(reply.message, "kind", "reply"),
                    reply.message.model_dump_json()[:400],
                )
            else:
                self.record(self.now_ns, "<-", reply.key, "undecodable", str(reply.error))
        if not replies:
            self.note(f"no reply within {timeout_s * self.wall_scale:g} s")
        return replies
