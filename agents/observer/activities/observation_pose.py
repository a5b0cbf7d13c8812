"""PlanObservation: plan the observation pose for the gesture (eq 13), drive there, face the
gesturer; answer ObservationPoseReached.

``plan_observation_route`` is the one place the observer calls the observation planner (the
Planning core's ``try_plan_observation``): over the obstacles known now, with no-go zones that
keep the observer where its camera can see the gesture, then the pose of the configured
planner (agents/planning/planners.py; by default the eq-13 argmin among the cells from which
the gesturer stays in view), and the final heading turned towards the gesturer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Begin, Captured, CaptureFailed, Event, Resources, Situation, Step
from agents.observer.activities.drive import Arrived, Drive, DriveFailed, NoRoute, Route
from agents.observer.approach import (
    blind_zones,
    cells_keeping_gesturer_in_view,
    grid_spec,
    leavable_occupancy,
    observation_no_go,
    observation_yaw,
    occupancy,
    turn_clear,
)
from agents.observer.obstacles import ObstacleMemory
from agents.observer.telemetry import ObservationPlanned
from agents.planning.candidates import CandidatePose
from agents.planning.detection_gp import Arm
from agents.planning.grid import Disc, OccupancyGrid
from agents.planning.inputs import clamp_into_grid
from agents.planning.lattice import MotionParams, Pose, path_waypoints
from agents.planning.objective import NoPlan
from agents.planning.observation_plan import ObservationParams, ObservationPlan, try_plan_observation
from agents.planning.planners import choose_observation
from agents.runtime.logs import LogLevel

MAX_CRAMPED_POSES = 4  # poses whose final turn is blocked, passed over before fewer zones
UNSEEN_RADIUS_M = 0.4
"""Around a spot from which a whole round saw no arm, the observation pose is not planned
again while the GA stands where it stood (multi-task seeds 8 and 9: the same pose planned
three rounds running, 0 of 9 gestures seen); a cell further is a different view."""
GESTURER_MOVED_M = 0.25
"""A GA farther than this from where it stood for an unseen spot: that spot's view is new."""


def unseen_zones(unseen_from: Sequence[io.UnseenSpot], ga_xy_m: tuple[float, float]) -> list[Disc]:
    """No-go discs round the spots where a whole round saw no arm of the GA standing where it
    stands now (within ``GESTURER_MOVED_M``)."""
    return [
        Disc(spot.observer_xy_m[0], spot.observer_xy_m[1], UNSEEN_RADIUS_M)
        for spot in unseen_from
        if math.dist(spot.gesturer_xy_m, ga_xy_m) <= GESTURER_MOVED_M
    ]


def _arrival_yaw(start: Pose, path: list[Pose]) -> float:
    """The heading the robot arrives with at the end of ``path``: its last leg's (the world
    turns to face each waypoint, then drives straight), the start's without one."""
    points = [(start[0], start[1]), *path_waypoints(path)]
    for (x0, y0), (x1, y1) in zip(reversed(points[:-1]), reversed(points[1:]), strict=True):
        if math.dist((x0, y0), (x1, y1)) > 1e-6:
            return math.atan2(y1 - y0, x1 - x0)
    return start[2]


@dataclass(frozen=True)
class ObservationRoute:
    """The route planner of the drive to the observation pose (drive.RoutePlanner)."""

    intent: io.PlanObservation

    def __call__(self, acts: Acts, obstacles: ObstacleMemory, announce: bool) -> Route | NoRoute:
        situation = acts.situation
        ga, me = situation.pose_of(self.intent.gesturer_id), situation.me
        assert ga is not None and me is not None, "the observation pose is planned from both robots' poses"
        start = (me.x_m, me.y_m, me.yaw_rad)
        began = situation.wall_s()
        planned = plan_observation_route(
            obstacles,
            start,
            (ga.x_m, ga.y_m, ga.yaw_rad),
            self.intent.arm,
            acts.resources,
            MotionParams(
                linear_speed_m_s=situation.linear_speed_m_s, angular_speed_rad_s=situation.angular_speed_rad_s
            ),
            self.intent.unseen_from,
        )
        if isinstance(planned, NoPlan):
            return NoRoute(f"no observation pose: {planned.reason}")
        plan_ms = (situation.wall_s() - began) * 1e3  # for the PlanSummary only, never for behaviour
        if announce:
            best, yaw = planned.best, planned.yaw_rad
            acts.show(
                ObservationPlanned(
                    self.intent.symbol, self.intent.round, planned.plan, best, start, yaw, planned.grid, plan_ms
                )
            )
            acts.say(
                LogLevel.INFO,
                f"observation pose round {self.intent.round}: ({best.x_m:.2f}, {best.y_m:.2f}, "
                f"{math.degrees(yaw):.0f} deg; planner beta {math.degrees(best.yaw_rad):.0f} deg), "
                f"P(D and O) {best.success:.2f}, t_total {best.t_total_s:.1f} s",
            )
        return Route(tuple(path_waypoints(planned.path)), planned.yaw_rad)


@dataclass(frozen=True)
class PlannedObservation:
    """The planner's maps (``plan``), the chosen cell (``best``, its ``path``), the final
    heading (``yaw_rad``) and the occupancy it was planned over."""

    plan: ObservationPlan
    best: CandidatePose
    path: list[Pose]
    yaw_rad: float
    grid: OccupancyGrid


def plan_observation_route(
    obstacles: ObstacleMemory,
    start: Pose,
    ga_pose: Pose,
    arm: Arm,
    resources: Resources,
    motion: MotionParams,
    unseen_from: Sequence[io.UnseenSpot] = (),
) -> PlannedObservation | NoPlan:
    """Eq 13 from ``start`` over the obstacles known now. Standing inside a no-go zone, the
    robot may leave it; if that leaves no plan, fewer zones: the blind zones around the
    objects the gesturer may point at and the minimum distance to the gesturer first, then
    that distance only, then none; and fewer zones too while every pose chosen would sweep
    the base into a known object on its final turn (``approach.turn_clear``: only cells freed
    for leaving lie so close to one), the first such plan when every relaxation gives one. A start just outside
    the grid of centre positions (the room shrunk by the footprint; the positioning is noisy)
    plans from the nearest cell. ``unseen_from``: spots where a whole round saw no arm; while
    the GA stands where it stood for one, a zone round it goes with the minimum distance to the
    GA (``unseen_zones``).

    Cells with P(D and O) at most LOW_WATCH_SUCCESS are left out first (the planner's
    ``min_success``), and only when that leaves no plan at all are they planned over: the
    expected-time objective (eq 13) prices a failed attempt at t_rest, a few seconds of motion,
    while a round not seen costs three attempts and a relocation, so it chose the start at
    P 0.01-0.06 over poses of P 0.45-0.5 a few metres away (similar-colour seed 11; multi-task
    seed 21 of the later seeds, P 0.11-0.19 against 0.7): 0 of 9 gestures seen."""
    drive = resources.drive
    sx, sy = clamp_into_grid(grid_spec(drive), start[0], start[1])  # a noisy pose at the room's edge
    start = (sx, sy, start[2])
    objects = list(obstacles.known)
    ga_xy = (ga_pose[0], ga_pose[1])
    near_ga = [observation_no_go(ga_xy, drive), *unseen_zones(unseen_from, ga_xy)]
    all_zones = blind_zones(obstacles.objects, drive) + near_ga  # nobody points at a wall
    nothing: list[Disc] = []
    levels = ((all_zones, 0.25), (all_zones, drive.blind_radius_m), (near_ga, drive.blind_radius_m), (nothing, 0.25))
    planned: PlannedObservation | NoPlan = NoPlan("no plan")
    for min_success in (LOW_WATCH_SUCCESS, 0.0):
        planned = _ObservationTask(objects, ga_pose, near_ga, arm, resources, motion, start, min_success).plan_over(
            levels
        )
        if isinstance(planned, PlannedObservation):
            break
    return planned


LOW_WATCH_SUCCESS = 0.2
"""P(D and O) (eq 9) at or below which a cell is not watched from while another is: about the
lowest sixth of the poses planned in the campaigns of 24 Dec 2026 (3282 plans: p10 0.11, p25
0.23, median 0.32)."""


@dataclass(frozen=True)
class _ObservationTask:
    """The inputs of one observation-pose plan, for planning it over several zone sets."""

    objects: list[Disc]
    ga_pose: Pose
    near_ga: list[Disc]
    arm: Arm
    resources: Resources
    motion: MotionParams
    start: Pose
    min_success: float = 0.0

    def plan_over(self, levels: Sequence[tuple[list[Disc], float]]) -> PlannedObservation | NoPlan:
        """The first level (zones, how far from the start they are freed for leaving) that
        gives a pose whose final turn is clear; else the first cramped pose; else NoPlan."""
        drive, objects, near_ga, start = self.resources.drive, self.objects, self.near_ga, self.start
        ga_xy = (self.ga_pose[0], self.ga_pose[1])
        problem = ""
        cramped: list[PlannedObservation] = []  # plans whose final turn would touch a known object
        solid = (*drive.static_obstacles, *objects)
        for zones, leave_m in levels:
            grid = leavable_occupancy(objects, ga_xy, drive, zones, start, leave_m)
            # Cells freed for leaving the GA's zones are a way out, never a goal: multi-task seeds
            # 1, 3 and 5 planned the start 0.57-0.73 m from the GA (inside its 0.85 m zone) round
            # after round and saw no gesture in 21 attempts. (A start in an object's blind zone
            # stays a goal: the object is not the gesturer, demo-like seed 2 watched from there.)
            goal_ok = ~occupancy([], ga_xy, drive, near_ga if zones else []).occupied
            plan = try_plan_observation(
                grid,
                start,
                self.ga_pose,
                self.arm,
                self.resources.detection_model,
                self.resources.fov_table,
                ObservationParams(motion=self.motion, min_success=self.min_success),
            )
            if isinstance(plan, NoPlan):
                problem = plan.reason
                continue
            x_m, y_m = plan.spec.cell_centers_m()
            in_view = cells_keeping_gesturer_in_view(x_m, y_m, plan.final_yaw_rad, ga_xy, drive.max_view_offset_rad)
            if drive.observation_planner != "stay":
                reachable_goals = goal_ok & np.isfinite(plan.t_total_s)
                if not reachable_goals.any():
                    problem = "every reachable cell lies in the gesturer's zones"
                    continue
                in_view = in_view & goal_ok if (in_view & reachable_goals).any() else reachable_goals
            # The pose ends in a turn to face the gesturer. Where the grid was freed for leaving
            # (the start, next to what it touched) that turn may sweep the base's corners into
            # what is there (measured: the start next to a remembered contact planned three rounds
            # running, each final turn blocked): the next best pose then, a few times, then fewer
            # zones; the first such plan only if no relaxation gives a pose it can turn in.
            for _ in range(MAX_CRAMPED_POSES):
                best, path = choose_observation(plan, drive.observation_planner, in_view)
                cell = plan.spec.cells_of(np.array(best.x_m), np.array(best.y_m))
                if drive.observation_planner != "stay" and not goal_ok[int(cell[0]), int(cell[1])]:
                    break  # the planner's own optimum, in a cell freed for leaving: fewer zones
                yaw = observation_yaw((best.x_m, best.y_m), ga_xy, best.yaw_rad, drive.max_gesturer_offset_rad)
                planned = PlannedObservation(plan, best, path, yaw, grid)
                if turn_clear((best.x_m, best.y_m, _arrival_yaw(start, path)), yaw, solid, drive):
                    return planned
                cramped.append(planned)
                in_view = in_view.copy()
                in_view[int(cell[0]), int(cell[1])] = False
                if not (in_view & np.isfinite(plan.t_total_s)).any():
                    break
        return cramped[0] if cramped else NoPlan(problem)


@dataclass(frozen=True)
class Relocate:
    """The PlanObservation activity: a first look (with the gesturer's pose from the positioning
    system), then the drive."""

    request_id: int
    intent: io.PlanObservation
    drive: Drive | None = None

    @property
    def awaits_motion(self) -> bool:
        return self.drive is not None and self.drive.awaits_motion

    def step(self, event: Event, situation: Situation) -> Step:
        acts = Acts(situation)
        if isinstance(event, Begin):
            missing = next(
                (agent for agent in (self.intent.gesturer_id, situation.agent_id) if situation.pose_of(agent) is None),
                None,
            )
            if missing is not None:
                return acts.step(None, self._reached(False, f"no positioning pose of {missing}"))
            acts.capture()
            return acts.step(self)
        if self.drive is None:  # the first look
            if isinstance(event, CaptureFailed):
                return acts.step(None, self._reached(False, f"world: {event.reason}"))
            if not isinstance(event, Captured):
                return acts.step(self)
            acts.look(event.frame, situation.pose_of(self.intent.gesturer_id))
            return self._then(Drive(ObservationRoute(self.intent)).begin(acts), acts)
        return self._then(self.drive.step(event, acts), acts)

    def _then(self, drive: Drive | Arrived | DriveFailed, acts: Acts) -> Step:
        if isinstance(drive, Arrived):
            return acts.step(None, self._reached(True, situation=acts.situation))
        if isinstance(drive, DriveFailed):
            return acts.step(None, self._reached(False, drive.reason))
        return acts.step(replace(self, drive=drive))

    def _reached(
        self, success: bool, reason: str = "", situation: Situation | None = None
    ) -> io.ObservationPoseReached:
        """The answer; on arrival with where both robots stand (the policy's ``spot``)."""
        spot = None
        if situation is not None:
            me, ga = situation.me, situation.pose_of(self.intent.gesturer_id)
            if me is not None and ga is not None:
                spot = io.UnseenSpot((me.x_m, me.y_m), (ga.x_m, ga.y_m))
        return io.ObservationPoseReached(self.request_id, success, reason, spot)
