"""A scripted observer for the gesturer node tests and `anchoring bench gesturer`: a lockstep
participant driven by a script (the test, or the benchmark).

While the test waits for a message (``wait_for``) the observer reports IdleUntil(null), so
simulation time runs as the gesturer needs; the rest of the time it holds the clock with
TickAck of the last tick it saw, so nothing happens in simulation time while the test
thinks. It also collects, for checks only, the ground truth and the gesturer's plan
summaries (a test may read truth; an agent never does).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from agents.runtime.shell import AgentShell
from protocol.bus import Bus, Received
from protocol.codec import DecodeError
from protocol.messages import Message, PlanSummary, TruthState, WireModel


class ScriptedObserver:
    def __init__(self, bus: Bus, agent_id: str = "observer", gesturer_id: str = "gesturer") -> None:
        keys = bus.keys
        self.bus = bus
        self.agent_id = agent_id
        self.gesturer_id = gesturer_id
        self.shell = AgentShell(
            bus,
            agent_id,
            "observer",
            wake_keys={"link": keys.link(agent_id), "state": keys.state_all(agent_id), "tasks": keys.task(agent_id)},
        )
        self.inbox: list[Message] = []
        self.truth: list[TruthState] = []
        self.plans: list[PlanSummary] = []
        self.holding = True

    def open(self) -> ScriptedObserver:
        keys = self.bus.keys
        self._truth = self.bus.subscribe(keys.truth_state(), capacity=100_000)
        self._plans = self.bus.subscribe(keys.viz(self.gesturer_id, "plan/summary"), capacity=1000)
        self.shell.open()
        return self

    def close(self) -> None:
        self.shell.close()
        self._truth.close()
        self._plans.close()

    def send(self, cls: type[Message], conversation_id: str, **fields: object) -> Message:
        """Publish, then acknowledge the tick it was decided at (P-4.6)."""
        message = cls(header=self.shell.header(conversation_id), **fields)
        self.shell.publish(self.bus.keys.link(self.gesturer_id), message)
        self._report()
        return message

    def send_raw(self, payload: bytes, encoding: str | None) -> None:
        self.bus.publish_raw(self.bus.keys.link(self.gesturer_id), payload, encoding)

    def pump(self) -> None:
        """Take what arrived and report to the lockstep (hold, or idle while waiting)."""
        if self._take():
            self._report()

    def _take(self) -> bool:
        """Take everything that arrived; True when a Clock or a wake message came."""
        new_clock = self.shell.update_clock()
        took = False
        for sample in self.shell.take("link"):
            took = True
            self.inbox.append(_decoded(sample))
        for name in ("state", "tasks"):
            took = bool(self.shell.take(name)) or took
        for sample in self._truth.drain():
            message = sample.decode("truth")
            if isinstance(message, TruthState):
                self.truth.append(message)
        for sample in self._plans.drain():
            message = sample.decode("viz")
            if isinstance(message, PlanSummary):
                self.plans.append(message)
        return new_clock or took

    def _report(self) -> None:
        if self.holding:
            self.shell.ack()
        else:
            self.shell.idle_until(None)

    def wait_for(self, condition: Callable[[], bool], timeout_s: float, what: str, *, every_tick: bool = False) -> None:
        """Let simulation time run until ``condition`` holds (wall-clock bound), then hold it.

        The condition is checked before the lockstep report of what was just taken, and
        nothing is reported once it holds: the world stays at the tick of the message that
        satisfied it (its wake is not yet reported), so what the test sends next is seen at
        that tick, whatever the machine's speed (P-4.6: decisions before the acknowledgement).

        A condition on another thread's state that holds only for a while (a phase) needs
        ``every_tick``: the observer then acknowledges tick by tick instead of idling, so the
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
                raise TimeoutError(f"no {what} within {timeout_s} s wall; inbox: {[m.kind for m in self.inbox]}")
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


def _decoded(sample: Received) -> WireModel:
    try:
        return sample.decode("link")
    except DecodeError as error:  # kept visible in the inbox for the assertion message
        raise AssertionError(f"the gesturer sent an undecodable link message: {error}") from None
