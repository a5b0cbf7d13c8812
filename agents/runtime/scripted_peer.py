"""A scripted peer for tests and benchmarks: a lockstep participant (through AgentShell) that
plays one side of the dialogue by script, against the agent under test.

Two ways to drive it:

- **from the test** (``send``, ``wait_message``, ``wait_for``): while the test waits for a
  message the peer reports IdleUntil(null), so simulation time runs as the agent under test
  needs; the rest of the time it holds the clock with TickAck of the last tick it saw, so
  nothing happens in simulation time while the test thinks;
- **by reacting** (a subclass overrides ``on_link``, ``on_state`` and ``on_tick``, and
  ``idle_until_ns``; ``run(stop)`` serves on a thread): it never holds the clock, it idles
  until its next own deadline.

It also collects, for checks only, what the test asks for on other keys (``collect``: name ->
key expression; decoded messages in ``collected[name]``), ground truth for example: a test may
read truth, an agent never does.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TypeVar

from agents.runtime.shell import AgentShell
from protocol.bus import Bus, Received
from protocol.codec import DecodeError
from protocol.messages import Message, Role, WireModel

MessageT = TypeVar("MessageT", bound=Message)


class ScriptedPeer:
    def __init__(
        self,
        bus: Bus,
        agent_id: str,
        role: Role,
        peer_id: str,
        symbols: Callable[[], list[str]] = list,
        collect: dict[str, str] | None = None,
    ) -> None:
        keys = bus.keys
        self.bus = bus
        self.agent_id = agent_id
        self.peer_id = peer_id
        self.shell = AgentShell(
            bus,
            agent_id,
            role,
            wake_keys={"link": keys.link(agent_id), "state": keys.state_all(agent_id), "tasks": keys.task(agent_id)},
            symbols=symbols,
        )
        self.inbox: list[Message] = []  # link messages the test has not taken yet (wait_message)
        self.holding = True
        self.reacting = False  # set by run(): a reacting peer skips what it cannot decode
        self._collect = dict(collect or {})
        self.collected: dict[str, list[WireModel]] = {name: [] for name in self._collect}

    # -- life cycle ------------------------------------------------------------------------------
    def open(self) -> ScriptedPeer:
        self._subscriptions = {name: self.bus.subscribe(expr, capacity=100_000) for name, expr in self._collect.items()}
        self.shell.open()
        return self

    def close(self) -> None:
        self.shell.close()
        for subscription in self._subscriptions.values():
            subscription.close()

    def run(self, stop: threading.Event, poll_s: float = 0.05) -> None:
        """Open, react until ``stop`` is set, close (a reacting peer on its own thread)."""
        self.holding, self.reacting = False, True
        self.open()
        try:
            while not stop.is_set():
                seen = self.bus.doorbell.rings
                self.pump()
                self.bus.wait_for_input(poll_s, seen)
        finally:
            self.close()

    # -- the script's hooks ------------------------------------------------------------------------
    def on_link(self, message: Message) -> None:
        """A link message arrived (it is in ``inbox`` too)."""

    def on_state(self, message: WireModel) -> None:
        """A message on this robot's world state keys arrived."""

    def on_tick(self) -> None:
        """After the messages of a pass: act on the own deadlines (``shell.now_ns``)."""

    def idle_until_ns(self) -> int | None:
        """When not holding: the next own deadline (simulation ns), None to idle until woken."""
        return None

    @property
    def busy(self) -> bool:
        return False

    # -- outgoing ----------------------------------------------------------------------------------
    def send(self, cls: type[MessageT], conversation_id: str, **fields: object) -> MessageT:
        """Publish to the peer's link key; a test-driven peer then reports the tick it was
        decided at (P-4.6)."""
        message = cls(header=self.shell.header(conversation_id), **fields)
        self.shell.publish(self.bus.keys.link(self.peer_id), message)
        if self.holding:
            self._report()
        return message

    def send_raw(self, payload: bytes, encoding: str | None) -> None:
        self.bus.publish_raw(self.bus.keys.link(self.peer_id), payload, encoding)

    # -- incoming ----------------------------------------------------------------------------------
    def pump(self) -> None:
        """Take what arrived, react, and report to the lockstep (hold, or idle while waiting)."""
        if self._take():
            self._report()

    def _take(self) -> bool:
        """Take everything that arrived and react; True when a Clock or a wake message came."""
        news = self.shell.update_clock()
        for sample in self.shell.take("link"):
            news = True
            message = self._decoded_link(sample)
            if message is not None:
                self.inbox.append(message)
                self.on_link(message)
        for sample in self.shell.take("state"):
            news = True
            try:
                self.on_state(sample.decode("state"))
            except DecodeError:
                continue
        news = bool(self.shell.take("tasks")) or news
        for name, subscription in self._subscriptions.items():
            for sample in subscription.drain():
                self.collected[name].append(sample.decode())
        self.on_tick()
        self.shell.serve_info(busy=self.busy)
        return news

    def _decoded_link(self, sample: Received) -> Message | None:
        try:
            message = sample.decode("link")
        except DecodeError as error:
            if self.reacting:
                return None
            raise AssertionError(f"{self.peer_id} sent an undecodable link message: {error}") from None
        assert isinstance(message, Message), "the link family holds anchoring messages only"
        return message

    def _report(self) -> None:
        if self.holding:
            self.shell.ack()
        else:
            self.shell.idle_until(self.idle_until_ns())

    # -- waiting (a test-driven peer) --------------------------------------------------------------
    def wait_for(self, condition: Callable[[], bool], timeout_s: float, what: str, *, every_tick: bool = False) -> None:
        """Let simulation time run until ``condition`` holds (wall-clock bound), then hold it.

        The condition is checked before the lockstep report of what was just taken, and
        nothing is reported once it holds: the world stays at the tick of the message that
        satisfied it (its wake is not yet reported), so what the test sends next is seen at
        that tick, whatever the machine's speed (P-4.6: decisions before the acknowledgement).

        A condition on another thread's state that holds only for a while (a phase) needs
        ``every_tick``: the peer then acknowledges tick by tick instead of idling, so the
        world cannot run past a window of two ticks or more between two checks.
        """
        deadline = time.monotonic() + timeout_s
        self.holding = every_tick
        self._report()
        seen = self.bus.doorbell.rings
        while True:
            news = self._take()
            if condition():
                self.holding = True
                return
            if news:
                self._report()
            if time.monotonic() > deadline:
                self.holding = True
                self._report()
                raise TimeoutError(
                    f"no {what} within {timeout_s} s wall; inbox: {[getattr(m, 'kind', None) for m in self.inbox]}"
                )
            seen = self.bus.wait_for_input(0.05, seen)

    def wait_message(self, kind: str, timeout_s: float = 60.0) -> Message:
        """The first message of ``kind`` not taken yet (it and everything before it are taken)."""
        found: list[Message] = []

        def arrived() -> bool:
            for index, message in enumerate(self.inbox):
                if getattr(message, "kind", None) == kind:
                    found.append(message)
                    del self.inbox[: index + 1]
                    return True
            return False

        self.wait_for(arrived, timeout_s, kind)
        return found[0]


def scripted_observer(bus: Bus, agent_id: str = "observer", gesturer_id: str = "gesturer") -> ScriptedPeer:
    """The test-driven observer of the gesturer's tests and `anchoring bench gesturer`; it
    collects ground truth (``collected["truth"]``) and the gesturer's plan summaries
    (``collected["plans"]``) for the checks."""
    keys = bus.keys
    return ScriptedPeer(
        bus,
        agent_id,
        "observer",
        peer_id=gesturer_id,
        collect={"truth": keys.truth_state(), "plans": keys.viz(gesturer_id, "plan/summary")},
    )
