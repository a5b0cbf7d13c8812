"""ObserveGesture: watch the gesture of (round, attempt) and answer GestureObserved.

At GestureStart the arm has not moved yet (P-5.5) and the gesturer has finished any retract, so
the reference frame is taken at once; a frame from the arrival at the pose could show an arm
still coming down. On the matching PointingDone the arm is held: the frame during the gesture
is taken and perceived. When the arm was seen but no candidate lies along the ray (the view
was chosen to keep the gesturer in sight, the object may be outside it), the robot turns to
look where the measured ray meets the floor (backing straight off first when that point lies
in the camera's near blind zone, agents/observer/view.py; when a wall or an object behind
stops that short of showing the point, it drives to a planned pose that does, RayViewRoute),
and selects among that frame's candidates with the same ray; if that fails too it goes back
to the observation pose and heading before answering, so the next attempt sees the gesturer
from where the plan put the robot. A success whose candidate lies more than ``ray_doubt_rad`` off the ray while that
floor point is out of view is checked the same way: the look along the ray may show the object
the arm pointed at farther along it; the candidate nearer the ray of the two looks is kept.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum
from typing import cast

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities.base import (
    Acts,
    Begin,
    Captured,
    CaptureFailed,
    Event,
    MotionEnded,
    Pointed,
    Situation,
    Step,
)
from agents.observer.activities.drive import Arrived, Drive, DriveFailed, NoRoute, Route
from agents.observer.anchor_model import ModelPayload
from agents.observer.approach import (
    SURVEY_MIN_SEEN,
    SURVEY_MISS_COST_S,
    Approach,
    DriveParams,
    NoApproach,
    observation_no_go,
    occupancy,
    room_to_back_m,
    survey_approach,
)
from agents.observer.floor_seen import FloorSeen, unseen_places
from agents.observer.obstacles import ObstacleMemory
from agents.observer.perception.cloud import frame_to_cloud
from agents.observer.perception.frames import RgbdFrame
from agents.observer.perception.gesture import PointingRay
from agents.observer.perception.pipeline import (
    GestureObservation,
    ObservationOutcome,
    look_along_ray,
    observe_gesture,
    ray_floor_point,
)
from agents.observer.perception.visibility import points_shown
from agents.observer.telemetry import CandidatesSeen, CloudSeen, DecisionInput
from agents.observer.view import ViewGeometry, stretch_viewing_move, view_problem
from agents.planning.grid import Disc, OccupancyGrid, free_start
from agents.planning.lattice import MotionParams, Pose, path_waypoints
from agents.runtime.logs import LogLevel
from protocol.messages import CameraFrame, ObservationFailure

TARGET_LOOK_HEIGHT_M = 0.05
"""The height (m) the look along the ray wants in view where the ray meets the floor: the
lower half of a tabletop-sized object standing there."""

TRACK_HEIGHT_M = 0.3
"""Below this height (m) the pointing ray can meet what it points at: the tallest object the
observer picks (0.22 m) with spare. Where that low stretch of the ray passes over floor nobody
saw free, the pointed-at object may stand, unseen in the near blind zone (view.py)."""

TARGET_CENTRE_MAX_HEIGHT_M = 0.15
"""Below this height (m) the pointing ray meets the centre of what it points at: the centres of
the objects the observer picks lie 0.04-0.11 m up, with spare for the measured ray's error. The
look along the ray wants that stretch of it in view, not only its floor point."""

TRACK_STEP_M = 0.05
MAX_EXTRA_LOOKS = 1
"""Looks along the ray after the second, when that one's choice still lies off the ray (or it
chose nothing) and a stretch of the ray is still hidden: each a planned drive to a pose that
shows it."""
TRACK_SPARE_M = 0.15
"""How far (m) the centre of what the ray meets can lie off its track: the half diagonal of the
largest object the observer picks (0.12 m) and the measured ray's error."""


def turn_hazards(ray: PointingRay, floor_xyz_m: np.ndarray, floor: FloorSeen, known: Sequence[Disc]) -> list[Disc]:
    """What turning in place could sweep into (world frame, m): the known objects, and a disc
    at every point of the ray's low stretch (below
    TRACK_HEIGHT_M, up to where it meets the floor ``floor_xyz_m``) over unseen floor, as wide as
    TRACK_SPARE_M. Demo-like seed 2: the target stood 0.4 m ahead, below the image, 0.12 m off
    the ray's track, and the turn to look hit it."""
    origin, direction = np.asarray(ray.origin_m, dtype=np.float64), np.asarray(ray.direction, dtype=np.float64)
    end_m = float(np.dot(np.asarray(floor_xyz_m, dtype=np.float64) - origin, direction))
    if direction[2] < -1e-9:
        start_m = max(0.0, (TRACK_HEIGHT_M - origin[2]) / direction[2])
    else:
        start_m = 0.0
    points = np.zeros((0, 2))
    if end_m > start_m:
        t = np.arange(start_m, end_m + 1e-9, TRACK_STEP_M)
        points = unseen_places((origin[None, :2] + t[:, None] * direction[None, :2]), floor, ())
    return [*known, *(Disc(float(x), float(y), TRACK_SPARE_M) for x, y in points)]


def sweep_clear(xy_m: Sequence[float], hazards: Sequence[Disc], sweep_radius_m: float) -> bool:
    """Whether a base turning in place at ``xy_m`` (its half diagonal ``sweep_radius_m``)
    keeps off every hazard disc."""
    return all(math.dist(xy_m, (d.x_m, d.y_m)) >= sweep_radius_m + d.radius_m for d in hazards)


def clear_to_turn_m(pose: Pose, hazards: Sequence[Disc], sweep_radius_m: float, room_m: float) -> float | None:
    """The least distance (m, in TRACK_STEP_M steps, at most ``room_m``) to back straight up
    from ``pose`` before turning in place keeps off every hazard; None when no such distance
    (the look then turns where it stands: not looking lost multi-task seed 9's task, the ray's
    low stretch passing beside the base with nothing on it)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    for step in range(int(room_m / TRACK_STEP_M + 1e-9) + 1):
        u = step * TRACK_STEP_M
        if sweep_clear((pose[0] - u * c, pose[1] - u * s), hazards, sweep_radius_m):
            return u
    return None


def low_track_xy_m(ray: PointingRay, floor_xyz_m: np.ndarray) -> np.ndarray:
    """(N, 2): the floor track (world frame, m, every TRACK_STEP_M) of the ray's low stretch,
    from where it comes down to TRACK_HEIGHT_M to where it meets the floor ``floor_xyz_m``:
    where the pointed-at object may stand. At least the floor point itself."""
    origin, direction = np.asarray(ray.origin_m, dtype=np.float64), np.asarray(ray.direction, dtype=np.float64)
    end_m = float(np.dot(np.asarray(floor_xyz_m, dtype=np.float64) - origin, direction))
    start_m = max(0.0, (TRACK_HEIGHT_M - origin[2]) / direction[2]) if direction[2] < -1e-9 else end_m
    t = np.arange(min(start_m, end_m), end_m + 1e-9, TRACK_STEP_M)
    points = origin[None, :2] + t[:, None] * direction[None, :2]
    return np.vstack([points, np.asarray(floor_xyz_m, dtype=np.float64)[None, :2]])


def target_stretch_xyz_m(ray: PointingRay, floor_xyz_m: np.ndarray) -> list[tuple[float, float, float]]:
    """The points (world frame, m, every TRACK_STEP_M) the look along the ray wants in view:
    the floor track of the ray from where it comes down to TARGET_CENTRE_MAX_HEIGHT_M to where
    it meets the floor ``floor_xyz_m``, each at TARGET_LOOK_HEIGHT_M (the lower half of an
    object standing there). At least the floor point itself."""
    origin, direction = np.asarray(ray.origin_m, dtype=np.float64), np.asarray(ray.direction, dtype=np.float64)
    end_m = float(np.dot(np.asarray(floor_xyz_m, dtype=np.float64) - origin, direction))
    start_m = end_m
    if direction[2] < -1e-9:
        start_m = min(end_m, max(0.0, (TARGET_CENTRE_MAX_HEIGHT_M - origin[2]) / direction[2]))
    t = np.arange(start_m, end_m, TRACK_STEP_M)
    points = [
        (float(x), float(y), TARGET_LOOK_HEIGHT_M) for x, y in origin[None, :2] + t[:, None] * direction[None, :2]
    ]
    return [*points, (float(floor_xyz_m[0]), float(floor_xyz_m[1]), TARGET_LOOK_HEIGHT_M)]


BEYOND_FLOOR_MAX_M = 1.5
"""At most this far (m) past where the measured ray meets the floor does ``beyond_floor_xyz_m`` reach."""


def beyond_floor_xyz_m(
    ray: PointingRay, floor_xyz_m: np.ndarray, spread_rad: float
) -> list[tuple[float, float, float]]:
    """The floor track (world frame, m, every TRACK_STEP_M, at TARGET_LOOK_HEIGHT_M) past where
    the measured ray meets the floor ``floor_xyz_m``, to where a ray ``spread_rad`` less steep
    would (at most BEYOND_FLOOR_MAX_M farther): a steep measured ray points short of its
    object (far-facing-away seed 2: 5.6 deg too steep, the car 0.43 m past the floor point
    and never in view, a ball 14.7 deg off the ray anchored instead)."""
    origin, direction = np.asarray(ray.origin_m, dtype=np.float64), np.asarray(ray.direction, dtype=np.float64)
    level_m = float(np.hypot(direction[0], direction[1]))
    if level_m < 1e-9 or origin[2] <= 0.0:
        return []
    heading = direction[:2] / level_m
    depression_rad = math.atan2(-float(direction[2]), level_m)
    reach_m = float(np.hypot(*(np.asarray(floor_xyz_m[:2], dtype=np.float64) - origin[:2])))
    shallower_rad = depression_rad - spread_rad
    far_m = reach_m + BEYOND_FLOOR_MAX_M
    if shallower_rad > 1e-6:
        far_m = min(far_m, float(origin[2]) / math.tan(shallower_rad))
    steps = np.arange(reach_m + TRACK_STEP_M, far_m + 1e-9, TRACK_STEP_M)
    return [(float(x), float(y), TARGET_LOOK_HEIGHT_M) for x, y in origin[None, :2] + steps[:, None] * heading[None, :]]


THOROUGH_MIN_SEEN = 0.9
THOROUGH_MISS_COST_S = 40.0
"""The extra look's pose (``RayViewRoute.thorough``) should show nearly all of what no look
showed (approach.survey_approach's share and cost of what it misses), tried before the survey's
usual 0.5 and 10 s: with those, occluders seed 4's extra look drove to a pose 0.55 m from the
target, in the near blind zone, that showed the far part of the stretch and a mug 7.9 deg off
the ray, anchored instead of the car."""


@dataclass(frozen=True)
class RayViewRoute:
    """The route planner (drive.RoutePlanner) of the drive to a pose that sees the ray's target
    stretch (``look_xy_m``; the low stretch ``track_xy_m`` when empty) when backing straight off
    cannot (a wall or an object behind the base): approach.survey_approach over the known
    objects, with the gesturer's keep-away zone and the low stretch where its floor is unseen
    (TRACK_SPARE_M: what may stand there) closed to the base. Standing inside those zones (the
    ray's low stretch often passes beside the observer), the robot may leave them; if that
    leaves no pose, fewer zones, as the observation pose's planner relaxes its own
    (observation_pose.plan_observation_route): the zones left within their own width of the
    start, then the gesturer's zone only, then none (multi-task seed 4: the track's zones round
    the start left no free cell, nine looks in a row)."""

    track_xy_m: tuple[tuple[float, float], ...]
    gesturer_id: str
    look_xy_m: tuple[tuple[float, float], ...] = ()
    looked_from_xy_m: tuple[tuple[float, float], ...] = ()
    thorough: bool = False

    def _demands(self) -> tuple[tuple[float, float], ...]:
        """(share to show, cost s of what is missed) tried in turn at each set of zones."""
        usual = (SURVEY_MIN_SEEN, SURVEY_MISS_COST_S)
        return ((THOROUGH_MIN_SEEN, THOROUGH_MISS_COST_S), usual) if self.thorough else (usual,)

    def __call__(self, acts: Acts, obstacles: ObstacleMemory, announce: bool) -> Route | NoRoute:
        situation, drive = acts.situation, acts.resources.drive
        me, ga = situation.me, situation.pose_of(self.gesturer_id)
        if me is None:
            return NoRoute("no positioning pose of the observer")
        ga_xy = None if ga is None else (ga.x_m, ga.y_m)
        radius_m = drive.approach_radius_m + drive.safety_margin_m + TRACK_SPARE_M
        track = np.asarray(self.track_xy_m, dtype=np.float64)
        places = np.asarray(self.look_xy_m or self.track_xy_m, dtype=np.float64)
        track_zones = [Disc(float(x), float(y), radius_m) for x, y in unseen_places(track, obstacles.floor, ())]
        ga_zones = [] if ga_xy is None else [observation_no_go(ga_xy, drive)]
        known = tuple(obstacles.known)
        motion = MotionParams(
            linear_speed_m_s=situation.linear_speed_m_s, angular_speed_rad_s=situation.angular_speed_rad_s
        )
        start = (me.x_m, me.y_m, me.yaw_rad)
        approach: Approach | NoApproach = NoApproach("route", "no zones tried")
        for zones, leave_m in (
            ([*track_zones, *ga_zones], 0.0),
            ([*track_zones, *ga_zones], radius_m + drive.resolution_m),
            (ga_zones, drive.blind_radius_m),
            ([], 0.0),
        ):
            grid = _leavable_grid(known, ga_xy, drive, zones, start, leave_m)
            for min_seen, miss_cost_s in self._demands():
                approach = survey_approach(
                    grid, start, places, drive, motion, known, self.looked_from_xy_m, min_seen, miss_cost_s
                )
                if isinstance(approach, Approach):
                    break
            if isinstance(approach, Approach):
                break
        if not isinstance(approach, Approach):
            return NoRoute(f"no pose to look along the ray from: {approach.reason}")
        if announce:
            goal = approach.goal
            acts.say(
                LogLevel.INFO,
                f"driving to ({goal[0]:.2f}, {goal[1]:.2f}, {math.degrees(goal[2]):.0f} deg) to look along the ray, "
                f"{approach.t_motion_s:.1f} s",
            )
        return Route(tuple(path_waypoints(approach.path)), approach.goal[2])


def _leavable_grid(
    known: Sequence[Disc],
    ga_xy_m: tuple[float, float] | None,
    drive: DriveParams,
    zones: Sequence[Disc],
    start: Pose,
    leave_m: float,
) -> OccupancyGrid:
    """The known objects grown by the approach disc (the drive's own), and ``zones`` (areas to
    keep off, not obstacles) freed within ``leave_m`` of the start so the robot can leave them
    (0: as they are; survey_approach frees its own start cell)."""
    grid = occupancy(known, ga_xy_m, drive, (), drive.approach_radius_m)
    if not zones:
        return grid
    avoid = occupancy([], None, drive, zones, drive.approach_radius_m)
    if leave_m > 0.0:
        avoid = free_start(avoid, start, leave_m)
    return OccupancyGrid(grid.spec, grid.occupied | avoid.occupied)


class Wait(Enum):
    """What the observation waits for."""

    REFERENCE = "reference"  # the frame before the gesture
    POINTING = "pointing"  # the matching PointingDone
    DURING = "during"  # the frame during the gesture
    RAY_TURN = "ray_turn"  # the turn towards where the ray meets the floor (and the back-off)
    RAY_DRIVE = "ray_drive"  # the planned drive to a pose that sees it, when backing off cannot
    RAY_FRAME = "ray_frame"  # the frame of that second look
    RETURN = "return"  # the turn back to the observation heading, then the answer


@dataclass(frozen=True)
class Observe:
    request_id: int
    intent: io.ObserveGesture
    wait: Wait = Wait.REFERENCE
    before: tuple[RgbdFrame, ...] = ()
    before_wire: tuple[CameraFrame, ...] = ()
    first: GestureObservation | None = None  # the first look's result, for the look along the ray
    heading_rad: float = 0.0  # the observation heading to turn back to
    origin_xy_m: tuple[float, float] | None = None  # where it stood before backing off to look
    via_xy_m: tuple[tuple[float, float], ...] = ()  # where it backed straight to before turning
    answer: io.GestureObserved | None = None  # what to answer after turning back
    drive: Drive | None = None  # the drive to a viewing pose (Wait.RAY_DRIVE)
    hidden_xyz_m: tuple[tuple[float, float, float], ...] = ()  # the ray's target stretch no frame showed yet
    kept: GestureObservation | None = None  # the best look along the ray so far, before an extra one
    extra_looks: int = 0  # looks after the second (MAX_EXTRA_LOOKS)

    @property
    def awaits_motion(self) -> bool:
        if self.wait is Wait.RAY_DRIVE:
            return self.drive is not None and self.drive.awaits_motion
        return self.wait in (Wait.RAY_TURN, Wait.RETURN)

    def step(self, event: Event, situation: Situation) -> Step:
        acts = Acts(situation)
        if isinstance(event, Begin):
            acts.capture()
            return acts.step(self)
        if self.wait is Wait.REFERENCE:
            if isinstance(event, CaptureFailed):
                return acts.step(None, self._failed("no_gesture_seen", f"world: {event.reason}"))
            if isinstance(event, Captured):
                return acts.step(replace(self, wait=Wait.POINTING, before=(event.frame,), before_wire=(event.wire,)))
        elif self.wait is Wait.POINTING:
            if isinstance(event, Pointed) and self._is_ours(event):
                acts.capture()
                return acts.step(replace(self, wait=Wait.DURING))
        elif self.wait is Wait.DURING:
            if isinstance(event, CaptureFailed):
                return acts.step(None, self._failed("no_gesture_seen", f"world: {event.reason}"))
            if isinstance(event, Captured):
                return self._observe(event, acts)
        elif self.wait is Wait.RAY_TURN:
            if isinstance(event, MotionEnded):
                if event.status == "arrived":
                    acts.capture()
                    return acts.step(replace(self, wait=Wait.RAY_FRAME))
                if event.status == "blocked":
                    acts.touched(event.contact)
                detail = f"turning to look along the ray: {event.status}"
                return self._turn_back(self._failed("target_not_in_view", detail), acts)
        elif self.wait is Wait.RAY_DRIVE:
            assert self.drive is not None  # set with the wait
            return self._driven(self.drive.step(event, acts), acts)
        elif self.wait is Wait.RAY_FRAME:
            if isinstance(event, CaptureFailed):
                return acts.step(None, self._failed("target_not_in_view", f"world: {event.reason}"))
            if isinstance(event, Captured):
                return self._look_along_ray(event.frame, acts)
        elif self.wait is Wait.RETURN and isinstance(event, MotionEnded):
            if event.status == "blocked":
                acts.touched(event.contact)
            return acts.step(None, self.answer)
        return acts.step(self)

    def _is_ours(self, event: Pointed) -> bool:
        message, intent = event.message, self.intent
        return message.header.sender == intent.gesturer_id and (message.round, message.attempt) == (
            intent.round,
            intent.attempt,
        )

    def _failed(self, reason: ObservationFailure, detail: str) -> io.GestureObserved:
        return io.GestureObserved(self.request_id, False, reason, detail=detail)

    def _observe(self, during: Captured, acts: Acts) -> Step:
        situation, intent = acts.situation, self.intent
        ga = situation.pose_of(intent.gesturer_id)
        if ga is None:
            return acts.step(None, self._failed("no_gesture_seen", "no positioning pose of the gesturer"))
        params = acts.resources.perception
        frame = during.frame
        result = observe_gesture(
            list(self.before), [frame], ga, params, situation.rng("gesture"), self.intent.set_aside_xy_m
        )
        acts.remember(result, frame)
        cloud = frame_to_cloud(
            frame, params.min_range_m, params.max_range_m, params.stride_px(frame.intrinsics.width_px)
        )
        acts.show(CloudSeen(cloud.points_m, cloud.rgb))
        success = result.outcome is ObservationOutcome.SUCCESS
        acts.show(
            DecisionInput(
                "gesture",
                intent.symbol,
                ga,
                self.before_wire,
                during.wire,
                result.outcome.value,
                result.target.centroid_m if success and result.target is not None else None,
                intent.round,
                intent.attempt,
                intent.set_aside_xy_m,
            )
        )
        this = replace(self, hidden_xyz_m=self._hidden_in(result, frame, acts))
        if result.outcome is ObservationOutcome.TARGET_NOT_IN_VIEW:
            turned = this._turn_along_ray(result, acts, "no candidate in view")
            if turned is not None:
                return acts.step(turned)
        elif this._doubtful(result, acts):
            assert result.selection is not None and result.target is not None  # a success has both
            angle_deg = math.degrees(result.selection.angle_rad)
            doubt = f"the candidate {angle_deg:.1f} deg off it, {len(this.hidden_xyz_m)} points of its stretch unseen"
            turned = this._turn_along_ray(result, acts, doubt, beyond_m=result.target.centroid_m)
            me = situation.me
            if turned is None and this.hidden_xyz_m and me is not None:  # behind something: no turn shows it
                watching = replace(this, first=result, heading_rad=me.yaw_rad)
                turned = watching._look_again(result, this.hidden_xyz_m, doubt, acts)
            if turned is not None:
                return acts.step(turned)
        return acts.step(None, self._conclude(result, "", acts))

    def _hidden_in(
        self, result: GestureObservation, frame: RgbdFrame, acts: Acts
    ) -> tuple[tuple[float, float, float], ...]:
        """The points of the ray's target stretch (``target_stretch_xyz_m``), and of its floor
        track a pointing error farther (``beyond_floor_xyz_m``, one standard deviation of the
        selection's vMF, 1 / sqrt(kappa)), that ``frame`` did not show (perception.visibility:
        out of the image or the depth range, or behind something nearer); () without a ray
        that meets the floor."""
        ray = result.detection.ray
        floor = None if ray is None else ray_floor_point(ray)
        if ray is None or floor is None:
            return ()
        spread_rad = 1.0 / math.sqrt(acts.resources.perception.selection.kappa)
        stretch = [*target_stretch_xyz_m(ray, floor), *beyond_floor_xyz_m(ray, floor, spread_rad)]
        return self._still_hidden(stretch, frame, acts)

    @staticmethod
    def _still_hidden(
        points: Sequence[tuple[float, float, float]], frame: RgbdFrame, acts: Acts
    ) -> tuple[tuple[float, float, float], ...]:
        """``points`` that ``frame`` did not show, each with the floor under it: an object
        standing there is only segmented with its foot in the image (occluders seed 4: the
        car's top was in the second look's image and its foot below it; the car was no
        candidate and the stretch counted as shown)."""
        params = acts.resources.perception
        feet = [(x, y, 0.0) for x, y, _ in points]
        shown = points_shown(frame, [*points, *feet], params.min_range_m, params.max_range_m)
        both = shown[: len(points)] & shown[len(points) :]
        return tuple(p for p, seen in zip(points, both) if not seen)

    def _doubtful(self, result: GestureObservation, acts: Acts) -> bool:
        """A success whose candidate lies more than ``ray_doubt_rad`` off the ray while part of
        the ray's target stretch was not shown (``hidden_xyz_m``: out of view, or behind
        something) or where the ray meets the floor is out of the current view: what the arm
        pointed at may lie there, unseen."""
        me, ray = acts.situation.me, result.detection.ray
        if result.outcome is not ObservationOutcome.SUCCESS or result.selection is None or me is None or ray is None:
            return False
        if result.selection.angle_rad <= acts.params.ray_doubt_rad:
            return False
        if self.hidden_xyz_m:
            return True
        floor = ray_floor_point(ray)
        if floor is None:
            return False
        point = (float(floor[0]), float(floor[1]), TARGET_LOOK_HEIGHT_M)
        return view_problem(acts.resources.drive.view, (me.x_m, me.y_m, me.yaw_rad), point) is not None

    def _turn_along_ray(
        self,
        result: GestureObservation,
        acts: Acts,
        why: str = "no candidate in view",
        beyond_m: np.ndarray | None = None,
    ) -> Observe | None:
        """Turn towards the ray's target stretch (``target_stretch_xyz_m``: from where it comes
        down to an object centre's height to where it meets the floor), if that is off the
        current heading, and back straight off while part of it lies in the camera's near blind
        zone (view.stretch_viewing_move, as far as the room and what it knows allow; when that
        is not far enough, a planned drive, ``_drive_to_look``); None when neither would change
        the view. With ``beyond_m`` (a candidate's centre, world frame: a doubtful
        success) the look wants in view what the first view did not show of that stretch,
        wherever along it (occluders seed 4: the target lay between the candidate's foot and
        the floor point, and a look at the floor point 0.5 m farther left it outside the view;
        in a later run a look at the one point halfway between, 0.35 m back, still left the
        target 0.8 m from the base below the image). The log names the point halfway between
        the candidate's foot and the floor point."""
        me = acts.situation.me
        ray = result.detection.ray
        floor = None if ray is None else ray_floor_point(ray)
        if me is None or floor is None or ray is None:
            return None
        pose = (me.x_m, me.y_m, me.yaw_rad)
        drive = acts.resources.drive
        stretch = target_stretch_xyz_m(ray, floor)
        aim = floor
        if beyond_m is not None:
            foot_m = float(np.dot(np.asarray(beyond_m) - ray.origin_m, ray.direction))
            floor_m = float(np.dot(floor - ray.origin_m, ray.direction))
            if 0.0 < foot_m < floor_m:
                aim = ray.origin_m + 0.5 * (foot_m + floor_m) * ray.direction
            stretch = _unseen_from(drive.view, pose, stretch) or [(float(aim[0]), float(aim[1]), TARGET_LOOK_HEIGHT_M)]
        move = stretch_viewing_move(drive.view, pose, stretch)
        ga = acts.situation.pose_of(self.intent.gesturer_id)
        keep_off = list(acts.obstacles.known)
        if ga is not None:
            keep_off.append(Disc(ga.x_m, ga.y_m, drive.gesturer_radius_m))
        turns = abs(math.remainder(move.yaw_rad - me.yaw_rad, math.tau)) >= acts.params.ray_look_min_turn_rad
        via: tuple[tuple[float, float], ...] = ()
        if turns:
            hazards = turn_hazards(ray, floor, acts.obstacles.floor, acts.obstacles.known)
            if not sweep_clear(pose[:2], hazards, drive.footprint_radius_m):
                c, s = math.cos(me.yaw_rad), math.sin(me.yaw_rad)
                behind = [h for h in hazards if (h.x_m - me.x_m) * c + (h.y_m - me.y_m) * s < 0.0]
                room = room_to_back_m(pose, me.yaw_rad, [*keep_off, *behind], drive)
                clear_m = clear_to_turn_m(pose, hazards, drive.footprint_radius_m, room)
                if clear_m is not None and clear_m > 0.0:
                    via = ((me.x_m - clear_m * math.cos(me.yaw_rad), me.y_m - clear_m * math.sin(me.yaw_rad)),)
                    pose = (*via[0], me.yaw_rad)
                    move = stretch_viewing_move(drive.view, pose, stretch)
        back_m = min(move.back_m, room_to_back_m(pose, move.yaw_rad, keep_off, drive))
        if move.back_m > back_m:
            end = (pose[0] - back_m * math.cos(move.yaw_rad), pose[1] - back_m * math.sin(move.yaw_rad), move.yaw_rad)
            if any(view_problem(drive.view, end, p) is not None for p in stretch):
                driven = self._drive_to_look(result, ray, floor, acts, why)
                if driven is not None:
                    return driven
        backs = back_m >= acts.params.min_back_away_m
        if not (turns or backs):
            return None
        intent = self.intent
        how = f"backing off {back_m:.2f} m (the near blind zone) to look" if backs else "turning to look"
        if via:
            how = (
                f"backing straight {math.dist(via[0], (me.x_m, me.y_m)):.2f} m (clear of the ray's low stretch), {how}"
            )
        acts.say(
            LogLevel.INFO,
            f"gesture round {intent.round} attempt {intent.attempt}: ray seen, {why}; "
            f"{how} {'along it' if beyond_m is not None else 'where it meets the floor'} "
            f"({aim[0]:.2f}, {aim[1]:.2f})",
        )
        if backs:
            behind = (pose[0] - back_m * math.cos(move.yaw_rad), pose[1] - back_m * math.sin(move.yaw_rad))
            acts.move((*via, behind), move.yaw_rad, reverse=True)
        elif via:
            acts.move(via, move.yaw_rad, reverse=True)
        else:
            acts.move((), move.yaw_rad)
        return replace(
            self,
            wait=Wait.RAY_TURN,
            first=result,
            heading_rad=me.yaw_rad,
            origin_xy_m=(me.x_m, me.y_m) if backs or via else None,
            via_xy_m=via if backs else (),
        )

    def _drive_to_look(
        self, result: GestureObservation, ray: PointingRay, floor: np.ndarray, acts: Acts, why: str
    ) -> Observe | None:
        """When backing straight off stops short of showing where the ray meets the floor (a
        wall or an object behind the base: multi-task seed 4 backed 0.05-0.15 m nine times
        and never saw the floor point), a planned drive to a pose that sees the ray's low
        stretch (RayViewRoute); None when there is no such pose (the look then backs off what
        it can, as before)."""
        me = acts.situation.me
        assert me is not None  # checked by the caller
        track = tuple((float(x), float(y)) for x, y in low_track_xy_m(ray, floor))
        look = tuple((x, y) for x, y, _ in target_stretch_xyz_m(ray, floor))
        drive = Drive(RayViewRoute(track, self.intent.gesturer_id, look)).begin(acts)
        intent = self.intent
        where = f"({floor[0]:.2f}, {floor[1]:.2f})"
        if isinstance(drive, DriveFailed):
            acts.say(
                LogLevel.INFO,
                f"gesture round {intent.round} attempt {intent.attempt}: backing off cannot show where the ray "
                f"meets the floor {where} and {drive.reason}",
            )
            return None
        acts.say(
            LogLevel.INFO,
            f"gesture round {intent.round} attempt {intent.attempt}: ray seen, {why}; backing off cannot show "
            f"where it meets the floor {where}: driving to a pose that sees it",
        )
        state = replace(
            self, wait=Wait.RAY_DRIVE, drive=None, first=result, heading_rad=me.yaw_rad, origin_xy_m=(me.x_m, me.y_m)
        )
        return state._driven_state(drive, acts)

    def _driven_state(self, drive: Drive | Arrived | DriveFailed, acts: Acts) -> Observe:
        """After a step of the drive to the viewing pose: on, or the look, or (failed) the way
        back to the observation pose, retracing the route driven."""
        if isinstance(drive, Drive):
            return replace(self, drive=drive)
        me = acts.situation.me
        way: list[tuple[float, float]] = list(self.via_xy_m)  # how it came to where this drive began
        if self.drive is not None and self.drive.route_points and self.origin_xy_m is not None:
            start = (self.drive.route_start[0], self.drive.route_start[1])
            if math.dist(start, self.origin_xy_m) > 0.05:
                way.append(start)
            way.extend(self.drive.route_points[:-1])
        this = replace(self, drive=None, via_xy_m=tuple(way))
        if me is not None and self.origin_xy_m is not None and math.dist((me.x_m, me.y_m), self.origin_xy_m) < 0.05:
            this = replace(this, origin_xy_m=None, via_xy_m=())
        if isinstance(drive, DriveFailed):
            if self.kept is not None:  # an extra look: the best of the earlier ones stands
                why = f"driving to look along the ray again: {drive.reason}; the earlier look's choice kept"
                acts.say(LogLevel.INFO, why)
                return replace(this, wait=Wait.RETURN, answer=self._conclude(self.kept, "", acts))._returning(acts)
            observed = self._failed("target_not_in_view", f"driving to look along the ray: {drive.reason}")
            return replace(this, wait=Wait.RETURN, answer=observed)._returning(acts)
        acts.capture()
        return replace(this, wait=Wait.RAY_FRAME)

    def _driven(self, drive: Drive | Arrived | DriveFailed, acts: Acts) -> Step:
        state = self._driven_state(drive, acts)
        return acts.step(state)

    def _returning(self, acts: Acts) -> Observe:
        """The move back to the observation pose (as ``_turn_back``), answering ``answer`` after it."""
        way = () if self.origin_xy_m is None else (*reversed(self.via_xy_m), self.origin_xy_m)
        acts.move(way, self.heading_rad)
        return self

    def _look_along_ray(self, frame: RgbdFrame, acts: Acts) -> Step:
        """The second look; on failure turn back to the observation heading first."""
        situation = acts.situation
        assert self.first is not None  # the first look is kept while the second is under way
        result = look_along_ray(
            self.first,
            frame,
            situation.gesturer,
            acts.resources.perception,
            situation.rng("ray_look"),
            self.intent.set_aside_xy_m,
        )
        acts.remember(result, frame)
        earlier = self.kept or self.first
        # An earlier look's best, selected or ambiguous, nearer the ray than this one's stands:
        # demo-like seed 25 (seeds 24-47), the second look was ambiguous between objects near the
        # ray, the extra one saw neither and took a ball 6 deg off it.
        keep = _has_best(earlier) and not _nearer_the_ray(result, earlier)
        choice = earlier if keep else result
        hidden = self._still_hidden(self.hidden_xyz_m, frame, acts)
        name = "second look along the ray" if self.extra_looks == 0 else "another look along the ray"
        if hidden and self.extra_looks < MAX_EXTRA_LOOKS and self._off_the_ray(choice, acts):
            again = self._look_again(choice, hidden, f"{name}: {result.outcome.value}", acts)
            if again is not None:
                return acts.step(again)
        if keep:
            acts.say(LogLevel.INFO, f"{name}: {result.outcome.value}; the earlier look's choice kept")
            kept = self._conclude(earlier, "", acts)
            return acts.step(None, kept) if kept.success else self._turn_back(kept, acts)
        observed = self._conclude(result, f"{name}: ", acts)
        if observed.success:
            return acts.step(None, observed)
        return self._turn_back(observed, acts)

    def _off_the_ray(self, choice: GestureObservation, acts: Acts) -> bool:
        """Whether a look's choice leaves room for the pointed-at object elsewhere: none, or
        one more than ``ray_doubt_rad`` off the ray."""
        selection = choice.selection
        if choice.outcome is not ObservationOutcome.SUCCESS or selection is None:
            return True
        return selection.angle_rad > acts.params.ray_doubt_rad

    def _look_again(
        self,
        choice: GestureObservation,
        hidden: tuple[tuple[float, float, float], ...],
        why: str,
        acts: Acts,
    ) -> Observe | None:
        """A planned drive to a pose that shows the stretch of the ray no look has shown
        (``hidden``: out of view, or behind something: occluders seed 6, the target stood
        behind a 0.3 m box and the look took a duck 12 deg off the ray), away from where it
        looked from; the way driven is kept to come back by (``_driven_state``). None when
        there is no such pose: the looks so far decide."""
        me, ray = acts.situation.me, self.first.detection.ray if self.first is not None else None
        floor = None if ray is None else ray_floor_point(ray)
        if me is None or ray is None or floor is None:
            return None
        track = tuple((float(x), float(y)) for x, y in low_track_xy_m(ray, floor))
        looked = tuple(p for p in (self.origin_xy_m, (me.x_m, me.y_m)) if p is not None)
        route = RayViewRoute(track, self.intent.gesturer_id, tuple((x, y) for x, y, _ in hidden), looked, thorough=True)
        drive = Drive(route).begin(acts)
        intent = self.intent
        if isinstance(drive, DriveFailed):
            acts.say(LogLevel.INFO, f"gesture round {intent.round} attempt {intent.attempt}: {why}; {drive.reason}")
            return None
        acts.say(
            LogLevel.INFO,
            f"gesture round {intent.round} attempt {intent.attempt}: {why}; {len(hidden)} points of the ray's "
            "stretch still hidden: driving to a pose that shows them",
        )
        state = replace(
            self,
            wait=Wait.RAY_DRIVE,
            drive=None,
            hidden_xyz_m=hidden,
            kept=choice if _has_best(choice) else self.kept,
            extra_looks=self.extra_looks + 1,
        )
        if state.origin_xy_m is None:  # it only turned so far: the observation pose is here
            state = replace(state, origin_xy_m=(me.x_m, me.y_m), via_xy_m=())
        return state._driven_state(drive, acts)

    def _turn_back(self, observed: io.GestureObserved, acts: Acts) -> Step:
        """Back to the observation pose (it came straight, or by a planned route, from there:
        the way is free)."""
        return acts.step(replace(self, wait=Wait.RETURN, answer=observed)._returning(acts))

    def _conclude(self, result: GestureObservation, prefix: str, acts: Acts) -> io.GestureObserved:
        """Show, log and answer a gesture observation's outcome (and its model on success)."""
        intent = self.intent
        success = result.outcome is ObservationOutcome.SUCCESS
        decisive = acts.params.decisive_probability
        undecided = (
            success
            and intent.after_ambiguous
            and result.selection is not None
            and result.selection.probability < decisive
        )
        success = success and not undecided
        ray = None if result.detection.ray is None else (result.detection.ray.origin_m, result.detection.ray.direction)
        label = f"{intent.symbol} (round {intent.round}, attempt {intent.attempt})"
        index = result.selection.index if success and result.selection is not None else None
        acts.show(CandidatesSeen("gesture", result.objects, index, ray, label))
        outcome = result.outcome.value
        if undecided:
            outcome = f"ambiguous (an earlier attempt of this round was, and P is below {decisive:.2f})"
        detail = (
            f"{prefix}{outcome}; seen in {result.frames_seen}/{result.frames_total} frames, "
            f"confidence {result.detection.confidence:.2f}"
        )
        if result.selection is not None:
            sel = result.selection
            detail += (
                f", P {sel.probability:.2f} at {math.degrees(sel.angle_rad):.1f} deg, runner-up P "
                f"{sel.runner_up_probability:.2f}; {len(result.objects)} candidates"
            )
            aside = int(np.count_nonzero(~sel.eligible))
            if aside:
                detail += f" ({aside} set aside: put down in this task)"
            if result.detection.ray is not None:
                origin, direction = result.detection.ray.origin_m, result.detection.ray.direction
                detail += (
                    f"; ray from ({origin[0]:.2f}, {origin[1]:.2f}, {origin[2]:.2f}) towards "
                    f"({direction[0]:.2f}, {direction[1]:.2f}, {direction[2]:.2f}); candidates at "
                    + ", ".join(f"({c.centroid_m[0]:.2f}, {c.centroid_m[1]:.2f})" for c in result.objects)
                )
        acts.say(LogLevel.INFO, f"gesture round {intent.round} attempt {intent.attempt}: {detail}")
        if undecided:
            return io.GestureObserved(self.request_id, False, "ambiguous", detail=detail)
        if not success:
            failure = cast(ObservationFailure, result.outcome.value)  # every outcome but success is one
            return io.GestureObserved(self.request_id, False, failure, detail=detail)
        assert result.histogram is not None and result.target is not None  # set on success
        bins = int(result.histogram.shape[0])
        model = ModelPayload({"histogram": np.asarray(result.histogram, dtype=np.float64)}, {"bins": bins})
        centre = result.target.centroid_m
        return io.GestureObserved(self.request_id, True, None, model, (float(centre[0]), float(centre[1])), detail)


def _unseen_from(
    view: ViewGeometry, pose: Pose, points_xyz_m: Sequence[tuple[float, float, float]]
) -> list[tuple[float, float, float]]:
    """The points (in their order) the camera at ``pose`` does not see (view.view_problem)."""
    return [p for p in points_xyz_m if view_problem(view, pose, p) is not None]


def _has_best(look: GestureObservation) -> bool:
    """Whether a look has a best candidate (selected, or the best of an ambiguous pick)."""
    return look.selection is not None and look.selection.index is not None


def _nearer_the_ray(second: GestureObservation, first: GestureObservation) -> bool:
    """Whether the second look's best candidate, selected or not (an ambiguous pick reports
    its best), lies nearer the (same) ray than the first look's selection: then the first is
    not kept (occluders seed 5: the second look's best was ambiguous and the first's, 8.6 deg
    off the ray, was kept and wrong); the second look's outcome stands."""
    if second.selection is None or second.selection.index is None or first.selection is None:
        return False
    return second.selection.angle_rad < first.selection.angle_rad
