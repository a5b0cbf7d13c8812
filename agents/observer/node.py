"""The observer agent's process shell: drain the inboxes, call the pure policy, step the
activity that carries out its pending request, do their I/O, publish, and take part in the
lockstep (docs/protocol.md Sections 4, 5 and 9).

Per pass of the loop: take the newest Clock and the wake messages (tasks, link, motion
states); a pass's wake messages wait as one batch until the Clock of their newest stamp has
come (runtime.ticks), then: presence changes of the configured gesturers become policy
events, tasks and link messages too; PointingDone and the motion states of the awaited
FollowPath step the running activity, whose answers are policy events; the policy's timer
fires when simulation time reaches its deadline; then the report to the world:
``IdleUntil(state.deadline_ns or None)``, since everything the observer waits for arrives as
a wake message or is a policy deadline. Camera and pick requests are made before that report,
so simulation time stands still while the observer looks and thinks (P-4.8).

An activity begins only once the observer has a positioning pose of itself: a restarted
observer may be given a task before the world's first positioning message reaches it (they
come at the positioning rate, not every tick). Meanwhile it asks for every tick
(``IdleUntil(now + 1 ns)``), for at most FIRST_POSE_WAIT_S of simulation time; then the
activity begins anyway and says what it lacks.

One state for the conversation: the policy's ``state.pending`` is the request it waits for
and holds the activity carrying it out (policy_state.Pending). When the policy drops the
request (a deadline passed, the task ended), the activity goes with it; a drive of it still
under way is stopped, unless the activity started in its place has sent a FollowPath of its
own.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from agents.observer import policy_io as io
from agents.observer.activities import activity_for
from agents.observer.activities.base import (
    Activity,
    Begin,
    Capture,
    Captured,
    CaptureFailed,
    Event,
    MotionEnded,
    Move,
    Pick,
    PickAnswered,
    Place,
    PlaceAnswered,
    Pointed,
    Resources,
    Say,
    Show,
    Situation,
    Stop,
)
from agents.observer.activities.observe import Observe
from agents.observer.anchor_store import AnchorStore, AnchorStoreError
from agents.observer.obstacles import ObstacleMemory
from agents.observer.perception.object_model import ObjectModel
from agents.observer.perception.randomness import perception_rng, visualization_rng
from agents.observer.policy import step
from agents.observer.policy_state import ObserverState, Pending, Phase, initial_state
from agents.observer.settings import ObserverSettings
from agents.observer.telemetry import render
from agents.observer.world_link import WorldLink, WorldLinkError
from agents.runtime.logs import LogLevel, log_level
from agents.runtime.payload import sender_of, stamp_of
from agents.runtime.shell import AgentShell
from agents.runtime.status import motion_over
from agents.runtime.ticks import TickWait
from protocol.bus import Bus, Received
from protocol.codec import DecodeError
from protocol.messages import MotionState, PointingDone, ProtocolError, TaskRequest, WireModel
from protocol.replies import decode_error_reply

FIRST_POSE_WAIT_S = 2.0
"""Longest wait for the first positioning pose before an activity begins, s of simulation
time: many positioning periods (the worlds here send 10 per second)."""


@dataclass(frozen=True)
class _Batch:
    """The wake messages one pass took in, handled together at the tick of the newest."""

    tasks: list[Received]
    link: list[Received]
    state: list[Received]

    @property
    def newest_stamp_ns(self) -> int:
        stamps = [
            stamp_of(sample, family)
            for family, samples in (("tasks", self.tasks), ("link", self.link), ("state", self.state))
            for sample in samples
        ]
        return max(stamps, default=0)

    @property
    def size(self) -> int:
        return len(self.tasks) + len(self.link) + len(self.state)

    @property
    def last_arrival(self) -> int:
        return max((s.arrival for s in (*self.tasks, *self.link, *self.state)), default=0)

    def until(self, now_ns: int) -> _Batch:
        """The batch without what is stamped after ``now_ns`` (what P-4.15 refused)."""

        def keep(samples: list[Received], family: str) -> list[Received]:
            return [s for s in samples if stamp_of(s, family) <= now_ns]

        return _Batch(keep(self.tasks, "tasks"), keep(self.link, "link"), keep(self.state, "state"))


@dataclass
class ObserverNode:
    """One observer on ``bus``. ``open`` declares everything (presence last); ``run`` serves
    until ``stop`` is set; ``close`` undoes ``open``. ``seed`` seeds perception's and the
    visualization's randomness (perception/randomness.py)."""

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
        self.state = initial_state(
            agent_id,
            self.settings.dialogue_limits(),
            frozenset(self.store.symbols()),
            dict.fromkeys(self.settings.gesturer_ids),
        )
        self.obstacles = ObstacleMemory()
        self._viz_rng = visualization_rng(self.seed)
        self._events: deque[io.Event] = deque()
        self._handling: io.Event | None = None  # the event being stepped, for _abort
        self._batches: TickWait[_Batch] = TickWait(in_order=True)
        self._gone_flushed = False  # what was held when the world's token went was handled (P-3.4)
        self._reported: tuple[int, int, int | None] | None = None
        self._begin_waits: tuple[int, int] | None = None  # (request id, until_ns): Begin awaits the own pose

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
        """Everything that arrived since the last pass, in a fixed order, then the report. A
        batch stamped ahead of the clock waits for its tick: meanwhile nothing else is done."""
        clocked = self.shell.update_clock()
        batch = _Batch(self.shell.take("tasks"), self.shell.take("link"), self.shell.take("state"))
        if batch.tasks or batch.link or batch.state:
            self._batches.hold(batch, batch.newest_stamp_ns, batch.last_arrival)
        # Before the first Clock nothing is acted on (a task may come before tick 0 does, P-4.12, P-4.14),
        # nor after the world's token came back until its Clock did (P-4.17).
        released = self._batches.release(self.shell.release_ns, self.shell.clock_arrival)
        due = [refused.until(self.shell.now_ns) for refused in released.refused] + released.due
        if self.shell.world_gone and not self._gone_flushed:
            # No Clock may come (P-3.4): what was held when the world's token went is handled if
            # due, the rest dropped, and the task ends; what comes after waits for the world's
            # next Clock, as before the first one (P-4.17: after a router restart it comes).
            due += [held.until(self.shell.now_ns) for held in self._batches.flush()]
        self._gone_flushed = self.shell.world_gone
        for refused in released.refused:  # the bogus samples go, the rest is handled now (P-4.15)
            self.shell.counters["bad_input.future_stamp"] += refused.size - refused.until(self.shell.now_ns).size
            self._log(
                "warning",
                f"refused input stamped {refused.newest_stamp_ns / 1e9:g} s: the clock is at"
                f" {self.shell.now_ns / 1e9:g} s (P-4.15)",
            )
        for batch_due in due:
            self._pass(batch_due, clocked)
        if not due and not self._batches.waiting:
            self._pass(_Batch([], [], []), clocked)

    def _pass(self, batch: _Batch, clocked: bool) -> None:
        woken = self._take_presence()
        woken |= self._take_tasks(batch.tasks)
        woken |= self._take_link(batch.link)
        woken |= self._take_motion(batch.state)
        self._guarded(self._drain)
        self._guarded(self._begin_when_posed)
        if self.state.deadline_ns is not None and self.shell.now_ns >= self.state.deadline_ns:
            self._events.append(io.TimerFired())
            self._guarded(self._drain)
            woken = True
        self.shell.serve_info(busy=self.state.busy)
        self._report(clocked or woken)

    def _report(self, something_happened: bool) -> None:
        """IdleUntil the policy's deadline, after everything decided at this tick (P-4.6);
        again for a re-sent Clock (P-4.10) and whenever wakes were taken in."""
        until_ns = self.state.deadline_ns
        if self._begin_waits is not None:  # the next tick may bring the first positioning pose
            until_ns = self.shell.now_ns + 1 if until_ns is None else min(until_ns, self.shell.now_ns + 1)
        report = (self.shell.tick, self.shell.wake_seen, until_ns)
        if something_happened or report != self._reported:
            self.shell.idle_until(until_ns)
            self._reported = report

    def _take_presence(self) -> bool:
        changed = self.shell.world_lost()
        if changed:
            self._events.append(io.WorldLost())
        for event in self._presence.drain():
            if event.agent_id in self.settings.gesturer_ids:
                self._events.append(io.PeerPresent(event.agent_id) if event.alive else io.PeerLost(event.agent_id))
                changed = True
        return changed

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
                self.bus.keys.task_result(self.settings.agent_id), decode_error_reply(self.shell.header(), error)
            )

    def _take_link(self, samples: list[Received]) -> bool:
        for sample in samples:
            try:
                message = sample.decode("link")
            except DecodeError as error:
                self.shell.reply_error(sample, error, sender_of(error))
                continue
            assert isinstance(message, io.LinkMessage)  # the link family's models (LINK_MODELS) are these
            self._events.append(io.LinkReceived(message))
            self._guarded(self._drain)  # the policy sees the message first, so the activity acts on the current step
            if isinstance(message, PointingDone) and isinstance(self._activity(), Observe) and not self._begin_waits:
                self._guarded(self._step_activity, Pointed(message))
        return bool(samples)

    def _take_motion(self, samples: list[Received]) -> bool:
        for sample in samples:
            try:
                message = sample.decode("state")
            except DecodeError:
                self.shell.counters["bad_input.state"] += 1
                continue
            if isinstance(message, MotionState):
                pending, activity = self.state.pending, self._activity()
                if (
                    pending is not None
                    and activity is not None
                    and self._begin_waits is None
                    and activity.awaits_motion
                    and message.command_id == pending.command_id
                    and motion_over(message)
                ):
                    self._guarded(self._step_activity, MotionEnded(message.status, message.reason, message.contact))
            elif isinstance(message, ProtocolError):
                self._log("warning", f"world rejected a command: {message.code}: {message.detail}")
                if self.world.refused_base_frame(message):
                    self._log("warning", "the world takes no base-frame moves (protocol 1.2): sent in the world frame")
        return bool(samples)

    # -- surviving a bug ------------------------------------------------------------------------
    def _guarded(self, action: Callable[..., None], *args) -> None:
        """Run ``action``; an exception from the pure cores (a bug: planners answer typed
        outcomes) ends the current task with the reason, and the node goes on serving
        (issue 15). The traceback goes to the log."""
        try:
            action(*args)
        except Exception as error:  # noqa: BLE001 - any bug of the cores, reported and survived
            self._abort(error)

    def _abort(self, error: Exception) -> None:
        reason = f"{type(error).__name__}: {error}"[:400]
        self.shell.counters["internal_error"] += 1
        self._log("error", f"internal error, ending the current task: {reason}\n{traceback.format_exc()}")
        failed = self._handling
        taking = failed.request if isinstance(failed, io.TaskRequested) else None
        self._events.clear()
        self._events.append(io.TaskAborted(reason, taking))
        try:
            self._drain()
        except Exception as again:  # noqa: BLE001 - the abort itself failed: forget the task
            self._log("error", f"could not end the task cleanly ({type(again).__name__}: {again}); now idle")
            self._events.clear()
            self.state = replace(
                self.state, task=None, conversation=None, phase=Phase.IDLE, deadline_ns=None, pending=None
            )

    # -- the policy and its intents ------------------------------------------------------------
    def _drain(self) -> None:
        while self._events:
            event = self._events.popleft()
            self._handling = event
            before, task_before = self.state.pending, self.state.task
            self.state, intents = step(self.state, event, self.shell.now_ns)
            task = self.state.task
            if task is not None and (task_before is None or task.started_ns != task_before.started_ns):
                self.obstacles = self.obstacles.new_task()
            self.events_handled += 1
            stopped = False
            for intent in intents:
                if isinstance(intent, io.CancelMotion):
                    stopped = self._interrupt(before) or stopped
                else:
                    self._carry_out(intent)
            if self._dropped(before) and not stopped:
                replaced = self._activity()
                if replaced is None or not replaced.awaits_motion:  # else its FollowPath pre-empted the old one
                    self._interrupt(before)
            self._handling = None

    def _dropped(self, before: Pending | None) -> bool:
        """Whether the request pending before the last policy step is no longer awaited."""
        return before is not None and self.state.pending_request_id != before.request_id

    def _interrupt(self, dropped: Pending | None) -> bool:
        """The policy no longer waits for ``dropped``: stop its activity's drive, if one is
        under way. True when a stop was sent."""
        if dropped is None or dropped.activity is None or not dropped.activity.awaits_motion:
            return False
        self.world.stop(self.settings.linear_speed_m_s, self.settings.angular_speed_rad_s)
        return True

    def _carry_out(self, intent: io.Intent) -> None:
        keys = self.bus.keys
        if isinstance(intent, io.SendLink):
            self.shell.send(keys.link(intent.to_agent_id), intent.message)
        elif isinstance(intent, io.SendTaskResult):
            self.shell.send(keys.task_result(self.settings.agent_id), intent.result)
        elif isinstance(intent, io.StoreModel | io.RecordMatch):
            try:
                self._store(intent)
            except AnchorStoreError as error:  # the task fails, not the process (P-7.1)
                self._events.append(io.StoreFailed(str(error)[:300]))
        elif isinstance(intent, io.LogLine):
            self._log(intent.level, intent.text)
        else:
            self._start_activity(intent)

    def _store(self, intent: io.StoreModel | io.RecordMatch) -> None:
        if isinstance(intent, io.StoreModel):
            self.store.add(intent.symbol, intent.model, intent.anchored_from, intent.anchored_at_ns)
            self._log(
                "info",
                f"anchored {intent.symbol!r} (model {len(self.store.models(intent.symbol))}) "
                f"from {intent.anchored_from}; stored in {self.store.path}",
            )
        elif self.store.models(intent.symbol):
            self.store.record_match(intent.symbol, intent.model_index, intent.matched_at_ns)

    # -- the activity ----------------------------------------------------------------------------
    def _activity(self) -> Activity | None:
        pending = self.state.pending
        return None if pending is None else pending.activity

    def _start_activity(self, intent: io.Intent) -> None:
        pending = self.state.pending
        if pending is None or pending.request_id != getattr(intent, "request_id", None):
            raise RuntimeError(f"{intent!r} is not the request the policy waits for ({pending})")
        self.state = replace(self.state, pending=replace(pending, activity=activity_for(intent), command_id=None))
        self._begin_waits = None
        if self.world.pose_of(self.settings.agent_id) is None:
            self._begin_waits = (pending.request_id, self.shell.now_ns + round(FIRST_POSE_WAIT_S * 1e9))
            self._log("info", "waiting for the first positioning pose of the observer")
            return
        self._step_activity(Begin())

    def _begin_when_posed(self) -> None:
        """Begin the activity that waits for the own pose, once it came or the wait is over."""
        if self._begin_waits is None:
            return
        request_id, until_ns = self._begin_waits
        pending = self.state.pending
        if pending is None or pending.request_id != request_id or pending.activity is None:
            self._begin_waits = None  # the policy dropped the request meanwhile
            return
        if self.world.pose_of(self.settings.agent_id) is None and self.shell.now_ns < until_ns:
            return
        self._begin_waits = None
        self._step_activity(Begin())

    def _step_activity(self, event: Event | None) -> None:
        """Step the running activity with ``event`` and carry out its requests; what the world
        answers at once (a frame, a pick) is the next event, within this pass."""
        while event is not None:
            pending = self.state.pending
            assert pending is not None and pending.activity is not None, "stepped with no activity running"
            result = pending.activity.step(event, self._situation())
            if result.activity is None and any(isinstance(r, (Capture, Pick, Place)) for r in result.requests):
                raise RuntimeError(f"an activity that is over asked the world for more: {result.requests}")
            self.obstacles = result.obstacles
            event, command_id = None, pending.command_id
            for index, request in enumerate(result.requests):
                if isinstance(request, (Capture, Pick, Place)) and index != len(result.requests) - 1:
                    raise RuntimeError(f"{type(request).__name__} must end a step: {result.requests}")
                if isinstance(request, Say):
                    self._log(request.level, request.text)
                elif isinstance(request, Show):
                    for name, message in render(request.record, self.shell.now_ns, self.shell.header, self._viz_rng):
                        self._publish_viz(name, message)
                elif isinstance(request, Move):
                    command_id = self.world.follow_path(
                        list(request.waypoints_xy_m),
                        request.final_yaw_rad,
                        self.settings.linear_speed_m_s,
                        self.settings.angular_speed_rad_s,
                        reverse=request.reverse,
                        in_base_frame=request.in_base_frame,
                    )
                elif isinstance(request, Stop):
                    self.world.stop(self.settings.linear_speed_m_s, self.settings.angular_speed_rad_s)
                elif isinstance(request, Capture):
                    try:
                        frame = self.world.capture()
                        assert self.world.last_frame_message is not None  # capture keeps the frame it decoded
                        event = Captured(frame, self.world.last_frame_message)
                    except WorldLinkError as error:
                        event = CaptureFailed(str(error))
                elif isinstance(request, Pick):
                    event = PickAnswered(self.world.pick())
                elif isinstance(request, Place):
                    event = PlaceAnswered(self.world.place(request.at_xy_m))
            self.state = replace(self.state, pending=replace(pending, activity=result.activity, command_id=command_id))
            if result.answer is not None:
                self._events.append(result.answer)

    def _situation(self) -> Situation:
        self.world.update_poses()
        return Situation(
            now_ns=self.shell.now_ns,
            agent_id=self.settings.agent_id,
            tracked_ids=self.world.tracked_ids,
            poses=dict(self.world.poses),
            obstacles=self.obstacles,
            resources=self.resources,
            linear_speed_m_s=self.settings.linear_speed_m_s,
            angular_speed_rad_s=self.settings.angular_speed_rad_s,
            rng=lambda purpose: perception_rng(self.seed, purpose, self.shell.now_ns),
            models_of=self._models_of,
            wall_s=time.perf_counter,
        )

    def _models_of(self, symbol: str) -> list[ObjectModel]:
        return [ObjectModel(symbol, r.model.arrays["histogram"]) for r in self.store.models(symbol)]

    # -- output ----------------------------------------------------------------------------------
    def _log(self, level: LogLevel | str, text: str) -> None:
        self.shell.log(level, text)
        if self.echo is not None:
            self.echo(f"[{self.shell.now_ns / 1e9:8.2f} s] {log_level(level).name.lower()}: {text}")

    def _publish_viz(self, name: str, message: WireModel) -> None:
        self.shell.publish(self.bus.keys.viz(self.settings.agent_id, name), message)
