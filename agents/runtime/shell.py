"""AgentShell: the bus side every agent node needs, in one place.

- headers with the sender's increasing ``seq`` and the current simulation stamp (P-2.2), and
  the policies' messages stamped with the next seq on the way out (one Outbox, sequence.py);
- the liveliness token and the info queryable (P-3.1, P-3.3);
- wake-counting subscriptions for the lockstep rule (P-4.4): every sample taken from a wake
  key counts, malformed ones included;
- the clock, acknowledgements and idle declarations (P-4.5 to P-4.7), and the clock's
  guards (P-4.16): a Clock from anyone but the world, one that jumps further ahead than
  CLOCK_JUMP_LIMIT_S, or one of a new epoch while the world's liveliness token stayed, is
  refused; the world's token is watched (P-3.4) and its loss reported once per loss;
- after such a loss, the tick is the old world's until the world's next Clock comes (P-4.17):
  ``release_ns`` is then -1, as before the first Clock, so that no wake message is acted on
  with deadlines taken from a time that is gone (the world may have run on meanwhile), and
  ``world_back`` reports that Clock once, for what must be made sure of again with the world;
- typed error replies for bad link input (P-7.2) and a foxglove.Log stream (logs.py levels).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

from agents.runtime.logs import LogLevel, log_level
from agents.runtime.sequence import Outbox
from protocol.bus import Bus, Received, Subscription
from protocol.codec import DecodeError
from protocol.identifiers import WORLD_SENDER
from protocol.messages import (
    AgentInfo,
    Clock,
    Header,
    IdleUntil,
    InfoRequest,
    Log,
    Message,
    ProtocolError,
    Role,
    TickAck,
    WireModel,
)
from protocol.messages.foxglove import Time
from protocol.replies import decode_error_reply
from protocol.timing import CLOCK_JUMP_LIMIT_S
from protocol.version import PROTOCOL_MINOR, PROTOCOL_VERSION, SUPPORTED_PROTOCOL_VERSIONS

M = TypeVar("M", bound=Message)


@dataclass
class WakeInbox:
    """A subscription on a wake key: ``take`` drains it and counts what it took."""

    subscription: Subscription
    counter: Callable[[int], None]

    def take(self) -> list[Received]:
        samples = self.subscription.drain()
        if samples:
            self.counter(len(samples))
        return samples


@dataclass
class AgentShell:
    """One agent's presence on the bus. ``open`` declares everything; ``close`` undoes it."""

    bus: Bus
    agent_id: str
    role: Role
    wake_keys: dict[str, str] = field(default_factory=dict)
    symbols: Callable[[], list[str]] = list
    implementation: str = "anchoring"
    wake_seen: int = 0
    tick: int = -1
    now_ns: int = 0
    clock_arrival: int = 0
    tick_period_ns: int = 0
    epoch: str | None = None
    world_present: bool = False
    clock_stale: bool = False
    """The world's token was lost since the last Clock was taken (P-4.17)."""
    counters: Counter = field(default_factory=Counter)
    outbox: Outbox = field(init=False)

    def __post_init__(self) -> None:
        self.outbox = Outbox(self.agent_id)

    def open(self) -> None:
        """Subscribe to the clock and every wake key, serve info, and only then appear (P-4.4)."""
        keys = self.bus.keys
        self._clock = self.bus.subscribe(keys.clock(), capacity=1)
        self.wake = {
            name: WakeInbox(self.bus.subscribe(expr, 4096), self._count_wakes) for name, expr in self.wake_keys.items()
        }
        self._world = self.bus.watch_presence(keys.world_presence())
        self._world_lost_since_epoch = self._world_lost_pending = self._world_back_pending = False
        self._lost_arrival = 0  # when the world's token last went, in the session's arrival count
        self._info = self.bus.serve(keys.info(self.agent_id))
        self._token = self.bus.declare_presence(self.agent_id)

    def close(self) -> None:
        for handle in (
            self._token,
            self._info,
            self._world,
            self._clock,
            *(w.subscription for w in self.wake.values()),
        ):
            handle.close()

    def world_lost(self) -> bool:
        """True once for each loss of the world's liveliness token (P-3.4) since the last call:
        whatever depends on the world (a task, a motion, a dialogue's timing) is over."""
        self._take_world_presence()
        lost, self._world_lost_pending = self._world_lost_pending, False
        return lost

    def world_back(self) -> bool:
        """True once after each loss of the world's token, when the world's first Clock since
        came (P-4.17): what was sent to the world or answered by it around the loss may be lost
        (a router restarted or paused), so whatever relies on it must be made sure of again."""
        back, self._world_back_pending = self._world_back_pending, False
        return back

    @property
    def release_ns(self) -> int:
        """The simulation time up to which held wake messages are due: -1 (none) before the
        first Clock (P-4.12), and after a loss of the world's token until its next Clock
        (P-4.17: the tick is the old one, and the world may be far ahead when it is back)."""
        if self.tick < 0 or self.clock_stale:
            return -1
        return self.now_ns

    @property
    def world_gone(self) -> bool:
        """The world's token went (P-3.4) and has not come back: no Clock will come."""
        return self._world_lost_since_epoch and not self.world_present

    def _take_world_presence(self) -> None:
        for event in self._world.drain():
            if event.alive:
                self.world_present = True
            elif self.world_present:
                self.world_present = False
                self._world_lost_pending = self._world_lost_since_epoch = self.clock_stale = True
                self._lost_arrival = event.arrival
                self.log("error", "the world's liveliness token is gone (P-3.4)")

    def take(self, name: str) -> list[Received]:
        """Everything that arrived on wake key ``name``, counted for the lockstep."""
        return self.wake[name].take()

    # -- outgoing ----------------------------------------------------------------------------
    def header(self, conversation_id: str = "") -> Header:
        """The next header: this agent's next ``seq``, stamped with the current simulation time."""
        return self.outbox.header(self.now_ns, conversation_id)

    def publish(self, key: str, message: WireModel) -> None:
        """Publish a message as it is (its header, if any, already made by ``header``)."""
        self.bus.publish(key, message)
        self.counters["published"] += 1

    def send(self, key: str, message: M) -> M:
        """Publish a policy's message (built with seq 0) with this agent's next seq; returns
        what was sent."""
        stamped = self.outbox.stamped(message)
        self.publish(key, stamped)
        return stamped

    def log(self, level: LogLevel | int | str, text: str) -> None:
        record = Log(timestamp=Time.from_ns(self.now_ns), level=log_level(level), message=text, name=self.agent_id)
        self.bus.publish(self.bus.keys.log(self.agent_id), record)

    def reply_error(self, sample: Received, error: DecodeError, to_agent: str | None) -> None:
        """Answer bad link input with a ProtocolError (never an error with an error, P-7.3)."""
        self.counters[f"bad_input.{error.code}"] += 1
        self.log("warning", f"bad input on {sample.key}: {error}")
        if to_agent is None or error.schema_name == ProtocolError.SCHEMA_NAME:
            return
        self.publish(self.bus.keys.link(to_agent), decode_error_reply(self.header(), error))

    def refuse_future(self, messages: Sequence[WireModel]) -> None:
        """Count and log messages the bounded-stamp rule refused (P-4.15): a Clock that arrived
        after each is still before its stamp, so no honest sender stamped it."""
        for message in messages:
            header = getattr(message, "header", None)
            stamp_ns = header.stamp_ns if header is not None else 0
            self.counters["bad_input.future_stamp"] += 1
            self.log(
                "warning",
                f"refused {message.SCHEMA_NAME} from {getattr(header, 'sender', '?')} stamped"
                f" {stamp_ns / 1e9:g} s: the clock is at {self.now_ns / 1e9:g} s (P-4.15)",
            )

    # -- incoming ----------------------------------------------------------------------------
    def _count_wakes(self, count: int) -> None:
        self.wake_seen += count

    def update_clock(self) -> bool:
        """Take the newest Clock. True when one arrived: a new tick, or a re-sent one that must be
        answered again (P-4.10)."""
        answered = False
        self._take_world_presence()  # a new epoch is taken only after the old world's token went
        for sample in self._clock.drain():
            try:
                clock = sample.decode("clock")
            except DecodeError:
                self.counters["bad_input.clock"] += 1
                continue
            if not isinstance(clock, Clock):
                continue
            refusal = self._clock_refusal(clock)
            if refusal is not None:
                self.counters[f"bad_input.clock_{refusal[0]}"] += 1
                self.log("warning", f"refused a Clock (tick {clock.tick}): {refusal[1]}")
                continue
            if clock.header.conversation_id != self.epoch:
                if self.tick >= 0:
                    self.log(
                        "warning", f"the world restarted: clock epoch {clock.header.conversation_id} after {self.epoch}"
                    )
                self.epoch, self.tick, self._world_lost_since_epoch = clock.header.conversation_id, -1, False
            if clock.tick >= self.tick:
                self.tick, self.now_ns = clock.tick, clock.sim_time_ns
                self.tick_period_ns = clock.tick_period_ns
                self.clock_arrival = max(self.clock_arrival, sample.arrival)
                answered = True
                if self.clock_stale and (sample.arrival > self._lost_arrival or not self._lost_arrival):
                    # the world is heard again since its token went (0: a bus that counts no arrivals)
                    self.clock_stale, self._world_back_pending = False, True
        return answered

    def _clock_refusal(self, clock: Clock) -> tuple[str, str] | None:
        """Why ``clock`` is not the world's next one (P-4.16), as (counter, reason); None if it is."""
        if clock.header.sender != WORLD_SENDER:
            return "sender", f"sent by {clock.header.sender!r}, not the world"
        if clock.sim_time_ns != clock.tick * clock.tick_period_ns:
            return "inconsistent", f"sim_time_ns {clock.sim_time_ns} is not tick x tick_period_ns"
        if self.tick < 0:
            return None  # the first Clock of this agent's life, or of a new epoch
        if clock.header.conversation_id != self.epoch:
            if self._world_lost_since_epoch:
                return None
            return "epoch", f"epoch {clock.header.conversation_id} while the world of epoch {self.epoch} is still there"
        if clock.tick_period_ns != self.tick_period_ns:
            return "period", f"tick period {clock.tick_period_ns} ns within epoch {self.epoch}"
        if clock.sim_time_ns - self.now_ns > CLOCK_JUMP_LIMIT_S * 1e9:
            return "jump", f"{(clock.sim_time_ns - self.now_ns) / 1e9:g} s ahead (limit {CLOCK_JUMP_LIMIT_S:g} s)"
        return None

    def serve_info(self, busy: bool) -> None:
        """AgentInfo for every info request (P-3.3); the minor version only to a requester that
        gave its own (P-8.4), so a 1.0 requester gets a reply it can read."""
        for request in self._info.drain():
            with request:
                try:
                    asked = request.decode("info")
                except DecodeError as error:
                    request.reply(decode_error_reply(self.header(), error))
                    continue
                request.reply(
                    AgentInfo(
                        header=self.header(),
                        agent_id=self.agent_id,
                        role=self.role,
                        protocol_version=PROTOCOL_VERSION,
                        supported_versions=sorted(SUPPORTED_PROTOCOL_VERSIONS),
                        symbols=sorted(self.symbols()),
                        busy=busy,
                        implementation=self.implementation,
                        protocol_minor=PROTOCOL_MINOR
                        if isinstance(asked, InfoRequest) and asked.protocol_minor is not None
                        else None,
                    )
                )

    # -- lockstep ----------------------------------------------------------------------------
    def ack(self) -> None:
        """Done with the current tick (P-4.5); publish it after everything decided at this tick."""
        if self.tick >= 0:
            self.publish(
                self.bus.keys.lockstep(self.agent_id),
                TickAck(header=self.header(), tick=self.tick, wake_seen=self.wake_seen),
            )

    def idle_until(self, until_ns: int | None) -> None:
        """No tick needed before ``until_ns`` (None: before the next wake message) (P-4.7)."""
        if self.tick >= 0:
            self.publish(
                self.bus.keys.lockstep(self.agent_id),
                IdleUntil(header=self.header(), tick=self.tick, until_ns=until_ns, wake_seen=self.wake_seen),
            )
