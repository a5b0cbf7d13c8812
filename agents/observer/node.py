"""The observer agent's process shell: drain the inboxes, call the pure policy, carry out its
intents, publish, and take part in the lockstep (docs/protocol.md Sections 4, 5 and 9).

Per pass of the loop: take the newest Clock; turn presence changes, tasks and link messages
into policy events; feed motion states and PointingDone to the executor, whose answers are
events too; fire the policy's timer when simulation time reaches its deadline; then report
to the world: ``IdleUntil(state.deadline_ns or None)``, since everything the observer waits
for arrives as a wake message (its own motion states, link messages, tasks) or is a policy
deadline. Camera and pick requests are made before that report, so simulation time stands
still while the observer looks and thinks.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from agents.observer import policy_io as io
from agents.observer.anchor_store import AnchorStore
from agents.observer.executor import Executor, Resources
from agents.observer.policy import step
from agents.observer.policy_state import ObserverState, initial_state
from agents.observer.settings import ObserverSettings
from agents.observer.world_link import WorldLink
from agents.runtime.payload import sender_of, stamp_of
from agents.runtime.shell import AgentShell
from protocol.bus import Bus, Received
from protocol.codec import DecodeError
from protocol.messages import MotionState, ProtocolError, TaskRequest, WireModel

CATCH_UP_WALL_S = 2.0


@dataclass
class ObserverNode:
    """One observer on ``bus``. ``open`` declares everything (presence last); ``run`` serves
    until ``stop`` is set; ``close`` undoes ``open``."""

    bus: Bus
    settings: ObserverSettings
    store: AnchorStore
    resources: Resources
    seed: int = 0
    echo: Callable[[str], None] | None = None
    state: ObserverState = field(init=False)
    events_handled: int = 0

    def __post_init__(self) -> None:
        agent_id = self.settings.agent_id
        keys = self.bus.keys
        self.shell = AgentShell(
            self.bus,
            agent_id,
            "observer",
            wake_keys={"tasks": keys.task(agent_id), "link": keys.link(agent_id), "state": keys.state_all(agent_id)},
            symbols=self.store.symbols,
            implementation="anchoring observer",
        )
        self.world = WorldLink(self.shell, (agent_id, *self.settings.gesturer_ids))
        self.executor = Executor(
            self.world,
            self.store,
            self.resources,
            np.random.default_rng(self.seed),
            self.settings.linear_speed_m_s,
            self.settings.angular_speed_rad_s,
            self._publish_viz,
            self._log,
        )
        self.state = initial_state(
            agent_id,
            self.settings.dialogue_limits(),
            frozenset(self.store.symbols()),
            dict.fromkeys(self.settings.gesturer_ids),
        )
        self._events: deque[io.Event] = deque()
        self._reported: tuple[int, int, int | None] | None = None

    # -- life cycle ------------------------------------------------------------------------------
    def open(self) -> None:
        self.world.open()
        self._presence = self.bus.watch_presence(self.bus.keys.presence_all())
        self.shell.open()  # wake subscriptions, then the liveliness token (P-4.4)

    def close(self) -> None:
        self.shell.close()
        self._presence.close()
        self.world.close()

    def run(self, stop: threading.Event, poll_s: float = 0.1) -> None:
        while not stop.is_set():
            seen = self.bus.doorbell.rings
            self.poll()
            self.bus.wait_for_input(poll_s, seen)

    # -- one pass --------------------------------------------------------------------------------
    def poll(self) -> None:
        """Everything that arrived since the last pass, in a fixed order, then the report."""
        clocked = self.shell.update_clock()
        tasks, link, state = self.shell.take("tasks"), self.shell.take("link"), self.shell.take("state")
        clocked |= self._catch_up_clock(tasks + link + state)
        woken = self._take_presence()
        woken |= self._take_tasks(tasks)
        woken |= self._take_link(link)
        woken |= self._take_motion(state)
        self._drain()
        if self.state.deadline_ns is not None and self.shell.now_ns >= self.state.deadline_ns:
            self._events.append(io.TimerFired())
            self._drain()
            woken = True
        self.shell.serve_info(busy=self.state.busy)
        self._report(clocked or woken)

    def _report(self, something_happened: bool) -> None:
        """IdleUntil the policy's deadline, after everything decided at this tick (P-4.6);
        again for a re-sent Clock (P-4.10) and whenever wakes were taken in."""
        report = (self.shell.tick, self.shell.wake_seen, self.state.deadline_ns)
        if something_happened or report != self._reported:
            self.shell.idle_until(self.state.deadline_ns)
            self._reported = report

    def _take_presence(self) -> bool:
        changed = False
        for event in self._presence.drain():
            if event.agent_id in self.settings.gesturer_ids:
                self._events.append(io.PeerPresent(event.agent_id) if event.alive else io.PeerLost(event.agent_id))
                changed = True
        return changed

    def _catch_up_clock(self, samples: list[Received]) -> bool:
        """Wait for the Clock of the newest stamp taken in. The world publishes a tick's state
        messages just before that tick's Clock, and a peer may already be at a tick this
        node has not seen: acting on them at the older time would stamp (and time) the
        reaction by which of the two arrived first. Before the first Clock nothing is acted on
        (a task may come before tick 0 does, P-4.14). True if the clock moved. The wall-clock
        bound only guards against a peer's bogus future stamp."""
        newest_ns = max((stamp_of(sample.payload) for sample in samples), default=0)
        moved = False
        deadline = time.monotonic() + CATCH_UP_WALL_S
        behind = lambda: self.shell.now_ns < newest_ns or (bool(samples) and self.shell.tick < 0)
        while behind() and time.monotonic() < deadline:
            seen = self.bus.doorbell.rings
            if self.shell.update_clock():
                moved = True
                continue
            self.bus.wait_for_input(0.05, seen)
        return moved

    def _take_tasks(self, samples: list[Received]) -> bool:
        for sample in samples:
            try:
                message = sample.decode("tasks")
            except DecodeError as error:
                self._bad_task(sample, error)
                continue
            if isinstance(message, TaskRequest):
                self._events.append(io.TaskRequested(message))
        return bool(samples)

    def _bad_task(self, sample: Received, error: DecodeError) -> None:
        self.shell.counters[f"bad_input.{error.code}"] += 1
        self._log("warning", f"bad task request: {error}")
        if error.schema_name != ProtocolError.SCHEMA_NAME:
            self.shell.publish(
                self.bus.keys.task_result(self.settings.agent_id),
                ProtocolError(
                    header=self.shell.header(),
                    code=error.code,
                    detail=error.detail[:500],
                    field_path=error.field_path,
                    in_reply_to_schema=error.schema_name,
                ),
            )

    def _take_link(self, samples: list[Received]) -> bool:
        for sample in samples:
            try:
                message = sample.decode("link")
            except DecodeError as error:
                self.shell.reply_error(sample, error, sender_of(sample.payload))
                continue
            self._events.append(io.LinkReceived(message))
            self._drain()  # the policy sees the message first, so the executor acts on the current step
            self._events.extend(self.executor.on_link(message))
        return bool(samples)

    def _take_motion(self, samples: list[Received]) -> bool:
        for sample in samples:
            try:
                message = sample.decode("state")
            except DecodeError:
                self.shell.counters["bad_input.state"] += 1
                continue
            if isinstance(message, MotionState):
                self._events.extend(self.executor.on_motion(message))
            elif isinstance(message, ProtocolError):
                self._log("warning", f"world rejected a command: {message.code}: {message.detail}")
        return bool(samples)

    # -- the policy and its intents ------------------------------------------------------------
    def _drain(self) -> None:
        while self._events:
            event = self._events.popleft()
            self.state, intents = step(self.state, event, self.shell.now_ns)
            self.events_handled += 1
            for intent in intents:
                self._carry_out(intent)
            self.executor.drop_unless(self.state.pending_request_id)

    def _carry_out(self, intent: io.Intent) -> None:
        keys = self.bus.keys
        if isinstance(intent, io.SendLink):
            self.shell.publish(keys.link(intent.to_agent_id), intent.stamped(self._next_seq()))
        elif isinstance(intent, io.SendTaskResult):
            self.shell.publish(keys.task_result(self.settings.agent_id), intent.stamped(self._next_seq()))
        elif isinstance(intent, io.StoreModel):
            self.store.add(intent.symbol, intent.model, intent.anchored_from, intent.anchored_at_ns)
            self._log(
                "info",
                f"anchored {intent.symbol!r} (model {len(self.store.models(intent.symbol))}) "
                f"from {intent.anchored_from}; stored in {self.store.path}",
            )
        elif isinstance(intent, io.RecordMatch):
            if self.store.models(intent.symbol):
                self.store.record_match(intent.symbol, intent.model_index, intent.matched_at_ns)
        elif isinstance(intent, io.LogLine):
            self._log({1: "debug", 2: "info", 3: "warning", 4: "error"}[intent.level], intent.text)
        elif isinstance(intent, io.CancelMotion):
            self.executor.cancel()
        else:
            self._events.extend(self.executor.start(intent))

    def _log(self, level: str, text: str) -> None:
        self.shell.log(level, text)
        if self.echo is not None:
            self.echo(f"[{self.shell.now_ns / 1e9:8.2f} s] {level}: {text}")

    def _next_seq(self) -> int:
        seq = self.shell.seq
        self.shell.seq += 1
        return seq

    def _publish_viz(self, name: str, message: WireModel) -> None:
        self.shell.publish(self.bus.keys.viz(self.settings.agent_id, name), message)
