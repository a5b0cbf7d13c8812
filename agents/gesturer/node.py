"""The gesturer process shell: drain the inbox, step the pure policy, execute its intents, publish.

Everything that decides lives in agents/gesturer/policy.py; this module only translates between
the bus and the policy's events and intents (agents/gesturer/policy_types.py):

- link messages on ``link/{me}`` -> ``LinkReceived`` (undecodable ones answered with
  ProtocolError to their sender, P-7.2); terminal MotionState / JointState on
  ``world/{me}/state/**`` -> ``MotionFinished`` / ``ArmFinished`` (the policy matches the
  command ids); a disappearing liveliness token -> ``PeerLost``; every Clock -> ``Tick``;
  the world's token gone -> ``WorldLost``, and back with its Clock -> ``WorldBack`` (P-4.17);
- ``CaptureAndLocate`` -> wait until a few positioning readings were taken while standing
  still, then a camera request on ``world/{me}/camera``, detection and floor localization
  (agents/gesturer/locate.py) -> ``Located``;
- ``PlanPointingPose`` -> ``plan_in_view.plan_in_view`` (pointing_pose's planner, keeping the
  target within the camera's view from the pose) -> ``PlanComputed``, and the plan
  on ``{me}/viz/plan/*`` (foxglove.Grid maps, a PlanSummary);
- ``Drive`` / ``TurnInPlace`` / ``StopMotion`` -> FollowPath; ``MoveArm`` -> MoveJoints;
  ``SendLink`` -> the message with this agent's next seq (AgentShell.send); ``LogLine`` ->
  foxglove.Log.

Lockstep (docs/protocol.md Section 4) through AgentShell: after every new Clock or wake
message the node reports once, after everything it decided was published (P-4.6):
TickAck while it needs simulation time to pass tick by tick (collecting positioning
readings), otherwise IdleUntil(policy.next_wake_ns(state)). A re-sent Clock is answered
again (P-4.10). Every stamp is simulation time; the wall clock only bounds waits for replies.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from agents.gesturer.locate import FrameError, average_pose, decode_frame, seen_objects, sighting_of
from agents.gesturer.memory import Detection
from agents.gesturer.perception.floor_obstacles import FloorObstacleParams, floor_obstacles
from agents.gesturer.perception.model import ClassModel
from agents.gesturer.plan_in_view import ViewLimit, plan_in_view, view_limit
from agents.gesturer.plan_viz import coverage_grid, plan_grids, plan_summary
from agents.gesturer.pointing_pose import SceneParams
from agents.gesturer.policy import GesturerPolicy
from agents.gesturer.policy_types import (
    ArmFinished,
    CaptureAndLocate,
    ConversationClosed,
    Drive,
    Event,
    Intent,
    LinkReceived,
    Located,
    LogLine,
    MotionFinished,
    MoveArm,
    PeerLost,
    Phase,
    PlanPointingPose,
    PolicyConfig,
    SendLink,
    ShowSearch,
    ShutdownRequested,
    StopMotion,
    Tick,
    TurnInPlace,
    WorldBack,
    WorldLost,
)
from agents.gesturer.unknown_obstacles import unknown_objects
from agents.runtime.payload import sender_of
from agents.runtime.shell import AgentShell
from agents.runtime.status import joints_over, motion_over
from agents.runtime.ticks import TickWait
from protocol.bus import Bus, Received
from protocol.codec import DecodeError
from protocol.messages import (
    CameraFrame,
    CameraRequest,
    FollowPath,
    JointState,
    Message,
    MotionState,
    MoveJoints,
    Point2D,
    PositioningPose,
    ProtocolError,
    TaskRequest,
    TaskResult,
)
from protocol.replies import decode_error_reply


@dataclass(frozen=True)
class NodeOptions:
    """How the shell executes intents (not behaviour the policy decides).

    ``positioning_samples``: readings averaged for the GA's own pose (taken while standing
    still; yaw noise shrinks by sqrt(n)); ``positioning_wait_s``: simulation seconds after which
    fewer readings are used (at least one); ``camera_timeout_s``: wall-clock bound on one camera
    request (the world answers at the current tick, P-4.8). A message stamped after the
    current Clock waits for it, and is refused once a later Clock shows it bogus (P-4.15).
    ``floor``: how a frame's floor is told from what stands on it (perception/floor_obstacles.py).
    """

    positioning_samples: int = 8
    positioning_wait_s: float = 2.0
    camera_timeout_s: float = 20.0
    floor: FloorObstacleParams = field(default_factory=FloorObstacleParams)

    def __post_init__(self) -> None:
        if self.positioning_samples < 1:
            raise ValueError("positioning_samples must be at least 1")


class GesturerNode:
    """One gesturer on a Bus. ``open`` declares everything, ``run(stop)`` serves until the
    event is set, then ends the open conversation and ``close`` undeclares."""

    def __init__(
        self,
        bus: Bus,
        config: PolicyConfig,
        models: dict[str, ClassModel],
        scene: SceneParams,
        options: NodeOptions = NodeOptions(),
        progress: Callable[[str], None] | None = None,
    ) -> None:
        missing = sorted(set(config.known_symbols) - set(models))
        if missing:
            raise ValueError(f"gesturer: no detector model for {', '.join(missing)}")
        self.bus = bus
        self.agent_id = config.agent_id
        self.config = config
        self.policy = GesturerPolicy(config)
        self.state = self.policy.initial_state()
        self.models = models
        self.scene = scene
        self.options = options
        self.progress = progress or (lambda line: None)
        self._floor_lab: np.ndarray | None = None  # the floor's colour, from the first frame that showed it plain
        keys = bus.keys
        self.shell = AgentShell(
            bus,
            self.agent_id,
            "gesturer",
            wake_keys={
                "link": keys.link(self.agent_id),
                "state": keys.state_all(self.agent_id),
                "tasks": keys.task(self.agent_id),
            },
            symbols=lambda: sorted(config.known_symbols),
        )
        self._own_readings: deque[PositioningPose] = deque(maxlen=64)
        self._latest_pose: dict[str, PositioningPose] = {}
        self._path_command: int | None = None
        self._still_since_ns: int | None = 0
        self._locate: CaptureAndLocate | None = None
        self._locate_since_ns = 0
        self._events: deque[Event] = deque()
        self._view: ViewLimit | None = None
        self._waiting: TickWait[Message] = TickWait()
        self._opened = False

    # -- lifecycle ------------------------------------------------------------------------------
    def open(self) -> None:
        keys = self.bus.keys
        self._ips = self.bus.subscribe(keys.ips_all(), capacity=1024)
        self._presence = self.bus.watch_presence(keys.presence_all())
        self.shell.open()
        self._opened = True
        self.shell.log("info", f"gesturer {self.agent_id} up; symbols {', '.join(sorted(self.config.known_symbols))}")

    def close(self) -> None:
        if not self._opened:
            return
        self._opened = False
        self.shell.close()
        self._ips.close()
        self._presence.close()

    def run(self, stop: threading.Event, poll_s: float = 0.05) -> None:
        """Serve until ``stop`` is set; then refuse new work and end the open conversation."""
        seen = self.bus.doorbell.rings
        while not stop.is_set():
            self.poll()
            seen = self.bus.wait_for_input(poll_s, seen)
        self.shutdown()

    def shutdown(self) -> None:
        """ShutdownRequested: the policy ends the conversation (ConversationEnd aborted, retract)."""
        self._feed(ShutdownRequested())
        self._drain_events()

    @property
    def busy(self) -> bool:
        return self.state.conversation is not None

    # -- one pass over the inbox ------------------------------------------------------------------
    def poll(self) -> None:
        """Take everything that arrived, step the policy, execute, then report to the lockstep.

        A wake message stamped after the current Clock waits for that Clock (it comes from
        the world right after, or from a peer that saw it first), so each message is handled
        at the tick it belongs to whatever the order of arrival: the run does not depend on
        the machine's timing.
        """
        wakes_before = self.shell.wake_seen
        for sample in self.shell.take("link"):
            self._decode_link(sample)
        for sample in self.shell.take("state"):
            self._decode_state(sample)
        for sample in self.shell.take("tasks"):
            self._decode_task(sample)
        new_clock = self.shell.update_clock()
        self._take_positioning()
        for event in self._presence.drain():
            if not event.alive and event.agent_id and event.agent_id != self.agent_id:
                self._feed(PeerLost(event.agent_id))
        self._take_world()
        # Before the first Clock nothing is acted on (P-4.12): no stamp is due at tick -1; nor
        # after the world's token came back until its Clock did (P-4.17).
        released = self._waiting.release(self.shell.release_ns, self.shell.clock_arrival)
        self.shell.refuse_future(released.refused)
        due = released.due
        for message in due:
            self._on_message(message)
        if new_clock:
            self._feed(Tick())
        self._drain_events()
        self._service_locate()
        self.shell.serve_info(self.busy)
        if (new_clock or released.due or released.refused or self.shell.wake_seen != wakes_before) and not (
            self._waiting.waiting
        ):
            self._report()  # not while a counted message still waits for its tick; once it is
            # released or refused (with no new Clock) the report is owed

    def _take_world(self) -> None:
        """WorldLost when the world's token goes (P-3.4), WorldBack once its Clock came again
        (P-4.17). What was in flight with the world is unknown after a loss: the base's
        standing still is counted again from the stop the policy sends when the world is back."""
        if self.shell.world_lost():
            self._path_command, self._still_since_ns = None, None
            self._feed(WorldLost())
        if self.shell.world_back():
            self._feed(WorldBack())

    def _report(self) -> None:
        if self._locate is not None:
            self.shell.ack()  # positioning readings need ticks to pass
        else:
            self.shell.idle_until(self.policy.next_wake_ns(self.state))

    # -- inputs -------------------------------------------------------------------------------------
    def _take_positioning(self) -> None:
        for sample in self._ips.drain():
            try:
                reading = sample.decode("ips")
            except DecodeError:
                self.shell.counters["bad_input.ips"] += 1
                continue
            if isinstance(reading, PositioningPose):
                self._latest_pose[reading.agent_id] = reading
                if reading.agent_id == self.agent_id:
                    self._own_readings.append(reading)

    def _decode_link(self, sample: Received) -> None:
        try:
            message = sample.decode("link")
        except DecodeError as error:
            self.shell.reply_error(sample, error, sender_of(error))
            return
        if isinstance(message, Message):
            self._waiting.hold(message, message.header.stamp_ns, sample.arrival)

    def _decode_task(self, sample: Received) -> None:
        """P-9.4: a gesturer takes no tasks; a TaskRequest is rejected (at its tick), an
        undecodable one answered with a ProtocolError, both on ``tasks/{me}/result``."""
        try:
            message = sample.decode("tasks")
        except DecodeError as error:
            self.shell.counters[f"bad_input.{error.code}"] += 1
            if error.schema_name != ProtocolError.SCHEMA_NAME:
                self.shell.publish(
                    self.bus.keys.task_result(self.agent_id), decode_error_reply(self.shell.header(), error)
                )
            return
        if isinstance(message, TaskRequest):
            self._waiting.hold(message, message.header.stamp_ns, sample.arrival)

    def _reject_task(self, request: TaskRequest) -> None:
        self.shell.log(
            "warning", f"a gesturer takes no tasks; rejected task {request.task_id} from {request.header.sender}"
        )
        self.shell.publish(
            self.bus.keys.task_result(self.agent_id),
            TaskResult(
                header=self.shell.header(),
                task_id=request.task_id,
                symbol=request.symbol,
                outcome="rejected",
                reason="a gesturer takes no tasks (P-9.4)",
                used_gesture=False,
                attempts=0,
                rounds=0,
                sim_time_s=0.0,
            ),
        )

    def _decode_state(self, sample: Received) -> None:
        try:
            message = sample.decode("state")
        except DecodeError as error:
            self.shell.counters[f"bad_input.{error.code}"] += 1
            self.shell.log("warning", f"bad state message on {sample.key}: {error}")
            return
        if isinstance(message, Message):
            self._waiting.hold(message, message.header.stamp_ns, sample.arrival)

    def _on_message(self, message: Message) -> None:
        if isinstance(message, MotionState):
            if motion_over(message):
                if message.command_id == self._path_command:
                    self._path_command = None
                    self._still_since_ns = message.header.stamp_ns
                contact = None if message.contact is None else (message.contact.x_m, message.contact.y_m)
                self._feed(MotionFinished(message.command_id, message.status, message.reason, contact))  # type: ignore[arg-type]
        elif isinstance(message, JointState):
            if joints_over(message):
                self._feed(ArmFinished(message.command_id, message.status, message.reason))  # type: ignore[arg-type]
        elif isinstance(message, ProtocolError) and message.header.sender == "world":
            self.shell.log("warning", f"world refused a command: {message.code}: {message.detail}")
        elif isinstance(message, TaskRequest):
            self._reject_task(message)
        else:
            self._feed(LinkReceived(message))

    # -- the policy ---------------------------------------------------------------------------------
    def _feed(self, event: Event) -> None:
        self._events.append(event)

    def _drain_events(self) -> None:
        """Step the policy on every queued event; intents may queue more (Located, PlanComputed)."""
        while self._events:
            event = self._events.popleft()
            self.state, intents = self.policy.step(self.state, event, self.shell.now_ns)
            for intent in intents:
                self._execute(intent)

    def _execute(self, intent: Intent) -> None:
        keys, shell = self.bus.keys, self.shell
        if isinstance(intent, SendLink):
            message = shell.send(keys.link(intent.receiver_id), intent.message)
            self.progress(f"-> {intent.receiver_id}: {getattr(message, 'kind', type(message).__name__)}")
        elif isinstance(intent, CaptureAndLocate):
            self._locate, self._locate_since_ns = intent, shell.now_ns
        elif isinstance(intent, PlanPointingPose):
            self._plan(intent)
        elif isinstance(intent, Drive):
            self._follow_path(
                intent.command_id,
                intent.waypoints_xy_m,
                intent.final_yaw_rad,
                intent.linear_speed_m_s,
                intent.angular_speed_rad_s,
                intent.reverse,
            )
        elif isinstance(intent, TurnInPlace):
            self._follow_path(
                intent.command_id, (), intent.final_yaw_rad, intent.linear_speed_m_s, intent.angular_speed_rad_s
            )
        elif isinstance(intent, StopMotion):
            self._follow_path(
                intent.command_id, (), None, self.config.linear_speed_m_s, self.config.angular_speed_rad_s
            )
        elif isinstance(intent, MoveArm):
            shell.publish(
                keys.cmd_joints(self.agent_id),
                MoveJoints(
                    header=shell.header(self._conversation_id()),
                    command_id=intent.command_id,
                    joint_names=list(intent.joint_names),
                    positions_rad=list(intent.positions_rad),
                    duration_s=intent.duration_s,
                ),
            )
        elif isinstance(intent, ConversationClosed):
            self.progress(f"conversation {intent.conversation_id} closed: {intent.outcome} {intent.reason}")
        elif isinstance(intent, ShowSearch):
            shell.publish(
                keys.viz(self.agent_id, "search/coverage"), coverage_grid(intent.spec, intent.miss, shell.now_ns)
            )
        elif isinstance(intent, LogLine):
            shell.log(intent.level, intent.text)
        else:
            raise TypeError(f"not a gesturer intent: {intent!r}")

    def _conversation_id(self) -> str:
        return self.state.conversation.conversation_id if self.state.conversation is not None else ""

    def _follow_path(
        self,
        command_id: int,
        waypoints: tuple[tuple[float, float], ...],
        final_yaw_rad: float | None,
        linear_speed_m_s: float,
        angular_speed_rad_s: float,
        reverse: bool = False,
    ) -> None:
        self._path_command, self._still_since_ns = command_id, None
        self.shell.publish(
            self.bus.keys.cmd_path(self.agent_id),
            FollowPath(
                header=self.shell.header(self._conversation_id()),
                command_id=command_id,
                waypoints=[Point2D(x_m=x, y_m=y) for x, y in waypoints],
                final_yaw_rad=final_yaw_rad,
                linear_speed_m_s=linear_speed_m_s,
                angular_speed_rad_s=angular_speed_rad_s,
                reverse=reverse,
            ),
        )

    # -- perception ---------------------------------------------------------------------------------
    def _still_readings(self) -> list[PositioningPose]:
        """Own readings since the base stopped, up to the current tick: one stamped later may
        already be in (the world publishes it just before that tick's Clock), and using it
        would make the result depend on the machine's timing."""
        if self._still_since_ns is None:
            return []
        now_ns = self.shell.now_ns
        return [r for r in self._own_readings if self._still_since_ns <= r.header.stamp_ns <= now_ns]

    def _service_locate(self) -> None:
        """Capture and locate once enough still readings are in (or the wait ran out)."""
        intent = self._locate
        if intent is None:
            return
        if self.state.phase is not Phase.LOCATING or self.state.pending_id != intent.request_id:
            self._locate = None  # the policy moved on (deadline, peer lost)
            return
        readings = self._still_readings()[-self.options.positioning_samples :]
        waited_ns = self.shell.now_ns - self._locate_since_ns
        if len(readings) < self.options.positioning_samples and (
            not readings or waited_ns < self.options.positioning_wait_s * 1e9
        ):
            return
        located = self._capture(intent, readings)
        if located is None:
            return  # retried at the next tick
        self._locate = None
        self._feed(located)
        self._drain_events()
        self._service_locate()

    def _capture(self, intent: CaptureAndLocate, readings: list[PositioningPose]) -> Located | None:
        replies = self.bus.request(
            self.bus.keys.camera(self.agent_id),
            CameraRequest(header=self.shell.header(self._conversation_id()), include_depth=False),
            self.options.camera_timeout_s,
        )
        frames = [r.message for r in replies if isinstance(r.message, CameraFrame)]
        if not frames:
            why = "; ".join(str(r.error or getattr(r.message, "detail", r.message)) for r in replies) or "no reply"
            self.shell.log("warning", f"camera request failed ({why}); retrying")
            return None
        try:
            decoded = decode_frame(frames[0])
        except FrameError as error:
            self.shell.log("warning", f"{error}; retrying")
            return None
        objects = seen_objects(decoded, self.models)
        base = average_pose(readings)
        self._view = view_limit(decoded.camera_matrix, decoded.rgb.shape[0], decoded.cam2world, base) or self._view
        sighting = sighting_of(objects, intent.symbol)
        seen = (
            ", ".join(
                f"{o.symbol}{'?' if o.alternative else ''}@({o.centroid_m[0]:.2f}, {o.centroid_m[1]:.2f})"
                f" {o.shape:+.2f}{' look-alike?' if o.look_alike else ''}"
                for o in objects
            )
            or "nothing"
        )
        self.shell.log(
            "info",
            f"{intent.purpose}: at ({base.x_m:.2f}, {base.y_m:.2f}, {base.yaw_rad:.2f}) from "
            f"{len(readings)} readings, saw {seen}",
        )
        detections = tuple(
            Detection(
                o.symbol,
                (float(o.centroid_m[0]), float(o.centroid_m[1]), float(o.centroid_m[2])),
                o.shape,
                o.look_alike,
            )
            for o in objects
        )
        robots = tuple(
            (reading.pose.x_m, reading.pose.y_m)
            for agent, reading in self._latest_pose.items()
            if agent != self.agent_id
        )
        floor = floor_obstacles(
            decoded.rgb,
            decoded.camera_matrix,
            decoded.cam2world,
            [(float(o.centroid_m[0]), float(o.centroid_m[1])) for o in objects],
            self.options.floor,
            self._floor_lab,
        )
        if self._floor_lab is None:
            self._floor_lab = floor.floor_lab  # the first plain floor sets the colour
        return Located(intent.request_id, base, sighting, detections, robots, floor)

    # -- planning -----------------------------------------------------------------------------------
    def _plan(self, intent: PlanPointingPose) -> None:
        conversation = self.state.conversation
        peer = self._latest_pose.get(conversation.peer_id) if conversation is not None else None
        observer_xy = (peer.pose.x_m, peer.pose.y_m) if peer is not None else None
        started = time.perf_counter()  # wall time only for the reported planning cost
        event, plan = plan_in_view(intent, self.scene, observer_xy, self._view)
        plan_time_ms = 1000.0 * (time.perf_counter() - started)
        if plan is not None:
            for name, grid in plan_grids(plan, self.shell.now_ns).items():
                self.shell.publish(self.bus.keys.viz(self.agent_id, name), grid)
            self.shell.publish(
                self.bus.keys.viz(self.agent_id, "plan/summary"),
                plan_summary(
                    self.shell.header(self._conversation_id()),
                    plan,
                    intent.symbol,
                    intent.round,
                    intent.base,
                    plan_time_ms,
                ),
            )
            self.shell.log(
                "info",
                f"plan round {intent.round}: goal ({plan.best.x_m:.2f}, {plan.best.y_m:.2f}, "
                f"{plan.best.yaw_rad:.2f}) success {plan.best.success:.2f} "
                f"t_total {plan.best.t_total_s:.1f} s ({plan_time_ms:.0f} ms){_counted(intent, self.scene)}",
            )
        self._feed(event)


def _counted(intent: PlanPointingPose, scene: SceneParams) -> str:
    """For the plan's log line: the unknown things the success model counted as objects."""
    found = unknown_objects(intent.seen, intent.sighting.objects_xyz_m, scene.unknown_objects)
    if not len(found):
        return ""
    places = ", ".join(f"({x:.2f}, {y:.2f})" for x, y, _ in found)
    return f"; counting {len(found)} unknown thing(s) as objects: {places}"
