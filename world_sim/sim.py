"""The simulation core: one pybullet world built from a Scenario, advanced only by ``step()``.

``World`` owns a private pybullet client in DIRECT mode (no global connection, so several
worlds can live in one process) and keeps the authoritative state of every body in Python:
robot floor poses, arm joint angles, object poses, what the OA carries. pybullet is used for
rendering and collision queries only; nothing is integrated by physics, so a run is a pure
function of scenario, seed and the sequence of commands and ticks, at any real-time rate.

Simulation time is an integer number of nanoseconds and moves by one fixed tick per
``step()``. Every command is validated first and raises a :class:`~world_sim.errors.WorldError`
subclass without changing anything when it is bad.

Randomness: every noisy output draws from a generator keyed on (seed, stream, agent, time),
never from a shared stream, so the bytes of a camera frame or a positioning pose depend only on
the state and the simulation time, not on how many other queries came before.

See world_sim/README.md for the API at a glance.
"""

from __future__ import annotations

import math
import os
import zlib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import ValidationError

from world_sim import bodies
from world_sim.camera import (
    Intrinsics,
    apply_depth_sensor,
    depth_from_zbuffer,
    gl_projection_matrix,
    gl_view_matrix,
)
from world_sim.errors import (
    CollisionError,
    InvalidCommandError,
    JointLimitError,
    LayoutError,
    OutsideWorkspaceError,
    UnknownAgentError,
    UnknownObjectError,
)
from world_sim.gripper import picked_index
from world_sim.kinematics import (
    ARMS,
    GesturerBody,
    ObserverBody,
    arm_direction,
    base_to_world,
    camera_to_base,
    default_gesturer_body,
    default_observer_body,
)
from world_sim.layout import Disc, layout_problem, sample_layout
from world_sim.motion import JointTrajectory, PathPlan, Pose, plan_segments, wrap_angle
from world_sim.results import (
    CameraFrame,
    JointState,
    JointStatus,
    MotionState,
    MotionStatus,
    PickResult,
    PlaceResult,
    WorldEvent,
)
from world_sim.scenario import CameraSpec, LightingSpec, Scenario

NS_PER_S = 1_000_000_000
MAX_WAYPOINTS = 10_000

__all__ = ["CameraFrame", "JointState", "MotionState", "PickResult", "PlaceResult", "World", "WorldEvent"]


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """pybullet's C code prints to fd 1 on connect; keep stdout clean for --json output."""
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _start_pose(pose) -> Pose:
    return Pose(pose.x_m, pose.y_m, wrap_angle(pose.yaw_rad))


def _finite(*values: float) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


@dataclass
class _ObjectState:
    symbol: str
    uid: int
    size_m: tuple[float, float, float]
    footprint_radius_m: float
    pose: Pose
    carried_by: str | None = None


@dataclass
class _PathRun:
    command_id: int | str
    plan: PathPlan
    start_ns: int


@dataclass
class _JointRun:
    command_id: int | str
    trajectory: JointTrajectory
    start_ns: int


@dataclass
class _RobotState:
    agent_id: str
    role: Literal["gesturer", "observer"]
    uid: int
    footprint_radius_m: float
    pose: Pose
    camera: CameraSpec
    max_linear_speed_m_s: float
    max_angular_speed_rad_s: float
    joints_rad: dict[str, float] = field(default_factory=dict)
    joint_index: dict[str, int] = field(default_factory=dict)
    path: _PathRun | None = None
    motion: MotionState | None = None
    joint_run: _JointRun | None = None
    joint_command_id: int | str | None = None
    joint_status: JointStatus = "idle"
    joint_progress: float = 0.0
    carrying: str | None = None


class World:
    """A scenario's world. Build with :meth:`from_scenario`; close (or use ``with``) when done."""

    def __init__(self, scenario: Scenario, seed: int | None = None) -> None:
        import pybullet
        from pybullet_utils.bullet_client import BulletClient

        self.scenario = scenario
        self.seed = scenario.seed if seed is None else int(seed)
        self.tick_ns = max(1, round(NS_PER_S / scenario.tick_hz))
        self.tick_index = 0
        self.lighting = scenario.lighting
        with _quiet_stdout():
            self._client = BulletClient(connection_mode=pybullet.DIRECT)
        self._p = pybullet
        self._events: list[WorldEvent] = []
        ws = scenario.workspace
        self._floor_uid = bodies.build_floor(
            self._client, (ws.x_min_m, ws.x_max_m), (ws.y_min_m, ws.y_max_m), scenario.floor_rgba
        )
        self._structure_uids = [bodies.build_structure(self._client, spec) for spec in scenario.structures]
        self._structures = tuple(spec.footprint() for spec in scenario.structures)
        self._objects: dict[str, _ObjectState] = {}
        for spec in scenario.objects:
            uid, actual = bodies.build_object(self._client, spec)
            footprint = 0.5 * math.hypot(actual[0], actual[1])
            state = _ObjectState(spec.symbol, uid, actual, max(footprint, 1e-3), _start_pose(spec.pose))
            self._objects[spec.symbol] = state
            self._place_object(state)
        self.gesturer_body: GesturerBody = default_gesturer_body(math.radians(scenario.gesturer.camera.pitch_deg))
        self.observer_body: ObserverBody = default_observer_body(math.radians(scenario.observer.camera.pitch_deg))
        ga_uid, joint_index = bodies.build_gesturer(self._client, self.gesturer_body)
        oa_uid = bodies.build_observer(self._client, self.observer_body)
        g, o = scenario.gesturer, scenario.observer
        self._robots: dict[str, _RobotState] = {
            g.agent_id: _RobotState(
                g.agent_id,
                "gesturer",
                ga_uid,
                g.footprint_radius_m,
                _start_pose(g.start),
                g.camera,
                g.max_linear_speed_m_s,
                g.max_angular_speed_rad_s,
                joint_index=joint_index,
            ),
            o.agent_id: _RobotState(
                o.agent_id,
                "observer",
                oa_uid,
                o.footprint_radius_m,
                _start_pose(o.start),
                o.camera,
                o.max_linear_speed_m_s,
                o.max_angular_speed_rad_s,
            ),
        }
        ga = self._robots[g.agent_id]
        for side in ARMS:
            arm = self.gesturer_body.arm(side)
            for joint, rest in zip(arm.joints, arm.rest_joints_rad):
                ga.joints_rad[joint.name] = rest
        for robot in self._robots.values():
            self._place_robot(robot)
        self._handles = {state.symbol: f"body-{state.uid}" for state in self._objects.values()}

    @classmethod
    def from_scenario(cls, scenario: Scenario, seed: int | None = None) -> World:
        """A world in the scenario's start state; ``seed`` overrides the scenario's seed."""
        return cls(scenario, seed)

    def close(self) -> None:
        if self._client is not None:
            self._client.disconnect()
            self._client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ time

    @property
    def stamp_ns(self) -> int:
        """Current simulation time in nanoseconds since the start."""
        return self.tick_index * self.tick_ns

    @property
    def stamp_s(self) -> float:
        return self.stamp_ns / NS_PER_S

    def step(self, ticks: int = 1) -> int:
        """Advance simulation time by ``ticks`` fixed ticks; motions and joints progress."""
        if not isinstance(ticks, int) or ticks < 0:
            raise InvalidCommandError(f"ticks must be a non-negative integer, got {ticks!r}")
        for _ in range(ticks):
            self.tick_index += 1
            for robot in self._robots.values():
                self._advance_joints(robot)
                self._advance_path(robot)
        return self.stamp_ns

    def drain_events(self) -> list[WorldEvent]:
        """Motion and joint state changes (moving, arrived, blocked, preempted, done...) since the last call."""
        events, self._events = self._events, []
        return events

    # ------------------------------------------------------------------ agents

    @property
    def agent_ids(self) -> tuple[str, ...]:
        return tuple(self._robots)

    @property
    def gesturer_id(self) -> str:
        return self.scenario.gesturer.agent_id

    @property
    def observer_id(self) -> str:
        return self.scenario.observer.agent_id

    def _robot(self, agent_id: str) -> _RobotState:
        try:
            return self._robots[agent_id]
        except (KeyError, TypeError):
            raise UnknownAgentError(f"unknown agent {agent_id!r}; agents are {list(self._robots)}") from None

    def role(self, agent_id: str) -> str:
        return self._robot(agent_id).role

    def robot_pose(self, agent_id: str) -> Pose:
        """Exact floor pose of a robot (ground truth)."""
        return self._robot(agent_id).pose

    def positioning_pose(self, agent_id: str) -> Pose:
        """The indoor positioning system's noisy reading of a robot's pose at the current time.

        Gaussian noise of the scenario's ``positioning`` sigmas, seeded by (seed, agent, tick):
        the same reading however often it is asked for within one tick.
        """
        robot = self._robot(agent_id)
        spec = self.scenario.positioning
        rng = self._rng("ips", agent_id, self.tick_index)
        dx, dy, dyaw = rng.standard_normal(3) * (spec.sigma_xy_m, spec.sigma_xy_m, spec.sigma_yaw_rad)
        return Pose(
            robot.pose.x_m + float(dx), robot.pose.y_m + float(dy), wrap_angle(robot.pose.yaw_rad + float(dyaw))
        )

    def set_robot_pose(self, agent_id: str, x_m: float, y_m: float, yaw_rad: float, *, check: bool = True) -> None:
        """Teleport a robot (cancels its path). With ``check``, refuse poses outside the
        workspace or in collision (:class:`OutsideWorkspaceError`, :class:`CollisionError`)."""
        robot = self._robot(agent_id)
        if not _finite(x_m, y_m, yaw_rad):
            raise InvalidCommandError(f"pose of {agent_id!r} must be finite, got ({x_m}, {y_m}, {yaw_rad})")
        new_pose = Pose(float(x_m), float(y_m), wrap_angle(float(yaw_rad)))
        if check:
            self._check_in_workspace(agent_id, new_pose.x_m, new_pose.y_m, robot.footprint_radius_m, "pose")
            old = robot.pose
            robot.pose = new_pose
            self._place_robot(robot)
            hit = self._collision(robot)
            if hit is not None:
                robot.pose = old
                self._place_robot(robot)
                raise CollisionError(f"pose ({x_m:.3f}, {y_m:.3f}) of {agent_id!r} collides with an {hit}")
        robot.pose = new_pose
        robot.path = None
        self._place_robot(robot)

    # ------------------------------------------------------------------ arms

    def joint_names(self, agent_id: str) -> tuple[str, ...]:
        robot = self._robot(agent_id)
        return self.gesturer_body.joint_names if robot.role == "gesturer" else ()

    def joint_positions(self, agent_id: str) -> dict[str, float]:
        return dict(self._robot(agent_id).joints_rad)

    def _check_joint_targets(self, robot: _RobotState, targets_rad: Mapping[str, float]) -> None:
        if not targets_rad:
            raise InvalidCommandError("no joint targets given")
        for name, value in targets_rad.items():
            if name not in robot.joints_rad:
                raise JointLimitError(
                    f"agent {robot.agent_id!r} has no joint {name!r}; joints are {list(robot.joints_rad)}"
                )
            if not _finite(value):
                raise InvalidCommandError(f"joint {name!r}: target must be finite, got {value!r}")
            spec = self.gesturer_body.joint(name)
            if not spec.within(value):
                raise JointLimitError(
                    f"joint {name!r}: target {value:.4f} rad outside [{spec.lower_rad:.4f}, {spec.upper_rad:.4f}]"
                )

    def set_arm_joints(self, agent_id: str, targets_rad: Mapping[str, float]) -> None:
        """Set joint angles at once (for experiments and rendering; cancels a joint command)."""
        robot = self._robot(agent_id)
        self._check_joint_targets(robot, targets_rad)
        robot.joints_rad.update({k: float(v) for k, v in targets_rad.items()})
        robot.joint_run = None
        self._place_robot(robot)

    def command_joints(
        self, agent_id: str, command_id: int | str, targets_rad: Mapping[str, float], duration_s: float
    ) -> float:
        """Move joints linearly to ``targets_rad`` over ``duration_s`` of simulation time.

        Refuses targets beyond position limits and durations that would exceed a joint's
        maximum speed (:class:`JointLimitError`). Pre-empts a running joint command. Returns
        the duration.
        """
        robot = self._robot(agent_id)
        self._check_joint_targets(robot, targets_rad)
        if not _finite(duration_s) or duration_s < 0.0:
            raise InvalidCommandError(f"duration_s must be finite and >= 0, got {duration_s!r}")
        names = tuple(targets_rad)
        start = np.array([robot.joints_rad[n] for n in names])
        target = np.array([float(targets_rad[n]) for n in names])
        trajectory = JointTrajectory(names, start, target, float(duration_s))
        speeds = trajectory.speeds_rad_s()
        for name, speed in zip(names, speeds):
            limit = self.gesturer_body.joint(name).max_speed_rad_s
            if speed > limit + 1e-9:
                raise JointLimitError(
                    f"joint {name!r}: needs {speed:.3f} rad/s over {duration_s} s, limit {limit} rad/s"
                )
        if robot.joint_run is not None:
            self._emit_joints(robot, "preempted")
        robot.joint_run = _JointRun(command_id, trajectory, self.stamp_ns)
        robot.joint_command_id = command_id
        robot.joint_progress = 0.0
        self._emit_joints(robot, "moving")
        if duration_s == 0.0:
            self._advance_joints(robot)
        return float(duration_s)

    def joint_state(self, agent_id: str) -> JointState:
        robot = self._robot(agent_id)
        return JointState(
            agent_id, robot.joint_command_id, robot.joint_status, dict(robot.joints_rad), robot.joint_progress
        )

    def shoulder_world(self, arm: str) -> np.ndarray:
        """World position (3,) of the GA's shoulder joint centre of ``arm``."""
        robot = self._robots[self.gesturer_id]
        base = base_to_world(*robot.pose.as_tuple())
        return base[:3, :3] @ np.asarray(self.gesturer_body.arm(arm).shoulder_xyz_m) + base[:3, 3]

    def arm_direction_world(self, arm: str) -> np.ndarray:
        """World unit vector (3,) along the GA's ``arm`` from shoulder to fingertip."""
        robot = self._robots[self.gesturer_id]
        spec = self.gesturer_body.arm(arm)
        yaw, pitch = (robot.joints_rad[j.name] for j in spec.joints)
        return base_to_world(*robot.pose.as_tuple())[:3, :3] @ arm_direction(yaw, pitch)

    def fingertip_world(self, arm: str) -> np.ndarray:
        return self.shoulder_world(arm) + self.gesturer_body.arm(arm).length_m * self.arm_direction_world(arm)

    # ------------------------------------------------------------------ paths

    def command_path(
        self,
        agent_id: str,
        command_id: int | str,
        waypoints_xy_m: list[tuple[float, float]],
        *,
        final_yaw_rad: float | None = None,
        linear_speed_m_s: float,
        angular_speed_rad_s: float,
        reverse: bool = False,
        in_base_frame: bool = False,
    ) -> float:
        """Follow waypoints: turn in place towards each, drive straight to it; then turn to
        ``final_yaw_rad`` if given. ``reverse``: turn the rear towards each and back to it.
        ``in_base_frame``: the waypoints (x forward, y left) and ``final_yaw_rad`` are relative
        to the robot's exact pose now (protocol 1.3, P-6.2: a base's odometry), not the world's.
        Pre-empts a running path. Returns the planned duration (s).

        Refused (nothing changes): NaN or infinite numbers, non-positive speeds or speeds
        above the robot's maximum, more than 10 000 waypoints, waypoints that would put the
        robot's footprint outside the workspace.
        """
        robot = self._robot(agent_id)
        points = [tuple(map(float, point)) for point in waypoints_xy_m]
        if any(len(p) != 2 for p in points):
            raise InvalidCommandError("each waypoint is (x_m, y_m)")
        if len(points) > MAX_WAYPOINTS:
            raise InvalidCommandError(f"at most {MAX_WAYPOINTS} waypoints, got {len(points)}")
        if not _finite(linear_speed_m_s, angular_speed_rad_s) or not _finite(*(c for p in points for c in p)):
            raise InvalidCommandError("waypoints and speeds must be finite numbers")
        if final_yaw_rad is not None and not _finite(final_yaw_rad):
            raise InvalidCommandError(f"final_yaw_rad must be finite, got {final_yaw_rad!r}")
        if not 0.0 < linear_speed_m_s <= robot.max_linear_speed_m_s:
            raise InvalidCommandError(
                f"linear_speed_m_s must be in (0, {robot.max_linear_speed_m_s}], got {linear_speed_m_s}"
            )
        if not 0.0 < angular_speed_rad_s <= robot.max_angular_speed_rad_s:
            raise InvalidCommandError(
                f"angular_speed_rad_s must be in (0, {robot.max_angular_speed_rad_s}], got {angular_speed_rad_s}"
            )
        if in_base_frame:
            here = robot.pose
            c, s = math.cos(here.yaw_rad), math.sin(here.yaw_rad)
            points = [(here.x_m + c * p[0] - s * p[1], here.y_m + s * p[0] + c * p[1]) for p in points]
            if final_yaw_rad is not None:
                final_yaw_rad = wrap_angle(here.yaw_rad + float(final_yaw_rad))
        for i, (x_m, y_m) in enumerate(points):
            self._check_in_workspace(agent_id, x_m, y_m, robot.footprint_radius_m, f"waypoints[{i}]")
        xy_m = [(p[0], p[1]) for p in points]  # each a pair: checked above
        segments = plan_segments(
            robot.pose, xy_m, final_yaw_rad, float(linear_speed_m_s), float(angular_speed_rad_s), reverse
        )
        if robot.path is not None:
            self._emit_motion(robot, "preempted")
        plan = PathPlan(tuple(segments), robot.pose)
        robot.path = _PathRun(command_id, plan, self.stamp_ns)
        self._emit_motion(robot, "moving")
        if plan.duration_s == 0.0:
            self._advance_path(robot)
        return plan.duration_s

    def stop(self, agent_id: str) -> None:
        """Stop the running path where the robot is (status ``stopped``)."""
        robot = self._robot(agent_id)
        if robot.path is not None:
            self._emit_motion(robot, "stopped")
            robot.path = None

    def motion_state(self, agent_id: str) -> MotionState:
        robot = self._robot(agent_id)
        if robot.path is not None:
            return self._motion_snapshot(robot, "moving")
        if robot.motion is not None:
            return robot.motion
        return MotionState(agent_id, None, "idle", 0.0, 0.0, 0.0, None)

    # ------------------------------------------------------------------ pick

    def pick(self, agent_id: str) -> PickResult:
        """The OA picks the object in front of it: centre within the reach band and the
        half-angle of its heading, nearest first (gripper.picked_index). The object rides on
        the OA's tray."""
        robot = self._robot(agent_id)
        if robot.role != "observer":
            raise InvalidCommandError(f"agent {agent_id!r} cannot pick (only the observer has a gripper)")
        if robot.carrying is not None:
            return PickResult(agent_id, False, None, "already_carrying")
        spec = self.scenario.observer
        free = [obj for obj in self._objects.values() if obj.carried_by is None]
        index = picked_index(
            robot.pose.as_tuple(),
            [(obj.pose.x_m, obj.pose.y_m) for obj in free],
            (spec.pick_reach_min_m, spec.pick_reach_max_m),
            math.radians(spec.pick_half_angle_deg),
        )
        if index is None:
            return PickResult(agent_id, False, None, "nothing_in_reach")
        obj = free[index]
        position = (obj.pose.x_m, obj.pose.y_m, obj.size_m[2] / 2.0)
        obj.carried_by = agent_id
        robot.carrying = obj.symbol
        self._place_object(obj)
        return PickResult(agent_id, True, self._handles[obj.symbol], "picked", position)

    def place(self, agent_id: str, at_xy_m: tuple[float, float] | None = None) -> PlaceResult:
        """The OA puts the object it carries down on the floor (P-6.10): its centre at
        ``at_xy_m`` (world, metres), or in front at the middle of the reach band when None.
        The point must be reachable as a pick is (reach band, half-angle of the heading) and
        free: inside the workspace, the object touching no robot, object or structure there
        (pybullet's geometry). Refused with a reason otherwise, and nothing moves."""
        robot = self._robot(agent_id)
        if robot.role != "observer":
            raise InvalidCommandError(f"agent {agent_id!r} cannot place (only the observer has a gripper)")
        if robot.carrying is None:
            return PlaceResult(agent_id, False, None, "not_carrying", detail="the gripper is empty")
        spec = self.scenario.observer
        if at_xy_m is None:
            ahead_m = (spec.pick_reach_min_m + spec.pick_reach_max_m) / 2.0
            at_xy_m = (
                robot.pose.x_m + ahead_m * math.cos(robot.pose.yaw_rad),
                robot.pose.y_m + ahead_m * math.sin(robot.pose.yaw_rad),
            )
        x_m, y_m = float(at_xy_m[0]), float(at_xy_m[1])
        if not _finite(x_m, y_m):
            raise InvalidCommandError(f"place point must be finite, got {at_xy_m!r}")
        obj = self._objects[robot.carrying]
        handle = self._handles[obj.symbol]
        dx, dy = x_m - robot.pose.x_m, y_m - robot.pose.y_m
        distance = math.hypot(dx, dy)
        bearing = abs(wrap_angle(math.atan2(dy, dx) - robot.pose.yaw_rad))
        if not (spec.pick_reach_min_m <= distance <= spec.pick_reach_max_m) or bearing > math.radians(
            spec.pick_half_angle_deg
        ):
            detail = (
                f"({x_m:.2f}, {y_m:.2f}) is {distance:.2f} m and {math.degrees(bearing):.0f} deg off the heading; "
                f"reach {spec.pick_reach_min_m}..{spec.pick_reach_max_m} m within {spec.pick_half_angle_deg} deg"
            )
            return PlaceResult(agent_id, False, handle, "out_of_reach", detail=detail)
        if not self.scenario.workspace.contains_disc(x_m, y_m, obj.footprint_radius_m):
            return PlaceResult(agent_id, False, handle, "outside_workspace", detail=f"({x_m:.2f}, {y_m:.2f})")
        carried_pose = obj.pose
        obj.carried_by = None
        obj.pose = Pose(x_m, y_m, robot.pose.yaw_rad)
        self._place_object(obj)
        hit = next(
            (
                kind
                for kind, uid in [*self._obstacles(robot), ("robot", robot.uid)]
                if uid != obj.uid and self._touching(obj.uid, uid)
            ),
            None,
        )
        if hit is not None:
            obj.carried_by, obj.pose = agent_id, carried_pose
            self._place_object(obj)
            return PlaceResult(agent_id, False, handle, "occupied", detail=f"the object would touch a {hit} there")
        robot.carrying = None
        return PlaceResult(agent_id, True, handle, "placed", (x_m, y_m))

    # ------------------------------------------------------------------ objects (experimenter)

    @property
    def object_symbols(self) -> tuple[str, ...]:
        return tuple(self._objects)

    def _object(self, symbol: str) -> _ObjectState:
        try:
            return self._objects[symbol]
        except (KeyError, TypeError):
            raise UnknownObjectError(f"unknown object {symbol!r}; objects are {list(self._objects)}") from None

    def object_pose(self, symbol: str) -> Pose:
        return self._object(symbol).pose

    def object_handle(self, symbol: str) -> str:
        return self._handles[self._object(symbol).symbol]

    def object_uid(self, symbol: str) -> int:
        """pybullet body id of an object (to read segmentation masks)."""
        return self._object(symbol).uid

    def object_size_m(self, symbol: str) -> tuple[float, float, float]:
        """Actual bounding box (x, y, z) of an object before yaw, metres."""
        return self._object(symbol).size_m

    def move_objects(self, poses: Mapping[str, tuple[float, float, float]], *, clearance_m: float = 0.0) -> None:
        """Place objects at (x_m, y_m, yaw_rad) poses, releasing any that are carried.

        Each moved object must land inside the workspace, ``clearance_m`` clear of the other
        objects on the floor and of both robots; otherwise :class:`LayoutError` and nothing
        moves. (Objects placed with ``check=False`` elsewhere are not re-judged.)
        """
        new = {}
        for symbol, pose in poses.items():
            obj = self._object(symbol)
            if len(pose) != 3 or not _finite(*pose):
                raise InvalidCommandError(f"pose of {symbol!r} must be finite (x_m, y_m, yaw_rad), got {pose!r}")
            new[obj.symbol] = Pose(float(pose[0]), float(pose[1]), wrap_angle(float(pose[2])))
        layout = {s: new.get(s, o.pose) for s, o in self._objects.items() if s in new or o.carried_by is None}
        problem = self._layout_problem(layout, clearance_m, only=set(new))
        if problem:
            raise LayoutError(problem)
        for symbol, pose in new.items():
            self._release(symbol)
            self._objects[symbol].pose = pose
            self._place_object(self._objects[symbol])

    def set_object_pose(self, symbol: str, x_m: float, y_m: float, yaw_rad: float = 0.0, *, check: bool = True) -> None:
        """Place one object. ``check=False`` skips layout checks (e.g. park it out of view for
        training renders: any pose, even under the floor)."""
        if check:
            self.move_objects({symbol: (x_m, y_m, yaw_rad)})
            return
        obj = self._object(symbol)
        if not _finite(x_m, y_m, yaw_rad):
            raise InvalidCommandError("pose must be finite")
        self._release(obj.symbol)
        obj.pose = Pose(float(x_m), float(y_m), wrap_angle(float(yaw_rad)))
        self._place_object(obj)

    def shuffle(
        self, seed_offset: int = 1, *, margin_m: float = 0.3, clearance_m: float = 0.1, attempts: int = 200
    ) -> dict[str, Pose]:
        """Seeded new layout of every object (carried ones are released): uniform positions and
        headings inside the current layout's bounding box grown by ``margin_m``, clipped to the
        workspace, objects ``clearance_m`` apart and clear of both robots. Raises LayoutError
        (nothing moves) if no valid layout is found."""
        xs = [o.pose.x_m for o in self._objects.values()]
        ys = [o.pose.y_m for o in self._objects.values()]
        region = (min(xs) - margin_m, max(xs) + margin_m, min(ys) - margin_m, max(ys) + margin_m)
        radii = {s: o.footprint_radius_m for s, o in self._objects.items()}
        layout = sample_layout(
            self._rng("shuffle", seed_offset),
            self.scenario.workspace,
            radii,
            region,
            self._robot_discs(),
            clearance_m,
            attempts,
            structures=self._structures,
        )
        if layout is None:
            raise LayoutError(f"no valid layout found in {attempts} attempts (region too small for the objects?)")
        self.move_objects({s: p.as_tuple() for s, p in layout.items()}, clearance_m=clearance_m)
        return layout

    def _robot_discs(self) -> list[Disc]:
        return [Disc(r.agent_id, r.pose.x_m, r.pose.y_m, r.footprint_radius_m) for r in self._robots.values()]

    def _layout_problem(
        self, layout: Mapping[str, Pose], clearance_m: float, *, only: set[str] | None = None
    ) -> str | None:
        """Why a layout of (some of) this world's objects is invalid, or None; ``only``: check
        just those objects (the ones being moved) against the rest."""
        radii = {s: self._objects[s].footprint_radius_m for s in layout}
        return layout_problem(
            self.scenario.workspace, radii, layout, self._robot_discs(), clearance_m, only, self._structures
        )

    def _release(self, symbol: str) -> None:
        obj = self._objects[symbol]
        if obj.carried_by is not None:
            self._robots[obj.carried_by].carrying = None
            obj.carried_by = None

    # ------------------------------------------------------------------ rendering

    def set_lighting(self, lighting: LightingSpec | None = None, **changes: Any) -> None:
        """Replace the light (a LightingSpec) or change some of its fields, e.g.
        ``set_lighting(direction=(1, 0, 1), ambient=0.4)``. Validated like a scenario field."""
        base = lighting or self.lighting
        try:
            self.lighting = LightingSpec.model_validate({**base.model_dump(), **changes})
        except ValidationError as error:  # report as a bad command
            raise InvalidCommandError(f"lighting: {error}") from None

    def camera_intrinsics(self, agent_id: str, width_px: int | None = None, height_px: int | None = None) -> Intrinsics:
        camera = self._robot(agent_id).camera
        return Intrinsics.from_hfov(width_px or camera.width_px, height_px or camera.height_px, camera.hfov_deg)

    def camera_pose(self, agent_id: str) -> np.ndarray:
        """cam2world (4x4) of the agent's camera (OpenCV optical frame) at its current pose."""
        robot = self._robot(agent_id)
        mount = self.gesturer_body.camera if robot.role == "gesturer" else self.observer_body.camera
        return base_to_world(*robot.pose.as_tuple()) @ camera_to_base(mount)

    def has_depth(self, agent_id: str) -> bool:
        return self._robot(agent_id).role == "observer"

    def render(
        self,
        agent_id: str,
        width_px: int | None = None,
        height_px: int | None = None,
        *,
        noise: bool = True,
        segmentation: bool = False,
    ) -> CameraFrame:
        """Render the agent's camera now: RGB for the GA; RGB and Kinect-like depth for the OA.

        Size defaults to the scenario's camera (320 x 240). Depth noise (if the camera has it
        and ``noise``) is seeded by (seed, agent, time, size), so the same state renders the
        same bytes.
        """
        robot = self._robot(agent_id)
        camera = robot.camera
        width_px, height_px = width_px or camera.width_px, height_px or camera.height_px
        if not (
            isinstance(width_px, int)
            and isinstance(height_px, int)
            and 16 <= width_px <= 4096
            and 16 <= height_px <= 4096
        ):
            raise InvalidCommandError(f"image size must be integers in [16, 4096], got {width_px} x {height_px}")
        intrinsics = Intrinsics.from_hfov(width_px, height_px, camera.hfov_deg)
        cam2world = self.camera_pose(agent_id)
        rgb, depth, seg = self._render(cam2world, intrinsics, segmentation)
        depth_out = None
        if robot.role == "observer":
            rng = (
                self._rng("depth", agent_id, self.stamp_ns, width_px, height_px)
                if (noise and camera.depth_noise)
                else None
            )
            depth_out = apply_depth_sensor(depth, camera.near_m, camera.far_m, rng)
        return CameraFrame(agent_id, self.stamp_ns, rgb, depth_out, intrinsics, cam2world, seg)

    def render_view(self, cam2world: np.ndarray, intrinsics: Intrinsics, *, segmentation: bool = False) -> CameraFrame:
        """Render from any camera pose (exact depth, no range limits): for overviews and
        for offline tools such as detector training. Not an agent's sensor."""
        cam2world = np.asarray(cam2world, dtype=np.float64)
        if cam2world.shape != (4, 4) or not np.all(np.isfinite(cam2world)):
            raise InvalidCommandError("cam2world must be a finite 4x4 matrix")
        rgb, depth, seg = self._render(cam2world, intrinsics, segmentation)
        return CameraFrame("view", self.stamp_ns, rgb, depth, intrinsics, cam2world, seg)

    def _render(
        self, cam2world: np.ndarray, intrinsics: Intrinsics, segmentation: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        light = self.lighting
        flags = 0 if segmentation else self._p.ER_NO_SEGMENTATION_MASK
        assert self._client is not None, "the world is closed"
        _, _, rgba, zbuffer, seg = self._client.getCameraImage(
            intrinsics.width_px,
            intrinsics.height_px,
            viewMatrix=gl_view_matrix(cam2world),
            projectionMatrix=gl_projection_matrix(intrinsics),
            lightDirection=list(light.direction),
            lightColor=list(light.color_rgb),
            lightAmbientCoeff=light.ambient,
            lightDiffuseCoeff=light.diffuse,
            lightSpecularCoeff=light.specular,
            shadow=1 if light.shadows else 0,
            renderer=self._p.ER_TINY_RENDERER,
            flags=flags,
        )
        h, w = intrinsics.height_px, intrinsics.width_px
        rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3])
        depth = depth_from_zbuffer(np.asarray(zbuffer, dtype=np.float32).reshape(h, w))
        mask = None
        if segmentation:
            raw = np.asarray(seg, dtype=np.int64).reshape(h, w)
            mask = np.where(raw < 0, -1, raw & ((1 << 24) - 1)).astype(np.int32)
        return rgb, depth, mask

    # ------------------------------------------------------------------ truth

    def truth(self) -> dict[str, Any]:
        """Exact poses and identities of every body now (JSON-ready; for recorder and tests)."""
        robots = {}
        for robot in self._robots.values():
            robots[robot.agent_id] = {
                "role": robot.role,
                "x_m": robot.pose.x_m,
                "y_m": robot.pose.y_m,
                "yaw_rad": robot.pose.yaw_rad,
                "joints_rad": dict(robot.joints_rad),
                "carrying": robot.carrying,
                "motion": self.motion_state(robot.agent_id).status,
            }
        objects = []
        for obj in self._objects.values():
            x, y, z, yaw = self._object_world_pose(obj)
            objects.append(
                {
                    "symbol": obj.symbol,
                    "handle": self._handles[obj.symbol],
                    "x_m": x,
                    "y_m": y,
                    "z_m": z,
                    "yaw_rad": yaw,
                    "size_m": list(obj.size_m),
                    "carried_by": obj.carried_by,
                }
            )
        return {
            "stamp_ns": self.stamp_ns,
            "tick": self.tick_index,
            "seed": self.seed,
            "robots": robots,
            "objects": objects,
        }

    def object_centroid_world(self, symbol: str) -> np.ndarray:
        """World position (3,) of an object's bounding-box centre (ground truth)."""
        x, y, z, _ = self._object_world_pose(self._object(symbol))
        return np.array([x, y, z])

    @property
    def floor_uid(self) -> int:
        """pybullet body id of the floor (to read segmentation masks)."""
        return self._floor_uid

    def robot_uid(self, agent_id: str) -> int:
        """pybullet body id of a robot (to read segmentation masks)."""
        return self._robot(agent_id).uid

    def body_kind(self, uid: int) -> tuple[str, str] | None:
        """(kind, name) of a pybullet body id: ("object", symbol), ("robot", agent_id),
        ("floor", "floor"), or None (reading segmentation masks offline)."""
        if uid == self._floor_uid:
            return ("floor", "floor")
        for obj in self._objects.values():
            if obj.uid == uid:
                return ("object", obj.symbol)
        for robot in self._robots.values():
            if robot.uid == uid:
                return ("robot", robot.agent_id)
        return None

    # ------------------------------------------------------------------ internals

    def _rng(self, stream: str, *keys: Any) -> np.random.Generator:
        """A generator keyed on the seed, a stream name and integer or string keys."""
        words = [self.seed % (1 << 63), zlib.crc32(stream.encode())]
        for key in keys:
            words.append(zlib.crc32(key.encode()) if isinstance(key, str) else int(key) % (1 << 63))
        return np.random.default_rng(np.random.SeedSequence(words))

    def _check_in_workspace(self, agent_id: str, x_m: float, y_m: float, radius_m: float, what: str) -> None:
        if not self.scenario.workspace.contains_disc(x_m, y_m, radius_m):
            ws = self.scenario.workspace
            raise OutsideWorkspaceError(
                f"{what}: ({x_m:.3f}, {y_m:.3f}) puts {agent_id!r} (radius {radius_m} m) outside the workspace "
                f"x [{ws.x_min_m}, {ws.x_max_m}], y [{ws.y_min_m}, {ws.y_max_m}]"
            )

    def _object_world_pose(self, obj: _ObjectState) -> tuple[float, float, float, float]:
        if obj.carried_by is None:
            return obj.pose.x_m, obj.pose.y_m, obj.size_m[2] / 2.0, obj.pose.yaw_rad
        carrier = self._robots[obj.carried_by]
        tray = np.array([*self.observer_body.tray_xyz_m, 1.0])
        tray[2] = self.observer_body.top_z_m + 0.01
        x, y, z = (base_to_world(*carrier.pose.as_tuple()) @ tray)[:3]
        return float(x), float(y), float(z + obj.size_m[2] / 2.0), carrier.pose.yaw_rad

    def _place_object(self, obj: _ObjectState) -> None:
        x, y, z, yaw = self._object_world_pose(obj)
        assert self._client is not None, "the world is closed"
        self._client.resetBasePositionAndOrientation(
            obj.uid, (x, y, z - obj.size_m[2] / 2.0), self._client.getQuaternionFromEuler((0.0, 0.0, yaw))
        )

    def _place_robot(self, robot: _RobotState) -> None:
        pose = robot.pose
        assert self._client is not None, "the world is closed"
        self._client.resetBasePositionAndOrientation(
            robot.uid, (pose.x_m, pose.y_m, 0.0), self._client.getQuaternionFromEuler((0.0, 0.0, pose.yaw_rad))
        )
        for name, index in robot.joint_index.items():
            self._client.resetJointState(robot.uid, index, robot.joints_rad[name])
        if robot.carrying is not None:
            self._place_object(self._objects[robot.carrying])

    def _obstacles(self, robot: _RobotState) -> list[tuple[Literal["object", "robot", "structure"], int]]:
        """(kind, body uid) of everything the robot can run into: objects not carried, other
        robots, the room's static structure."""
        found: list[tuple[Literal["object", "robot", "structure"], int]] = [
            ("object", o.uid) for o in self._objects.values() if o.carried_by is None
        ]
        found.extend(("structure", uid) for uid in self._structure_uids)
        return found + [("robot", r.uid) for r in self._robots.values() if r is not robot]

    def _collision(self, robot: _RobotState) -> Literal["object", "robot", "structure"] | None:
        """What the robot's geometry at its current placement penetrates, if anything."""
        return next((kind for kind, uid in self._obstacles(robot) if self._touching(robot.uid, uid)), None)

    def _touching(self, uid_a: int, uid_b: int) -> bool:
        assert self._client is not None, "the world is closed"
        return any(point[8] < 0.0 for point in self._client.getClosestPoints(uid_a, uid_b, 0.0))

    def _contact_xy(self, robot: _RobotState) -> tuple[float, float] | None:
        """Where the robot's geometry penetrates something (the deepest point on the robot), m."""
        assert self._client is not None, "the world is closed"
        client = self._client
        points = [
            p for _, uid in self._obstacles(robot) for p in client.getClosestPoints(robot.uid, uid, 0.0) if p[8] < 0.0
        ]
        if not points:
            return None
        deepest = min(points, key=lambda p: p[8])
        return (float(deepest[5][0]), float(deepest[5][1]))

    def _motion_snapshot(self, robot: _RobotState, status: MotionStatus, blocked_by=None, contact=None) -> MotionState:
        run = robot.path
        assert run is not None
        elapsed_s = (self.stamp_ns - run.start_ns) / NS_PER_S
        duration = run.plan.duration_s
        progress = 1.0 if duration == 0.0 else min(elapsed_s / duration, 1.0)
        return MotionState(
            robot.agent_id,
            run.command_id,
            status,
            progress,
            run.plan.driven_m(elapsed_s),
            max(duration - elapsed_s, 0.0),
            run.plan.goal,
            blocked_by,
            run.plan.length_m,
            contact,
        )

    def _emit_motion(self, robot: _RobotState, status: MotionStatus, blocked_by=None, contact=None) -> None:
        state = self._motion_snapshot(robot, status, blocked_by, contact)
        robot.motion = state
        self._events.append(WorldEvent(self.stamp_ns, "motion", state))

    def _emit_joints(self, robot: _RobotState, status: JointStatus) -> None:
        robot.joint_status = status
        self._events.append(WorldEvent(self.stamp_ns, "joints", self.joint_state(robot.agent_id)))

    def _advance_path(self, robot: _RobotState) -> None:
        run = robot.path
        if run is None:
            return
        elapsed_s = (self.stamp_ns - run.start_ns) / NS_PER_S
        old = robot.pose
        robot.pose = run.plan.pose_at(elapsed_s)
        self._place_robot(robot)
        hit = self._collision(robot)
        if hit is not None:
            contact = self._contact_xy(robot)
            robot.pose = old
            self._place_robot(robot)
            self._emit_motion(robot, "blocked", hit, contact)
            robot.path = None
            return
        if elapsed_s >= run.plan.duration_s:
            robot.pose = run.plan.goal
            self._place_robot(robot)
            self._emit_motion(robot, "arrived")
            robot.path = None

    def _advance_joints(self, robot: _RobotState) -> None:
        run = robot.joint_run
        if run is None:
            return
        elapsed_s = (self.stamp_ns - run.start_ns) / NS_PER_S
        positions = run.trajectory.positions_at(elapsed_s)
        robot.joints_rad.update({n: float(v) for n, v in zip(run.trajectory.names, positions)})
        duration = run.trajectory.duration_s
        robot.joint_progress = 1.0 if duration == 0.0 else min(elapsed_s / duration, 1.0)
        self._place_robot(robot)
        if elapsed_s >= duration:
            robot.joint_run = None
            self._emit_joints(robot, "done")
