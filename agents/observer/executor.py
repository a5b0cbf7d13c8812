"""Carries out the observer policy's physical intents and reports their results as events.

One activity at a time (the policy waits for one answer at a time): plan and drive to the
observation pose, watch a gesture, detect a symbol by its stored models, drive to an object
and pick it. Each starts from an intent, advances on the robot's MotionState messages and on
the gesture's PointingDone, and ends with the answering event (echoing the intent's
``request_id``). Camera and pick requests block the node's thread, which keeps simulation
time still (P-4.8). Positions come from the observer's own cloud and the positioning system,
never from truth.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.observer import policy_io as io
from agents.observer.anchor_model import ModelPayload
from agents.observer.anchor_store import AnchorStore
from agents.observer.approach import (
    DriveParams,
    blind_zones,
    cells_keeping_gesturer_in_view,
    cluster_disc,
    leavable_occupancy,
    observation_no_go,
    observation_yaw,
    occupancy,
    pick_approach,
    seen_empty,
    way_back,
)
from agents.observer.perception.cloud import frame_to_cloud
from agents.observer.perception.frames import RgbdFrame
from agents.observer.perception.object_model import ObjectModel
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.pipeline import (
    ObservationOutcome,
    find_object_by_models,
    look_along_ray,
    observe_gesture,
    ray_floor_point,
)
from agents.observer.perception.segmentation import Cluster, PlanarPose
from agents.observer.viz import cloud_message, grid_message, scene_message
from agents.observer.world_link import WorldLink, WorldLinkError
from agents.planning.detection_gp import DetectionModel
from agents.planning.fov import FovTable
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams, path_waypoints
from agents.planning.observation_plan import ObservationParams, plan_observation
from agents.planning.planners import choose_observation
from protocol.messages import CameraFrame, MotionState, PerceptionInput, PlanSummary, PointingDone
from protocol.messages.geometry import PlanarPose as WirePose
from protocol.messages.geometry import Point2D

TERMINAL = ("arrived", "blocked", "preempted", "rejected")
MAX_LOOKS = 3  # turn-and-look steps before one drive
MAX_RECOVERIES = 2  # blocked drives it backs away from and plans again before giving up
BACK_AWAY_M = 0.25
MIN_BACK_AWAY_M = 0.05


def _room_behind_m(me: PlanarPose, drive: DriveParams) -> float:
    """How far (m) the base can back straight up before its footprint leaves the workspace."""
    x0, x1, y0, y1 = drive.workspace_m
    inset = drive.footprint_radius_m
    c, s = -math.cos(me.yaw_rad), -math.sin(me.yaw_rad)
    room = math.inf
    for position, step, low, high in ((me.x_m, c, x0 + inset, x1 - inset), (me.y_m, s, y0 + inset, y1 - inset)):
        if step > 1e-9:
            room = min(room, (high - position) / step)
        elif step < -1e-9:
            room = min(room, (low - position) / step)
    return max(room, 0.0)


@dataclass(frozen=True)
class Resources:
    """What the executor plans and perceives with, loaded once at start-up."""

    perception: PerceptionParams
    detection_model: DetectionModel
    fov_table: FovTable
    drive: DriveParams = field(default_factory=DriveParams)
    scan_views: int = 7
    scan_step_rad: float = math.radians(50.0)


PICKED_RADIUS_M = 0.15  # obstacles this close to a picked object's centre were that object
RAY_LOOK_MIN_TURN_RAD = math.radians(10.0)  # a smaller turn would show the same view


@dataclass
class _Drive:
    request_id: int
    command_id: int
    kind: str  # "observation", "scan", "pick", "ray_look", "ray_return"
    symbol: str = ""
    gesturer_id: str = ""
    views_left: int = 0
    scan_yaw_rad: float = 0.0
    target_xy_m: tuple[float, float] | None = None
    plan: Callable[[bool], _Route | str] | None = None
    looking: bool = False
    looks: int = 0  # turn-and-look steps taken before this drive
    backing: str = ""  # recovering from a blocked drive: "turn" (turning back), "reverse" (backing up)
    recoveries: int = 0  # times it backed away and planned again
    route_start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # pose (x_m, y_m, yaw_rad) the drive began at
    route_points: list[tuple[float, float]] = field(default_factory=list)
    watch: _Watch | None = None  # kind "ray_look": the gesture whose target lay outside the view
    observation: object | None = None  # ... what its first look gave; "ray_return": the event to report


@dataclass(frozen=True)
class _Route:
    points: list[tuple[float, float]]
    final_yaw_rad: float | None


@dataclass
class _Watch:
    request_id: int
    gesturer_id: str
    symbol: str
    round: int
    attempt: int
    before: list[RgbdFrame]
    before_wire: list[CameraFrame] = field(default_factory=list)


@dataclass
class Executor:
    """The node's hands: ``start`` an intent, feed it ``on_motion`` and ``on_link``."""

    world: WorldLink
    store: AnchorStore
    resources: Resources
    rng: np.random.Generator
    linear_speed_m_s: float
    angular_speed_rad_s: float
    publish_viz: Callable[[str, object], None]
    log: Callable[[str, str], None]
    activity: _Drive | _Watch | None = None
    known_objects: list[Disc] = field(default_factory=list)
    latest_view: list[Disc] = field(default_factory=list)  # the objects of the newest view only
    contacts: list[Disc] = field(default_factory=list)  # unseen obstacles a drive ran into
    timings_ms: dict[str, float] = field(default_factory=dict)

    # -- entry points -------------------------------------------------------------------------
    def start(self, intent: io.Intent) -> list[io.Event]:
        """Begin carrying out ``intent``; events that are known at once are returned."""
        try:
            if isinstance(intent, io.PlanObservation):
                return self._plan_observation(intent)
            if isinstance(intent, io.ObserveGesture):
                return self._watch(intent)
            if isinstance(intent, io.DetectByModel):
                return self._detect(intent.request_id, intent.symbol, then_pick=False)
            if isinstance(intent, io.PickUp):
                if intent.object_xy_m is None:
                    return self._detect(intent.request_id, intent.symbol, then_pick=True)
                return self._approach(intent.request_id, intent.symbol, intent.object_xy_m)
        except WorldLinkError as error:
            self.activity = None
            return [_failure(intent, f"world: {error}")]
        raise TypeError(f"not an executor intent: {intent!r}")

    def cancel(self) -> None:
        """CancelMotion: stop the robot and forget the activity."""
        if isinstance(self.activity, _Drive):
            self.world.stop(self.linear_speed_m_s, self.angular_speed_rad_s)
        self.activity = None

    def drop_unless(self, pending_request_id: int | None) -> None:
        """Forget an activity the policy no longer waits for (a deadline passed meanwhile)."""
        if self.activity is not None and self.activity.request_id != pending_request_id:
            self.cancel()

    def on_motion(self, state: MotionState) -> list[io.Event]:
        drive = self.activity
        if not isinstance(drive, _Drive) or state.command_id != drive.command_id or state.status not in TERMINAL:
            return []
        try:
            if drive.backing:
                turned_back, drive.backing, drive.looks = drive.backing == "turn", "", 0
                if state.status != "arrived":
                    return self._drive_failed(
                        drive, f"backing away from an obstacle: {state.status} {state.reason}".strip()
                    )
                if turned_back:  # now the way it came is straight behind: back up for room to turn
                    return self._back_up(drive)
                self._look(self._gesturer_pose())  # free again: look, and plan round what it touched
                return self._turn_and_look(drive)
            if state.status != "arrived":
                if state.status == "blocked":
                    self._remember_contact(state.contact)
                    if drive.plan is not None and drive.route_points and drive.recoveries < MAX_RECOVERIES:
                        return self._back_away(drive)
                if drive.kind == "ray_return":
                    self.activity = None
                    return [drive.observation]
                if drive.kind == "ray_look":  # turn back, then report (as after a failed second look)
                    failed = io.GestureObserved(
                        drive.request_id,
                        False,
                        "target_not_in_view",
                        detail=f"turning to look along the ray: {state.status}",
                    )
                    return self._turn_back(drive, failed)
                return self._drive_failed(drive, f"drive {state.status}: {state.reason}".strip())
            if drive.looking:
                self._look(self._gesturer_pose())
                return self._turn_and_look(drive)
            if drive.kind == "observation":
                self.activity = None
                return [io.ObservationPoseReached(drive.request_id, True)]
            if drive.kind == "scan":
                return self._scan_view(drive)
            if drive.kind == "ray_look":
                self.activity = None
                return self._look_along_ray(drive)
            if drive.kind == "ray_return":
                self.activity = None
                return [drive.observation]
            self.activity = None
            return [self._pick(drive)]
        except WorldLinkError as error:
            self.activity = None
            return self._drive_failed(drive, f"world: {error}")

    def on_link(self, message) -> list[io.Event]:
        """PointingDone of the watched attempt: the arm is held now; look and decide."""
        watch = self.activity
        if not (
            isinstance(watch, _Watch)
            and isinstance(message, PointingDone)
            and message.header.sender == watch.gesturer_id
            and (message.round, message.attempt) == (watch.round, watch.attempt)
        ):
            return []
        self.activity = None
        try:
            during = self.world.capture()
            observed = self._observe(watch, during)
        except WorldLinkError as error:
            return [io.GestureObserved(watch.request_id, False, "no_gesture_seen", detail=f"world: {error}")]
        return [] if observed is None else [observed]

    # -- observation pose -----------------------------------------------------------------------
    def _plan_observation(self, intent: io.PlanObservation) -> list[io.Event]:
        if self.world.pose_of(intent.gesturer_id) is None or self.world.pose_of(self.world.shell.agent_id) is None:
            missing = (
                intent.gesturer_id if self.world.pose_of(intent.gesturer_id) is None else self.world.shell.agent_id
            )
            return [io.ObservationPoseReached(intent.request_id, False, f"no positioning pose of {missing}")]
        self._look(self.world.pose_of(intent.gesturer_id))
        drive = _Drive(intent.request_id, -1, "observation", intent.symbol, intent.gesturer_id)
        drive.plan = lambda announce: self._observation_route(intent, announce)
        return self._turn_and_look(drive)

    def _observation_route(self, intent: io.PlanObservation, announce: bool) -> _Route | str:
        """Eq 13 from where the robot is, over the obstacles known now; a reason when none."""
        ga = self.world.pose_of(intent.gesturer_id)
        me = self.world.pose_of(self.world.shell.agent_id)
        start = (me.x_m, me.y_m, me.yaw_rad)
        drive, objects = self.resources.drive, list(self.known_objects)
        motion = MotionParams(v_mps=self.linear_speed_m_s, w_radps=self.angular_speed_rad_s)
        began = time.perf_counter()
        plan, problem = None, ""
        near_ga = [observation_no_go((ga.x_m, ga.y_m), drive)]
        all_zones = blind_zones(objects, (ga.x_m, ga.y_m, ga.yaw_rad), drive) + near_ga
        # Standing inside a zone, the robot may leave it; then fewer zones if nothing is left.
        for zones, leave_m in (
            (all_zones, 0.25),
            (all_zones, drive.blind_radius_m),
            (near_ga, drive.blind_radius_m),
            ([], 0.25),
        ):
            grid = leavable_occupancy(objects, (ga.x_m, ga.y_m), drive, zones, start, leave_m)
            try:
                plan = plan_observation(
                    grid,
                    start,
                    (ga.x_m, ga.y_m, ga.yaw_rad),
                    intent.arm,
                    self.resources.detection_model,
                    self.resources.fov_table,
                    ObservationParams(motion=motion),
                )
                break
            except ValueError as error:
                problem = str(error)
        if plan is None:
            return f"no observation pose: {problem}"
        plan_ms = (time.perf_counter() - began) * 1e3  # for the PlanSummary only, never for behaviour
        self.timings_ms["observation_plan"] = plan_ms
        x_m, y_m = plan.spec.cell_centers_m()
        in_view = cells_keeping_gesturer_in_view(
            x_m, y_m, plan.final_yaw_rad, (ga.x_m, ga.y_m), drive.max_view_offset_rad
        )
        best, path = choose_observation(plan, drive.observation_planner, in_view)
        yaw = observation_yaw((best.x_m, best.y_m), (ga.x_m, ga.y_m), best.yaw_rad, drive.max_gesturer_offset_rad)
        if announce:
            self._publish_plan(intent, plan, best, start, yaw, grid, plan_ms)
            self.log(
                "info",
                f"observation pose round {intent.round}: ({best.x_m:.2f}, {best.y_m:.2f}, "
                f"{math.degrees(yaw):.0f} deg; planner beta {math.degrees(best.yaw_rad):.0f} deg), "
                f"P(D and O) {best.success:.2f}, t_total {best.t_total_s:.1f} s",
            )
        return _Route(path_waypoints(path), yaw)

    # -- driving: plan, turn towards the way and look, plan again, go ------------------------------
    def _turn_and_look(self, drive: _Drive) -> list[io.Event]:
        """The camera sees only what is ahead: before a drive the robot turns towards its
        first leg and looks, so that obstacles off to the side of its start heading are known.
        What it sees may change the plan and so the first leg: it turns and looks again, up to
        MAX_LOOKS times, until the leg it is about to drive is one it has looked along."""
        route = drive.plan(False)
        if isinstance(route, str):
            return self._drive_failed(drive, route)
        me = self.world.pose_of(self.world.shell.agent_id)
        if not route.points or math.dist(route.points[0], (me.x_m, me.y_m)) < 0.05 or drive.looks >= MAX_LOOKS:
            return self._go(drive)
        heading = math.atan2(route.points[0][1] - me.y_m, route.points[0][0] - me.x_m)
        if abs(math.remainder(heading - me.yaw_rad, math.tau)) < math.radians(10.0):
            return self._go(drive)
        drive.looking = True
        drive.looks += 1
        drive.command_id = self.world.follow_path([], heading, self.linear_speed_m_s, self.angular_speed_rad_s)
        self.activity = drive
        return []

    def _back_away(self, drive: _Drive) -> list[io.Event]:
        """After a blocked drive the base touches what it met, and every other move may sweep
        a corner into it: it undoes a little of what it was doing, where it came from was free
        (turning: turns back; driving: backs straight up, FollowPath reverse), then looks and
        plans again with the contact known."""
        me = self.world.pose_of(self.world.shell.agent_id)
        how, yaw_rad = way_back(drive.route_start, drive.route_points, (me.x_m, me.y_m, me.yaw_rad))
        drive.recoveries += 1
        if how == "turn":
            drive.backing = "turn"
            drive.command_id = self.world.follow_path([], yaw_rad, self.linear_speed_m_s, self.angular_speed_rad_s)
            self.activity = drive
            self.log("warning", f"turning back to {math.degrees(yaw_rad):.0f} deg from what blocked the turn")
            return []
        return self._back_up(drive)

    def _back_up(self, drive: _Drive) -> list[io.Event]:
        """Back straight up BACK_AWAY_M (less at the workspace edge), so that turning in place
        no longer sweeps a corner into what it touched."""
        me = self.world.pose_of(self.world.shell.agent_id)
        back_m = min(BACK_AWAY_M, _room_behind_m(me, self.resources.drive))
        if back_m < MIN_BACK_AWAY_M:
            self._look(self._gesturer_pose())
            return self._turn_and_look(drive)  # no room behind: plan from here
        behind = (me.x_m - back_m * math.cos(me.yaw_rad), me.y_m - back_m * math.sin(me.yaw_rad))
        drive.backing = "reverse"
        drive.command_id = self.world.follow_path(
            [behind], None, self.linear_speed_m_s, self.angular_speed_rad_s, reverse=True
        )
        self.activity = drive
        self.log("warning", f"backing {back_m:.2f} m away from what blocked the drive; planning again")
        return []

    def _go(self, drive: _Drive) -> list[io.Event]:
        drive.looking = False
        route = drive.plan(True)
        if isinstance(route, str):
            return self._drive_failed(drive, route)
        me = self.world.pose_of(self.world.shell.agent_id)
        drive.route_start, drive.route_points = (me.x_m, me.y_m, me.yaw_rad), list(route.points)
        drive.command_id = self.world.follow_path(
            route.points, route.final_yaw_rad, self.linear_speed_m_s, self.angular_speed_rad_s
        )
        self.activity = drive
        return []

    def _look(self, ga: PlanarPose | None) -> None:
        self._objects_in(self.world.capture(), ga)

    def _publish_plan(self, intent, plan, best, start, yaw, grid, plan_ms: float) -> None:
        now = self.world.shell.now_ns
        spec = plan.spec
        self.publish_viz("observation/success", grid_message(plan.success, spec, now, "p_success"))
        self.publish_viz("observation/t_total", grid_message(plan.t_total_s, spec, now, "t_total_s"))
        self.publish_viz("observation/occupancy", grid_message(grid.occupied.astype(np.float32), spec, now, "occupied"))
        top = plan.max_success
        summary = PlanSummary(
            header=self.world.shell.header(),
            planner="observation",
            symbol=intent.symbol,
            round=intent.round,
            start=WirePose(x_m=start[0], y_m=start[1], yaw_rad=start[2]),
            goal=WirePose(x_m=best.x_m, y_m=best.y_m, yaw_rad=yaw),
            path=[Point2D(x_m=x, y_m=y) for x, y, _ in best.path],
            predicted_success=float(np.clip(best.success, 0.0, 1.0)),
            t_total_s=float(best.t_total_s) if math.isfinite(best.t_total_s) else 0.0,
            t_motion_s=float(best.t_motion_s) if math.isfinite(best.t_motion_s) else 0.0,
            max_success_goal=WirePose(x_m=top.x_m, y_m=top.y_m, yaw_rad=top.yaw_rad),
            max_success=float(np.clip(top.success, 0.0, 1.0)),
            plan_time_ms=plan_ms,
        )
        self.publish_viz("observation/plan", summary)

    # -- gesture ---------------------------------------------------------------------------------
    def _watch(self, intent: io.ObserveGesture) -> list[io.Event]:
        # At GestureStart the arm has not moved yet (P-5.5), and the gesturer has finished any
        # retract; a frame from the arrival at the pose could show an arm still coming down.
        before = [self.world.capture()]
        self.activity = _Watch(
            intent.request_id,
            intent.gesturer_id,
            intent.symbol,
            intent.round,
            intent.attempt,
            before,
            [self.world.last_frame_message],
        )
        return []

    def _observe(self, watch: _Watch, during: RgbdFrame) -> io.GestureObserved | None:
        """The gesture's outcome; None when the target lay outside the view and the robot
        turned to look along the ray (the outcome follows on arrival, _look_along_ray)."""
        ga = self.world.pose_of(watch.gesturer_id)
        if ga is None:
            return io.GestureObserved(
                watch.request_id, False, "no_gesture_seen", detail="no positioning pose of the gesturer"
            )
        params = self.resources.perception
        began = time.perf_counter()
        result = observe_gesture(watch.before, [during], ga, params, self.rng)
        self.timings_ms["gesture_observation"] = (time.perf_counter() - began) * 1e3
        self._remember(result.objects, during)
        now = self.world.shell.now_ns
        cloud = frame_to_cloud(
            during, params.min_range_m, params.max_range_m, params.stride_px(during.intrinsics.width_px)
        )
        self.publish_viz("perception/cloud", cloud_message(cloud.points_m, cloud.rgb, now, self.rng))
        self._publish_input(
            "gesture",
            watch.symbol,
            ga,
            watch.before_wire,
            result.outcome.value,
            result.target.centroid_m if result.outcome is ObservationOutcome.SUCCESS else None,
            watch.round,
            watch.attempt,
        )
        if result.outcome is ObservationOutcome.TARGET_NOT_IN_VIEW and self._turn_along_ray(watch, result):
            return None
        return self._conclude(watch, result, "")

    def _turn_along_ray(self, watch: _Watch, result) -> bool:
        """Turn towards where the measured ray meets the floor, if that is off the current
        heading: the pointed object may lie outside a view chosen to keep the GA in sight."""
        me = self.world.pose_of(self.world.shell.agent_id)
        floor = None if result.detection.ray is None else ray_floor_point(result.detection.ray)
        if me is None or floor is None:
            return False
        heading = math.atan2(floor[1] - me.y_m, floor[0] - me.x_m)
        if abs(math.remainder(heading - me.yaw_rad, math.tau)) < RAY_LOOK_MIN_TURN_RAD:
            return False
        self.log(
            "info",
            f"gesture round {watch.round} attempt {watch.attempt}: ray seen, no candidate in view; "
            f"turning to look where it meets the floor ({floor[0]:.2f}, {floor[1]:.2f})",
        )
        drive = _Drive(
            watch.request_id,
            -1,
            "ray_look",
            watch.symbol,
            watch.gesturer_id,
            scan_yaw_rad=me.yaw_rad,
            watch=watch,
            observation=result,
        )
        drive.command_id = self.world.follow_path([], heading, self.linear_speed_m_s, self.angular_speed_rad_s)
        self.activity = drive
        return True

    def _look_along_ray(self, drive: _Drive) -> list[io.Event]:
        """The second look; on failure turn back to the observation heading first, so the
        next attempt sees the GA from where the plan put the robot."""
        frame = self.world.capture()
        params = self.resources.perception
        result = look_along_ray(drive.observation, frame, self._gesturer_pose(), params, self.rng)
        self._remember(result.objects, frame)
        observed = self._conclude(drive.watch, result, "second look along the ray: ")
        return [observed] if observed.success else self._turn_back(drive, observed)

    def _turn_back(self, drive: _Drive, observed: io.GestureObserved) -> list[io.Event]:
        back = _Drive(drive.request_id, -1, "ray_return", drive.symbol, drive.gesturer_id, observation=observed)
        back.command_id = self.world.follow_path(
            [], drive.scan_yaw_rad, self.linear_speed_m_s, self.angular_speed_rad_s
        )
        self.activity = back
        return []

    def _conclude(self, watch: _Watch, result, prefix: str) -> io.GestureObserved:
        """Visualize, log and report a gesture observation's outcome (and its model on success)."""
        now = self.world.shell.now_ns
        ray = None if result.detection.ray is None else (result.detection.ray.origin_m, result.detection.ray.direction)
        selected = result.selection.index if result.outcome is ObservationOutcome.SUCCESS else None
        label = f"{watch.symbol} (round {watch.round}, attempt {watch.attempt})"
        self.publish_viz("perception/gesture", scene_message(now, "gesture", result.objects, selected, ray, label))
        detail = (
            f"{prefix}{result.outcome.value}; seen in {result.frames_seen}/{result.frames_total} frames, "
            f"confidence {result.detection.confidence:.2f}"
        )
        if result.selection is not None:
            sel = result.selection
            detail += (
                f", P {sel.probability:.2f} at {math.degrees(sel.angle_rad):.1f} deg, runner-up P "
                f"{sel.runner_up_probability:.2f}; {len(result.objects)} candidates"
            )
            if result.detection.ray is not None:
                origin, direction = result.detection.ray.origin_m, result.detection.ray.direction
                detail += (
                    f"; ray from ({origin[0]:.2f}, {origin[1]:.2f}, {origin[2]:.2f}) towards "
                    f"({direction[0]:.2f}, {direction[1]:.2f}, {direction[2]:.2f}); candidates at "
                    + ", ".join(f"({c.centroid_m[0]:.2f}, {c.centroid_m[1]:.2f})" for c in result.objects)
                )
        self.log("info", f"gesture round {watch.round} attempt {watch.attempt}: {detail}")
        if result.outcome is not ObservationOutcome.SUCCESS:
            return io.GestureObserved(watch.request_id, False, result.outcome.value, detail=detail)
        bins = int(result.histogram.shape[0])
        model = ModelPayload({"histogram": np.asarray(result.histogram, dtype=np.float64)}, {"bins": bins})
        centre = result.target.centroid_m
        return io.GestureObserved(watch.request_id, True, None, model, (float(centre[0]), float(centre[1])), detail)

    # -- detection by the stored models ------------------------------------------------------------
    def _detect(self, request_id: int, symbol: str, then_pick: bool) -> list[io.Event]:
        me = self.world.pose_of(self.world.shell.agent_id)
        if me is None:
            return [io.DetectionDone(request_id, False, detail="no positioning pose of the observer")]
        drive = _Drive(
            request_id,
            -1,
            "scan",
            symbol,
            views_left=self.resources.scan_views,
            scan_yaw_rad=me.yaw_rad,
            target_xy_m=(math.nan, math.nan) if then_pick else None,
        )
        return self._scan_view(drive)

    def _scan_view(self, drive: _Drive) -> list[io.Event]:
        """Look once; found: done (or go and pick it); not found: turn on, or give up."""
        models = [ObjectModel(drive.symbol, r.model.arrays["histogram"]) for r in self.store.models(drive.symbol)]
        then_pick = drive.target_xy_m is not None
        if not models:
            self.activity = None
            return [self._not_found(drive, then_pick, f"no stored model of {drive.symbol!r}")]
        frame = self.world.capture()
        ga = self._gesturer_pose()
        began = time.perf_counter()
        search = find_object_by_models(frame, models, ga, self.resources.perception, self.rng)
        self.timings_ms["detection"] = (time.perf_counter() - began) * 1e3
        self._remember(search.objects, frame)
        self._publish_input(
            "detection",
            drive.symbol,
            ga,
            [],
            "found" if search.found else "not_found",
            search.target.centroid_m if search.found else None,
        )
        now = self.world.shell.now_ns
        self.publish_viz(
            "perception/detection",
            scene_message(now, "detection", search.objects, search.index, label=drive.symbol if search.found else ""),
        )
        drive.views_left -= 1
        if search.found:
            centre = search.target.centroid_m
            xy = (float(centre[0]), float(centre[1]))
            match = search.matches[search.index]
            self.log(
                "info",
                f"found {drive.symbol!r} by its model at ({xy[0]:.2f}, {xy[1]:.2f}), distance {match.distance:.3f}",
            )
            self.activity = None
            if then_pick:
                return self._approach(drive.request_id, drive.symbol, xy)
            return [io.DetectionDone(drive.request_id, True, xy, match.model_index, match.distance)]
        if drive.views_left <= 0:
            self.activity = None
            return [self._not_found(drive, then_pick, f"not in {self.resources.scan_views} views")]
        drive.scan_yaw_rad += self.resources.scan_step_rad
        drive.command_id = self.world.follow_path(
            [], drive.scan_yaw_rad, self.linear_speed_m_s, self.angular_speed_rad_s
        )
        self.activity = drive
        return []

    def _not_found(self, drive: _Drive, then_pick: bool, detail: str) -> io.Event:
        if then_pick:
            return io.PickDone(drive.request_id, False, reason=f"object not found: {detail}")
        return io.DetectionDone(drive.request_id, False, detail=detail)

    # -- pick ---------------------------------------------------------------------------------------
    def _approach(self, request_id: int, symbol: str, target_xy_m: tuple[float, float]) -> list[io.Event]:
        if self.world.pose_of(self.world.shell.agent_id) is None:
            return [io.PickDone(request_id, False, reason="no positioning pose of the observer")]
        drive = _Drive(request_id, -1, "pick", symbol, target_xy_m=target_xy_m)
        drive.plan = lambda announce: self._pick_route(symbol, target_xy_m, announce)
        return self._turn_and_look(drive)

    def _pick_route(self, symbol: str, target_xy_m: tuple[float, float], announce: bool) -> _Route | str:
        me = self.world.pose_of(self.world.shell.agent_id)
        drive = self.resources.drive
        ga = self._gesturer_pose()
        target_zone = Disc(target_xy_m[0], target_xy_m[1], drive.pick_distance_m[0] - 0.1)
        motion = MotionParams(v_mps=self.linear_speed_m_s, w_radps=self.angular_speed_rad_s)
        # Everything remembered first; if that leaves no way, only what the newest view showed
        # plus what the base touched: older memories may be objects the experimenter moved
        # away from the camera's blind zone, and a drive into a real one is blocked by the
        # world and remembered as a contact, so the next plan goes round it.
        for remembered in (self.known_objects, self.latest_view + self.contacts):
            obstacles = [d for d in remembered if math.dist((d.x_m, d.y_m), target_xy_m) > 0.15]
            grid = occupancy(
                obstacles, None if ga is None else (ga.x_m, ga.y_m), drive, [target_zone], drive.approach_radius_m
            )
            approach = pick_approach(grid, (me.x_m, me.y_m, me.yaw_rad), target_xy_m, drive, motion, obstacles)
            if approach is not None:
                break
        if approach is None:
            seen = ", ".join(f"({d.x_m:.2f}, {d.y_m:.2f}, r {d.radius_m:.2f})" for d in obstacles)
            return (
                f"no reachable pose next to ({target_xy_m[0]:.2f}, {target_xy_m[1]:.2f}); obstacles {seen}; "
                f"gesturer at {'unknown' if ga is None else f'({ga.x_m:.2f}, {ga.y_m:.2f})'}"
            )
        if announce:
            self.log(
                "info",
                f"driving to pick {symbol!r}: goal ({approach.goal[0]:.2f}, {approach.goal[1]:.2f}, "
                f"{math.degrees(approach.goal[2]):.0f} deg), {approach.t_motion_s:.1f} s",
            )
        return _Route(path_waypoints(approach.path), approach.goal[2])

    def _pick(self, drive: _Drive) -> io.PickDone:
        result = self.world.pick()
        self.log(
            "info" if result.success else "warning",
            f"pick {drive.symbol!r}: {'picked ' + str(result.body_handle) if result.success else result.reason}",
        )
        if result.success and drive.target_xy_m is not None:
            # It is in the gripper now: its old place is free (and in the camera's blind
            # zone from here, so no later view would clear it).
            for name in ("known_objects", "latest_view"):
                setattr(
                    self,
                    name,
                    [d for d in getattr(self, name) if math.dist((d.x_m, d.y_m), drive.target_xy_m) > PICKED_RADIUS_M],
                )
        return io.PickDone(drive.request_id, result.success, result.body_handle, result.reason)

    def _drive_failed(self, drive: _Drive, reason: str) -> list[io.Event]:
        self.activity = None
        if drive.kind == "observation":
            return [io.ObservationPoseReached(drive.request_id, False, reason)]
        if drive.kind == "scan" and drive.target_xy_m is None:
            return [io.DetectionDone(drive.request_id, False, detail=reason)]
        return [io.PickDone(drive.request_id, False, reason=reason)]

    # -- helpers ------------------------------------------------------------------------------------
    def _gesturer_pose(self) -> PlanarPose | None:
        for agent in self.world.tracked_ids:
            if agent != self.world.shell.agent_id:
                pose = self.world.pose_of(agent)
                if pose is not None:
                    return pose
        return None

    def _objects_in(self, frame: RgbdFrame, ga: PlanarPose | None) -> list[Disc]:
        from agents.observer.perception.pipeline import perceive

        segmentation = perceive(frame, ga, self.resources.perception, self.rng)
        self._remember(segmentation.objects, frame)
        now = self.world.shell.now_ns
        cloud = segmentation.above_floor
        self.publish_viz("perception/cloud", cloud_message(cloud.points_m, cloud.rgb, now, self.rng))
        return list(self.known_objects)

    def _publish_input(
        self,
        step: str,
        symbol: str,
        ga: PlanarPose | None,
        before: list[CameraFrame],
        decision: str,
        selected_m: np.ndarray | None,
        round_: int | None = None,
        attempt: int | None = None,
    ) -> None:
        """What this decision ran on (the wire frames, the GA pose) and what it decided, so
        `anchoring evaluate` can re-run the perception on a recording; the newest frame taken
        is the one perceived (``during``)."""
        self.publish_viz(
            "perception/input",
            PerceptionInput(
                header=self.world.shell.header(),
                step=step,
                symbol=symbol,
                round=round_,
                attempt=attempt,
                ga_pose=None if ga is None else WirePose(x_m=ga.x_m, y_m=ga.y_m, yaw_rad=ga.yaw_rad),
                frames_before=before,
                frames_during=[self.world.last_frame_message],
                decision=decision,
                selected_xy_m=None
                if selected_m is None
                else Point2D(x_m=float(selected_m[0]), y_m=float(selected_m[1])),
            ),
        )
        # The same frame as Foxglove's own image and calibration schemas, for the Image and 3D panels.
        self.publish_viz("camera/rgb", self.world.last_frame_message.rgb)
        self.publish_viz("camera/calibration", self.world.last_frame_message.calibration)

    def _remember_contact(self, contact: Point2D | None) -> None:
        """A blocked drive touched something unseen (the camera's blind zone): remember an
        obstacle where the bumper says (a small object just beyond the contact point), or,
        when the world gives no contact point, just ahead of the base's front, so the next
        plan goes round it."""
        me = self.world.pose_of(self.world.shell.agent_id)
        if me is None:
            return
        drive = self.resources.drive
        radius_m = 0.08  # a small object's
        if contact is not None:
            away = math.atan2(contact.y_m - me.y_m, contact.x_m - me.x_m)
            disc = Disc(contact.x_m + 0.05 * math.cos(away), contact.y_m + 0.05 * math.sin(away), 0.06)
            self.known_objects.append(disc)
            self.contacts.append(disc)
            self.log(
                "warning", f"drive blocked at ({contact.x_m:.2f}, {contact.y_m:.2f}); remembered as an obstacle there"
            )
            return
        c, s = math.cos(me.yaw_rad), math.sin(me.yaw_rad)
        # Driving forwards the base meets things with its front edge or a front corner; which
        # one the world does not say, so all three places are remembered.
        for along, across in (
            (drive.base_half_length_m + radius_m, 0.0),
            (drive.base_half_length_m + 0.04, drive.base_half_width_m + 0.03),
            (drive.base_half_length_m + 0.04, -drive.base_half_width_m - 0.03),
        ):
            contact = Disc(me.x_m + along * c - across * s, me.y_m + along * s + across * c, radius_m)
            self.known_objects.append(contact)
            self.contacts.append(contact)
        self.log("warning", "drive blocked by something unseen; remembered as an obstacle ahead")

    def _remember(self, clusters: tuple[Cluster, ...] | list[Cluster], frame: RgbdFrame) -> None:
        """Obstacles: the objects of the newest view, plus older ones it neither covers nor
        shows free space at (objects moved by the experimenter leave no stale obstacle)."""
        fresh = [cluster_disc(c, self.resources.drive.min_object_radius_m) for c in clusters]
        params = self.resources.perception
        kept = [
            d
            for d in self.known_objects
            if all(math.dist((d.x_m, d.y_m), (f.x_m, f.y_m)) > d.radius_m + f.radius_m for f in fresh)
            and not seen_empty(frame, d, params.min_range_m, params.max_range_m)
        ]
        self.known_objects = kept + fresh
        self.latest_view = fresh


def _failure(intent: io.Intent, reason: str) -> io.Event:
    if isinstance(intent, io.PlanObservation):
        return io.ObservationPoseReached(intent.request_id, False, reason)
    if isinstance(intent, io.ObserveGesture):
        return io.GestureObserved(intent.request_id, False, "no_gesture_seen", detail=reason)
    if isinstance(intent, io.DetectByModel):
        return io.DetectionDone(intent.request_id, False, detail=reason)
    return io.PickDone(intent.request_id, False, reason=reason)


def load_resources(model_dir: Path, drive: DriveParams | None = None) -> Resources:
    """The shipped perception parameters, gesture-detection GP and FOV table (slow: seconds)."""
    from dataclasses import replace

    from agents.observer.perception.params import PerceptionParams, load_object_model_params
    from agents.planning.detection_gp import load_detection_model, shipped_model_path
    from agents.planning.fov import build_fov_table

    perception = PerceptionParams()
    object_params = Path(model_dir) / "object_model_params.json"
    if object_params.exists():
        perception = replace(perception, object_model=load_object_model_params(object_params))
    model_path = Path(model_dir) / "detection_model.json"
    detection = load_detection_model(model_path if model_path.exists() else shipped_model_path())
    return Resources(perception, detection, build_fov_table(), drive or DriveParams())
