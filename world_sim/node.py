"""The world process: a thin shell around :class:`world_sim.sim.World` on a Bus.

One thread does everything: drain the inboxes, call the core, publish. Per loop:

1. Handle every input that arrived: presence changes, lockstep reports, wake messages seen on
   ``link/*`` and ``tasks/*``, path and joint commands, and the queryables (camera, pick,
   experimenter). Commands take effect at the current tick.
2. If the lockstep rule allows (world_sim/lockstep.py) and, at a finite ``rate``, the wall
   clock has caught up, advance one tick and publish, in this order: state changes
   (``world/A/state/**``), positioning poses and truth when due, then ``Clock``. Agents that
   see ``Clock(k)`` have therefore already received everything stamped ``k``.

Nothing the world publishes depends on wall time: the rate only paces the ticks, so the
same scenario, seed and agent behaviour give the same messages at ``--rate 1`` and ``max``.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import secrets
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from protocol.bus import Bus, IncomingRequest
from protocol.codec import DecodeError, encode
from protocol.keys import check_agent_id
from protocol.messages import (
    CameraFrame,
    CameraRequest,
    Clock,
    CompressedImage,
    DescriptionRequest,
    ExperimenterResult,
    FollowPath,
    IdleUntil,
    JointState,
    MapRequest,
    MotionState,
    MoveJoints,
    MoveObjects,
    ObjectPlacement,
    PickRequest,
    PickResult,
    PlaceRequest,
    PlaceResult,
    PositioningPose,
    ProtocolError,
    ShuffleObjects,
    TickAck,
    TruthBody,
    TruthEvent,
    TruthState,
)
from protocol.messages.base import Header
from protocol.messages.foxglove import CameraCalibration, Pose, Quaternion, Time, Vector3
from protocol.messages.geometry import Point2D
from protocol.messages.world import MotionStatus as WireMotionStatus
from protocol.replies import decode_error_reply
from world_sim import sim as core
from world_sim.description import prior_map, robot_description
from world_sim.errors import UnknownAgentError, WorldError
from world_sim.lockstep import Lockstep, LockstepReport
from world_sim.scenario import Scenario, ShuffleTask
from world_sim.scene_viz import SceneViz

SENDER = "world"
CLOCK_RESEND_WALL_S = 0.5
OWN_STATE_MEMORY = 10_000  # own state messages not yet seen back on the subscription
PROGRESS_HZ = 1.0  # "moving" MotionState / JointState while a command runs (each is a wake message)


@dataclass(frozen=True)
class NodeSettings:
    """How the world process runs. ``rate`` None = as fast as lockstep allows.

    ``lockstep`` None: every present agent among ``participants`` takes part (default: both
    robots of the scenario); ``lockstep_enabled`` False never waits. ``wait_for``: agent ids
    whose presence the clock waits for before the first tick (so a launcher can start the
    world first). ``max_sim_ns``: no tick beyond this simulation time; then :meth:`WorldNode.run`
    returns if ``exit_at_max_sim``, else it keeps serving queries with the clock stopped.
    ``hold_until_first_task``: tick 0 (and so the whole session) starts only when the first
    message to an agent's task or link key is seen (P-4.14), so that a session does not depend on
    when the one who sends tasks connects (`anchoring world --start first-task`, the default).
    """

    rate: float | None = None
    participants: frozenset[str] | None = None
    lockstep_enabled: bool = True
    wait_for: frozenset[str] = frozenset()
    max_sim_ns: int | None = None
    exit_at_max_sim: bool = True
    hold_until_first_task: bool = False


def _collision_reason(blocked_by: str | None) -> str:
    """MotionState.reason of a blocked path: what was hit, never which body (P-6.2)."""
    if blocked_by is None:
        return "collision"
    return f"collision with {'an' if blocked_by[0] in 'aeiou' else 'a'} {blocked_by}"


def _error_reason(error: Exception) -> str:
    code = getattr(error, "code", "bad_command")
    return f"{code}: {error}"


class WorldNode:
    """Serves one World on one Bus. Call :meth:`open`, then :meth:`poll` (or :meth:`run`)."""

    def __init__(
        self,
        world: core.World,
        bus: Bus,
        settings: NodeSettings = NodeSettings(),
        wall_clock: Callable[[], float] = time.monotonic,
        epoch: str | None = None,
    ) -> None:
        """``epoch``: the Clock's epoch (P-4.16); None draws a new one, as every start must."""
        self.world = world
        self.bus = bus
        self.keys = bus.keys
        self.settings = settings
        self._wall = wall_clock
        candidates = settings.participants if settings.participants is not None else frozenset(world.agent_ids)
        self.lockstep = Lockstep(candidates=candidates, enabled=settings.lockstep_enabled)
        self._seq = 0
        scenario = world.scenario
        self._ips_every = max(1, round(scenario.tick_hz / scenario.positioning.rate_hz))
        self._progress_every = max(1, round(scenario.tick_hz / PROGRESS_HZ))
        self._started = not settings.wait_for and not settings.hold_until_first_task
        self._first_task_seen = False
        self._scene_viz = SceneViz(world.scenario, world.gesturer_body, world.observer_body)  # Foxglove view of truth
        self._wall_origin: float | None = None
        self._sim_origin_ns = 0
        self._last_clock_wall = 0.0
        self._last_clock: Clock | None = None
        self._present: set[str] = set()
        self._refused_reports: set[str] = set()  # agents a report of an unpublished tick came as (P-4.18)
        self.epoch = epoch or secrets.token_hex(8)  # a restart is a new epoch, never a jump back
        self.counters = {"commands": 0, "rejected": 0, "camera_frames": 0, "bad_inputs": 0, "ticks": 0}
        self._opened = False

    # ------------------------------------------------------------------ lifecycle

    def open(self) -> None:
        keys = self.keys
        self._presence = self.bus.watch_presence(keys.presence_all())
        self._lockstep_sub = self.bus.subscribe(keys.lockstep_all(), capacity=4096)
        self._link_sub = self.bus.subscribe(keys.link_all(), capacity=4096)
        self._tasks_sub = self.bus.subscribe(keys.tasks_all(), capacity=4096)
        self._cmd_sub = self.bus.subscribe(keys.cmd_all(), capacity=4096)
        self._state_sub = self.bus.subscribe(keys.state_any(), capacity=4096)
        self._own_state: dict[str, deque[bytes]] = {}
        self._camera = {a: self.bus.serve(keys.camera(a)) for a in self.world.agent_ids}
        self._pick = {a: self.bus.serve(keys.pick(a)) for a in self.world.agent_ids}
        self._place = {a: self.bus.serve(keys.place(a)) for a in self.world.agent_ids}
        self._description = {a: self.bus.serve(keys.description(a)) for a in self.world.agent_ids}
        self._map = self.bus.serve(keys.prior_map())
        self._experimenter = self.bus.serve(keys.experimenter())
        self._token = self.bus.declare_presence(SENDER, keys.world_presence())  # last: everything is served (P-3.5)
        self._opened = True
        if self._started:
            self._publish_first_tick()

    def _publish_first_tick(self) -> None:
        """Tick 0's positioning, truth and Clock. With ``wait_for`` they go out only once all
        those agents are present, so every one of them has the same readings from tick 0 on:
        a reading published before an agent subscribed would be seen by it on some runs only."""
        self._publish_ips()
        self._publish_truth()
        self._publish_clock()

    def close(self) -> None:
        if not self._opened:
            return
        for handle in (
            self._token,
            self._presence,
            self._lockstep_sub,
            self._link_sub,
            self._tasks_sub,
            self._cmd_sub,
            self._state_sub,
            self._experimenter,
            self._map,
            *self._camera.values(),
            *self._pick.values(),
            *self._place.values(),
            *self._description.values(),
        ):
            with contextlib.suppress(Exception):  # closing must not mask the reason we stop
                handle.close()
        self._opened = False

    def run(self, stop: threading.Event, progress: Callable[[str], None] | None = None) -> None:
        """Serve until ``stop`` is set or ``max_sim_ns`` is reached."""
        last_report = self._wall()
        while not stop.is_set():
            self.poll(0.05)
            if (
                self.settings.exit_at_max_sim
                and self.settings.max_sim_ns is not None
                and self.world.stamp_ns >= self.settings.max_sim_ns
            ):
                break
            if progress is not None and self._wall() - last_report >= 10.0:
                last_report = self._wall()
                blocking = self.lockstep.blocking(self.world.tick_index, self.world.stamp_ns)
                progress(
                    f"world: t = {self.world.stamp_s:.1f} s sim, tick {self.world.tick_index},"
                    f" participants {self.lockstep.participants}, waiting for {blocking or 'nobody'}"
                )

    # ------------------------------------------------------------------ one iteration

    def poll(self, timeout_s: float) -> bool:
        """Handle what arrived; advance one tick if allowed. Returns True if it advanced."""
        seen = self.bus.doorbell.rings
        self.handle_inputs()
        wait_s = self._advance_wait_s()
        if wait_s == 0.0:
            self._advance()
            return True
        if self._wall() - self._last_clock_wall > CLOCK_RESEND_WALL_S:
            self._resend_clock()
        self.bus.wait_for_input(min(timeout_s, wait_s), seen)
        return False

    def handle_inputs(self) -> None:
        # Reports first, wakes and commands after: an agent publishes its link messages and
        # commands before its report (P-4.6), so everything that preceded a report taken here
        # is in the inboxes drained below. Draining reports last would race: a report that
        # arrived between the two drains would be taken without the wake that came before it.
        reports = self._lockstep_sub.drain()
        gone_at: dict[str, int] = {}  # agent -> arrival of its token's last disappearance in this pass
        for event in self._presence.drain():
            if event.agent_id is None:
                continue
            if not event.alive:
                gone_at[event.agent_id] = event.arrival
            if event.alive:
                self._present.add(event.agent_id)
                if self.lockstep.appeared(event.agent_id):
                    self._resend_clock()
            else:
                self._present.discard(event.agent_id)
                self.lockstep.disappeared(event.agent_id)
        for sample in self._link_sub.drain():
            receiver = self.keys.agent_of(sample.key)
            if receiver is not None:
                self.lockstep.wake(receiver)
                self._first_task_seen = True
        for sample in self._tasks_sub.drain():
            agent = self.keys.agent_of(sample.key)
            if agent is not None and sample.key == self._task_key(agent):
                self.lockstep.wake(agent)
                self._first_task_seen = True
        if (
            not self._started
            and self.settings.wait_for <= self._present
            and (self._first_task_seen or not self.settings.hold_until_first_task)
        ):
            self._started = True
            if self._opened:
                self._publish_first_tick()
        self._count_foreign_state()
        for sample in self._cmd_sub.drain():
            self._safely(self._on_command, sample)
        for sample in reports:
            # A report that arrived before its sender's token went is the gone instance's: taken
            # for the next instance's (restarted in the same pass), its count would make the
            # world wait for wakes the new one never saw (P-4.17's reconnect rule).
            agent = self.keys.agent_of(sample.key)
            if agent in gone_at and 0 < sample.arrival < gone_at[agent]:
                continue
            self._safely(self._on_lockstep, sample)
        for agent, server in self._camera.items():
            for request in server.drain():
                self._safely(self._on_camera, agent, request, request=request)
        for agent, server in self._pick.items():
            for request in server.drain():
                self._safely(self._on_pick, agent, request, request=request)
        for agent, server in self._place.items():
            for request in server.drain():
                self._safely(self._on_place, agent, request, request=request)
        for request in self._experimenter.drain():
            self._safely(self._on_experimenter, request, request=request)
        for agent, server in self._description.items():
            for request in server.drain():
                self._safely(self._on_description, agent, request, request=request)
        for request in self._map.drain():
            self._safely(self._on_map, request, request=request)

    def _safely(self, handler: Callable, *args, request: IncomingRequest | None = None) -> None:
        """Run one input handler; a bug in it is logged and answered, never fatal to the world."""
        try:
            handler(*args)
        except Exception as error:  # noqa: BLE001 - the process must survive any one input
            self.counters["internal_errors"] = self.counters.get("internal_errors", 0) + 1
            print(
                f"world: internal error in {handler.__name__}: {type(error).__name__}: {error}",
                file=sys.stderr,
                flush=True,
            )
            if request is not None:
                with contextlib.suppress(Exception):  # already answered or the requester is gone
                    self._reply(
                        request,
                        ProtocolError(
                            header=self._header(), code="internal", detail=f"{type(error).__name__}: {error}"
                        ),
                    )

    def _task_key(self, agent: str) -> str | None:
        try:
            return self.keys.task(agent)
        except ValueError:
            return None

    # ------------------------------------------------------------------ time

    def _advance_wait_s(self) -> float:
        """0 when the next tick may be taken now; else how long to wait (inf: on input)."""
        if not self._started:
            return math.inf
        if self.settings.max_sim_ns is not None and self.world.stamp_ns >= self.settings.max_sim_ns:
            return math.inf
        if self.lockstep.blocking(self.world.tick_index, self.world.stamp_ns):
            return math.inf
        if self.settings.rate is None:
            return 0.0
        now = self._wall()
        if self._wall_origin is None:
            self._wall_origin, self._sim_origin_ns = now, self.world.stamp_ns
        ahead_s = (self.world.stamp_ns + self.world.tick_ns - self._sim_origin_ns) / 1e9 / self.settings.rate
        due = self._wall_origin + ahead_s
        if now - due > 0.1:  # lagging (slow agents): keep pace from here instead of bursting
            self._wall_origin, due = now - ahead_s, now
        return max(0.0, due - now)

    def _advance(self) -> None:
        self.world.step()
        self.counters["ticks"] += 1
        self._publish_events()
        if self.world.tick_index % self._progress_every == 0:
            self._publish_progress()
        if self.world.tick_index % self._ips_every == 0:
            self._publish_ips()
            self._publish_truth()
        self._publish_clock()

    # ------------------------------------------------------------------ publishing

    def _header(self, conversation_id: str = "") -> Header:
        header = Header(sender=SENDER, conversation_id=conversation_id, seq=self._seq, stamp_ns=self.world.stamp_ns)
        self._seq += 1
        return header

    def _publish_clock(self) -> None:
        self._last_clock = Clock(
            header=self._header(self.epoch),  # the Clock's conversation is the world's epoch (P-4.16)
            tick=self.world.tick_index,
            sim_time_ns=self.world.stamp_ns,
            tick_period_ns=self.world.tick_ns,
            target_rtf=self.settings.rate,
            participants=self.lockstep.participants,
        )
        self._resend_clock()

    def _resend_clock(self) -> None:
        """The current tick's Clock again, byte for byte (for agents that joined late or lost
        it): resending takes no sequence number, so it changes no later message."""
        self._last_clock_wall = self._wall()
        if self._last_clock is not None:
            self.bus.publish(self.keys.clock(), self._last_clock)

    def _publish_ips(self) -> None:
        spec = self.world.scenario.positioning
        for agent in self.world.agent_ids:
            pose = self.world.positioning_pose(agent)
            self.bus.publish(
                self.keys.ips(agent),
                PositioningPose(
                    header=self._header(),
                    agent_id=agent,
                    pose=pose.to_wire(),
                    sigma_xy_m=spec.sigma_xy_m,
                    sigma_yaw_rad=spec.sigma_yaw_rad,
                ),
            )

    def _publish_truth(self) -> None:
        truth = self.world.truth()
        bodies = []
        for agent, robot in truth["robots"].items():
            bodies.append(
                TruthBody(
                    handle=f"robot-{agent}",
                    body_kind=robot["role"],
                    x_m=robot["x_m"],
                    y_m=robot["y_m"],
                    z_m=0.0,
                    yaw_rad=robot["yaw_rad"],
                )
            )
        for obj in truth["objects"]:
            bodies.append(
                TruthBody(
                    handle=obj["handle"],
                    body_kind="object",
                    symbol=obj["symbol"],
                    x_m=obj["x_m"],
                    y_m=obj["y_m"],
                    z_m=obj["z_m"],
                    yaw_rad=obj["yaw_rad"],
                    held_by=obj["carried_by"],
                )
            )
        joints = truth["robots"][self.world.gesturer_id]["joints_rad"]
        state = TruthState(
            header=self._header(), bodies=bodies, joint_names=list(joints), joint_positions_rad=list(joints.values())
        )
        self.bus.publish(self.keys.truth_state(), state)
        scene, transforms = self._scene_viz.update(state)
        for key, message in ((self.keys.world_scene(), scene), (self.keys.world_tf(), transforms)):
            if message is not None:
                self.bus.publish(key, message)

    def _publish_state(self, agent: str, message) -> None:
        key = self.keys.state_motion(agent) if isinstance(message, MotionState) else self.keys.state_joints(agent)
        if isinstance(message, ProtocolError):
            key = self.keys.state_motion(agent)
        payload, encoding = encode(message)
        self._own_state.setdefault(key, deque(maxlen=OWN_STATE_MEMORY)).append(payload)
        self.bus.publish_raw(key, payload, encoding)
        self.lockstep.wake(agent)

    def _count_foreign_state(self) -> None:
        """P-4.4 counts every message on ``world/A/state/**`` as a wake for A, also those
        another process publishes there (a test kit's garbage, say): A counts them, so the
        world must too, or A's reports run ahead of the world's count and stop holding the
        clock for later wakes. The world's own come back here as well, in order; they were
        counted when published and are recognized by their bytes."""
        for sample in self._state_sub.drain():
            own = self._own_state.get(sample.key)
            if own and own[0] == sample.payload:
                own.popleft()
                continue
            agent = self.keys.agent_of(sample.key)
            if agent is not None:
                self.lockstep.wake(agent)

    def _publish_events(self) -> None:
        for event in self.world.drain_events():
            state = event.state
            if isinstance(state, core.MotionState):  # event.kind "motion"
                self._publish_motion(state)
            elif state.status in ("moving", "done"):
                self._publish_joints(state)

    def _publish_progress(self) -> None:
        for agent in self.world.agent_ids:
            motion = self.world.motion_state(agent)
            if motion.status == "moving":
                self._publish_motion(motion, progress=True)
            joints = self.world.joint_state(agent)
            if joints.status == "moving":
                self._publish_joints(joints)

    def _publish_motion(self, state: core.MotionState, progress: bool = False) -> None:
        wire_status: dict[str, tuple[WireMotionStatus, str]] = {
            "moving": ("accepted", ""),
            "arrived": ("arrived", ""),
            "blocked": ("blocked", _collision_reason(state.blocked_by)),
            "preempted": ("preempted", "a new path command"),
            "stopped": ("preempted", "stopped"),
        }
        if state.status not in wire_status:  # "idle": no command yet, nothing to publish
            raise ValueError(f"motion status {state.status!r} has no MotionState on the wire")
        status, reason = wire_status[state.status]
        assert state.command_id is not None  # a command's progress
        if progress:
            status = "moving"
        remaining = max(0.0, state.planned_m - state.driven_m)
        self._publish_state(
            state.agent_id,
            MotionState(
                header=self._header(),
                command_id=int(state.command_id),
                status=status,
                progress=min(max(state.progress, 0.0), 1.0),
                distance_remaining_m=remaining,
                reason=reason,
                contact=None
                if state.contact_xy_m is None or status != "blocked"
                else Point2D(x_m=state.contact_xy_m[0], y_m=state.contact_xy_m[1]),
            ),
        )

    def _publish_joints(self, state: core.JointState) -> None:
        assert state.status in ("moving", "done") and state.command_id is not None  # the callers' guard
        self._publish_state(
            state.agent_id,
            JointState(
                header=self._header(),
                command_id=int(state.command_id),
                status=state.status,
                joint_names=list(state.positions_rad),
                positions_rad=list(state.positions_rad.values()),
            ),
        )

    # ------------------------------------------------------------------ inputs

    def _bad_input(self, error: DecodeError) -> ProtocolError:
        self.counters["bad_inputs"] += 1
        return decode_error_reply(self._header(), error)

    def _on_lockstep(self, sample) -> None:
        agent = self.keys.agent_of(sample.key)
        try:
            message = sample.decode("lockstep")
        except DecodeError:
            self.counters["bad_inputs"] += 1
            return
        if agent is None:
            return
        if isinstance(message, TickAck | IdleUntil) and message.tick > self.world.tick_index:
            # P-4.18: no participant can have taken a Clock the world has not published; kept,
            # such a report would stand as the agent's newest for good (P-4.5)
            self.counters["bad_inputs"] += 1
            if agent not in self._refused_reports:  # once per agent: a forger could flood the log
                self._refused_reports.add(agent)
                print(
                    f"world: refused a lockstep report of tick {message.tick} as {agent!r}: "
                    f"the clock is at tick {self.world.tick_index} (P-4.18)",
                    file=sys.stderr,
                    flush=True,
                )
            return
        if isinstance(message, TickAck):
            self.lockstep.report(LockstepReport(agent, message.tick, message.wake_seen))
        elif isinstance(message, IdleUntil):
            self.lockstep.report(
                LockstepReport(agent, message.tick, message.wake_seen, idle=True, until_ns=message.until_ns)
            )

    def _on_command(self, sample) -> None:
        agent = self.keys.agent_of(sample.key)
        if agent is None:
            return
        self.counters["commands"] += 1
        try:
            message = sample.decode("cmd")
        except DecodeError as error:
            if agent in self.world.agent_ids:
                self._publish_state(agent, self._bad_input(error))
            return
        try:
            if isinstance(message, FollowPath):
                self.world.command_path(
                    agent,
                    message.command_id,
                    [(p.x_m, p.y_m) for p in message.waypoints],
                    final_yaw_rad=message.final_yaw_rad,
                    linear_speed_m_s=message.linear_speed_m_s,
                    angular_speed_rad_s=message.angular_speed_rad_s,
                    reverse=message.reverse,
                    in_base_frame=message.frame == "base",
                )
            elif isinstance(message, MoveJoints):
                self.world.command_joints(
                    agent, message.command_id, dict(zip(message.joint_names, message.positions_rad)), message.duration_s
                )
        except WorldError as error:
            self.counters["rejected"] += 1
            if isinstance(error, UnknownAgentError):
                self.bus.publish(
                    self.keys.state_motion(agent),
                    ProtocolError(header=self._header(), code="unknown_agent", detail=str(error)),
                )
                return
            if isinstance(message, FollowPath):
                self._publish_state(
                    agent,
                    MotionState(
                        header=self._header(),
                        command_id=message.command_id,
                        status="rejected",
                        progress=0.0,
                        distance_remaining_m=0.0,
                        reason=_error_reason(error),
                    ),
                )
            else:
                joints = self.world.joint_positions(agent)
                self._publish_state(
                    agent,
                    JointState(
                        header=self._header(),
                        command_id=message.command_id,
                        status="rejected",
                        joint_names=list(joints),
                        positions_rad=list(joints.values()),
                        reason=_error_reason(error),
                    ),
                )
            return
        self._publish_events()

    def _reply(self, request: IncomingRequest, message) -> None:
        with request:
            request.reply(message)

    def _on_camera(self, agent: str, request: IncomingRequest) -> None:
        try:
            message = request.decode("camera")
        except DecodeError as error:
            self._reply(request, self._bad_input(error))
            return
        if message is not None and not isinstance(message, CameraRequest):
            self._reply(
                request,
                ProtocolError(
                    header=self._header(),
                    code="wrong_key",
                    detail=f"expected CameraRequest, got {type(message).__name__}",
                ),
            )
            return
        width = message.width_px if message else None
        height = message.height_px if message else None
        try:
            frame = self.world.render(agent, width, height)
        except WorldError as error:
            self._reply(request, ProtocolError(header=self._header(), code="bad_command", detail=str(error)))
            return
        self.counters["camera_frames"] += 1
        self._reply(request, self._camera_message(frame, include_depth=message.include_depth if message else True))

    def _camera_message(self, frame: core.CameraFrame, include_depth: bool) -> CameraFrame:
        stamp = Time.from_ns(frame.stamp_ns)
        frame_id = f"{frame.agent_id}/camera"
        k = frame.intrinsics.matrix
        projection = np.hstack([k, np.zeros((3, 1))])
        calibration = CameraCalibration(
            timestamp=stamp,
            frame_id=frame_id,
            width=frame.intrinsics.width_px,
            height=frame.intrinsics.height_px,
            K=k.reshape(-1).tolist(),
            P=projection.reshape(-1).tolist(),
        )
        x, y, z, w = Rotation.from_matrix(frame.cam2world[:3, :3]).as_quat()
        pose = Pose(
            position=Vector3(x=frame.cam2world[0, 3], y=frame.cam2world[1, 3], z=frame.cam2world[2, 3]),
            orientation=Quaternion(x=x, y=y, z=z, w=w),
        )
        depth = None
        camera = (
            self.world.scenario.gesturer.camera
            if frame.agent_id == self.world.gesturer_id
            else self.world.scenario.observer.camera
        )
        if include_depth and frame.depth_m is not None:
            depth = CompressedImage(timestamp=stamp, frame_id=frame_id, data=frame.depth_png_mm(), format="png")
        return CameraFrame(
            header=self._header(),
            agent_id=frame.agent_id,
            rgb=CompressedImage(timestamp=stamp, frame_id=frame_id, data=frame.rgb_png(), format="png"),
            depth=depth,
            depth_unit_m=0.001,
            min_range_m=camera.near_m,
            max_range_m=camera.far_m,
            calibration=calibration,
            cam2world=pose,
        )

    def _on_pick(self, agent: str, request: IncomingRequest) -> None:
        try:
            message = request.decode("pick")
        except DecodeError as error:
            self._reply(request, self._bad_input(error))
            return
        if not isinstance(message, PickRequest):
            self._reply(
                request, ProtocolError(header=self._header(), code="invalid", detail="expected a PickRequest payload")
            )
            return
        try:
            result = self.world.pick(agent)
        except WorldError as error:
            self._reply(
                request,
                ProtocolError(
                    header=self._header(),
                    code="bad_command",
                    detail=str(error),
                    in_reply_to_schema=PickRequest.SCHEMA_NAME,
                    in_reply_to_seq=message.header.seq,
                ),
            )
            return
        self._reply(
            request,
            PickResult(
                header=self._header(),
                command_id=message.command_id,
                success=result.success,
                body_handle=result.object_handle,
                reason=result.reason,
            ),
        )
        if result.success:
            symbol = next(o["symbol"] for o in self.world.truth()["objects"] if o["handle"] == result.object_handle)
            self.bus.publish(
                self.keys.truth_events(),
                TruthEvent(
                    header=self._header(), event="pick", agent_id=agent, body_handle=result.object_handle, symbol=symbol
                ),
            )
            self._publish_truth()

    def _on_place(self, agent: str, request: IncomingRequest) -> None:
        """P-6.10 (1.2): put the carried object down; a success goes to truth with where it landed."""
        try:
            message = request.decode("place")
        except DecodeError as error:
            self._reply(request, self._bad_input(error))
            return
        if not isinstance(message, PlaceRequest):
            self._reply(
                request, ProtocolError(header=self._header(), code="invalid", detail="expected a PlaceRequest payload")
            )
            return
        at = None if message.at is None else (message.at.x_m, message.at.y_m)
        try:
            result = self.world.place(agent, at)
        except WorldError as error:
            self._reply(
                request,
                ProtocolError(
                    header=self._header(),
                    code="bad_command",
                    detail=str(error),
                    in_reply_to_schema=PlaceRequest.SCHEMA_NAME,
                    in_reply_to_seq=message.header.seq,
                ),
            )
            return
        landed = None if result.position_m is None else Point2D(x_m=result.position_m[0], y_m=result.position_m[1])
        self._reply(
            request,
            PlaceResult(
                header=self._header(),
                command_id=message.command_id,
                success=result.success,
                body_handle=result.object_handle,
                reason=result.reason,
                at=landed,
                detail=result.detail[:500],
            ),
        )
        if result.success:
            symbol = next(o["symbol"] for o in self.world.truth()["objects"] if o["handle"] == result.object_handle)
            self.bus.publish(
                self.keys.truth_events(),
                TruthEvent(
                    header=self._header(),
                    event="place",
                    agent_id=agent,
                    body_handle=result.object_handle,
                    symbol=symbol,
                    at=landed,
                ),
            )
            self._publish_truth()

    def _on_description(self, agent: str, request: IncomingRequest) -> None:
        """P-6.7: the robot's body, answered at any time (before tick 0 too)."""
        try:
            message = request.decode("description")
        except DecodeError as error:
            self._reply(request, self._bad_input(error))
            return
        if message is not None and not isinstance(message, DescriptionRequest):
            self._reply(
                request,
                ProtocolError(
                    header=self._header(),
                    code="wrong_key",
                    detail=f"expected DescriptionRequest, got {getattr(message, 'kind', '?')}",
                ),
            )
            return
        world = self.world
        description = robot_description(self._header(), world.scenario, agent, world.gesturer_body, world.observer_body)
        if description is None:
            self._reply(request, ProtocolError(header=self._header(), code="unknown_agent", detail=agent))
            return
        self._reply(request, description)

    def _on_map(self, request: IncomingRequest) -> None:
        """P-6.8: the room's bounds and static structure, never the objects."""
        try:
            message = request.decode("map")
        except DecodeError as error:
            self._reply(request, self._bad_input(error))
            return
        if message is not None and not isinstance(message, MapRequest):
            self._reply(
                request,
                ProtocolError(
                    header=self._header(),
                    code="wrong_key",
                    detail=f"expected MapRequest, got {getattr(message, 'kind', '?')}",
                ),
            )
            return
        self._reply(request, prior_map(self._header(), self.world.scenario))

    def _on_experimenter(self, request: IncomingRequest) -> None:
        try:
            message = request.decode("experimenter")
        except DecodeError as error:
            self._reply(request, self._bad_input(error))
            return
        defaults = ShuffleTask(action="shuffle")
        try:
            if isinstance(message, MoveObjects):
                self.world.move_objects(
                    {p.symbol: (p.pose.x_m, p.pose.y_m, p.pose.yaw_rad) for p in message.placements}
                )
                event, detail = "move", ", ".join(p.symbol for p in message.placements)
            elif isinstance(message, ShuffleObjects):
                self.world.shuffle(message.seed, margin_m=defaults.margin_m, clearance_m=defaults.clearance_m)
                event, detail = "shuffle", f"seed {message.seed}"
            else:
                self._reply(
                    request,
                    ProtocolError(
                        header=self._header(), code="invalid", detail="expected MoveObjects or ShuffleObjects"
                    ),
                )
                return
        except WorldError as error:
            self._reply(request, ExperimenterResult(header=self._header(), ok=False, reason=_error_reason(error)))
            return
        placements = [
            ObjectPlacement(symbol=s, pose=self.world.object_pose(s).to_wire()) for s in self.world.object_symbols
        ]
        self._reply(request, ExperimenterResult(header=self._header(), ok=True, placements=placements))
        self.bus.publish(self.keys.truth_events(), TruthEvent(header=self._header(), event=event, detail=detail))
        self._publish_truth()


def settings_from_args(scenario: Scenario, args: argparse.Namespace) -> NodeSettings:
    rate = args.rate if args.rate is not None else scenario.rate
    lockstep = getattr(args, "lockstep", "auto") or "auto"
    participants: frozenset[str] | None = None
    enabled = True
    if lockstep == "none":
        enabled = False
    elif lockstep != "auto":
        participants = frozenset(a.strip() for a in lockstep.split(",") if a.strip())
    wait_for = frozenset(a.strip() for a in (getattr(args, "wait_for", None) or "").split(",") if a.strip())
    start = getattr(args, "start", "first-task") or "first-task"
    if start not in ("now", "first-task"):
        raise ValueError(f"--start must be 'now' or 'first-task', got {start!r}")
    for agent in (participants or frozenset()) | wait_for:
        check_agent_id(agent)  # ValueError naming the bad id
    max_sim_s = getattr(args, "max_sim_s", None)
    if max_sim_s is not None and not (math.isfinite(max_sim_s) and max_sim_s >= 0):
        raise ValueError(f"--max-sim-s must be a finite number >= 0, got {max_sim_s}")
    return NodeSettings(
        rate=None if rate == "max" else float(rate),
        participants=participants,
        lockstep_enabled=enabled,
        wait_for=wait_for,
        max_sim_ns=None if max_sim_s is None else int(max_sim_s * 1e9),
        hold_until_first_task=start == "first-task",
    )


def run_world_process(scenario: Scenario, args: argparse.Namespace) -> int:
    """`anchoring world --scenario S [--rate R|max]`: serve the world over Zenoh until stopped."""
    from protocol.bus_config import BusConfigError, bus_config_from_args
    from protocol.shutdown import stop_on_signals
    from protocol.zenoh_bus import ZenohBus

    try:
        config = bus_config_from_args(args, os.environ)
    except BusConfigError as error:
        print(error, file=sys.stderr)
        return 2
    try:
        settings = settings_from_args(scenario, args)
    except ValueError as error:
        print(f"world: {error}", file=sys.stderr)
        return 2
    stop = stop_on_signals()
    log = lambda text: print(text, file=sys.stderr, flush=True)
    try:
        bus = ZenohBus(config)
    except Exception as error:  # noqa: BLE001 - zenoh raises its own ZError; say what to check
        print(
            f"world: cannot open the bus ({config.mode}, connect {config.connect}, listen {config.listen}): {error}",
            file=sys.stderr,
        )
        return 1
    with core.World.from_scenario(scenario, args.seed) as world, bus:
        node = WorldNode(world, bus, settings)
        node.open()
        log(
            f"world: scenario {scenario.name!r}, seed {world.seed}, rate {settings.rate or 'max'}, "
            f"tick {world.tick_ns / 1e6:g} ms,"
            f" lockstep {'off' if not settings.lockstep_enabled else sorted(node.lockstep.candidates or [])}, "
            f"root {bus.keys.root!r}; ready"
        )
        try:
            node.run(stop, progress=log)
        finally:
            node.close()
        log(f"world: stopped at t = {world.stamp_s:.2f} s sim after {node.counters['ticks']} ticks; {node.counters}")
    return 0
