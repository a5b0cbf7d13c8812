"""PickUp: drive to the object and ask the world to pick it; answer PickDone (P-6.4).

Without a known position the object is first found by its stored models (detect.Scan). The
approach pose is the quickest reachable one at a pick distance with the object in the
gripper's cone, where the base touches no known object and from which no other known object
would be picked instead (approach.pick_approach). The world picks the nearest object in that
cone, and the camera cannot see the cone from the pick pose (the near blind zone): so when
part of it has never been seen (floor_seen.py), where an object nobody saw would be picked
instead, the observer first looks at it from farther away (approach.survey_approach), up to
``max_pick_surveys`` times, and plans the pick again with what it saw. A pick pose in a pocket
may leave no room to turn round: the base then backs out the way it came, to where it can,
before it answers (``back_out_m``), so that whatever comes next starts from there. The node
never judges whether it picked the right object: that is for truth (P-9.2).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities.base import (
    Acts,
    Begin,
    Captured,
    CaptureFailed,
    Event,
    MotionEnded,
    PickAnswered,
    Situation,
    Step,
)
from agents.observer.activities.detect import Found, NotFound, Scan, ScanFailed, start_scan
from agents.observer.activities.drive import ROOM_STEP_M, Arrived, Drive, DriveFailed, NoRoute, Route, box_clear_at
from agents.observer.approach import (
    CONE_SPARE_RAD,
    REACH_SPARE_M,
    Approach,
    DriveParams,
    NoApproach,
    occupancy,
    pick_approach,
    room_to_back_m,
    survey_approach,
    turn_clear,
)
from agents.observer.box_route import box_pick_approach
from agents.observer.floor_seen import ConeCheck, pick_region_points, unseen_places
from agents.observer.obstacles import ObstacleMemory
from agents.planning.grid import Disc, OccupancyGrid
from agents.planning.lattice import MotionParams, Pose, path_waypoints
from agents.runtime.logs import LogLevel
from protocol.messages.geometry import PlanarPose

if TYPE_CHECKING:  # put_down drives with this module's PickRoute: imported where used
    from agents.observer.activities.put_down import PutDown

TARGET_CLEARANCE_M = 0.15  # remembered obstacles this close to the target are the target
PICK_LEG_M = 0.6  # the longest straight final leg into a pick pose (approach.pick_approach)
CONE_SEEN_NOW = "the gripper's cone is seen now (or there is no pick pose)"


@dataclass(frozen=True)
class PickPlan:
    """A pick pose planned over what is known (or why there is none), with what it was planned
    over: the other objects, the target's disc, what is known to stand somewhere (``known``:
    those and the gesturer; ``free`` adds the observer's own footprint) and the grid."""

    approach: Approach | NoApproach
    others: tuple[Disc, ...]
    target: Disc
    known: tuple[Disc, ...]
    free: tuple[Disc, ...]
    motion: MotionParams
    grid: OccupancyGrid
    left_out: int = 0
    """remembered obstacles the plan drove over (only this task's, or the newest view's, kept)"""


def unseen_in_cone(
    goal: Pose, d_target_m: float, obstacles: ObstacleMemory, known: Sequence[Disc], drive: DriveParams
) -> np.ndarray:
    """(N, 2): the places where an object nobody saw could stand and be picked instead of the
    target (at ``d_target_m``) from ``goal``, in the gripper's cone, or be hit by the base
    standing and turning there (its half diagonal plus the safety margin)."""
    points = pick_region_points(
        goal,
        d_target_m,
        drive.pick_reach_m[0],
        drive.pick_half_angle_rad,
        REACH_SPARE_M,
        CONE_SPARE_RAD,
        drive.footprint_radius_m + drive.safety_margin_m,
    )
    return unseen_places(points, obstacles.floor, known)


def plan_pick(acts: Acts, obstacles: ObstacleMemory, target: tuple[float, float]) -> PickPlan:
    """The pick pose from here over ``obstacles``, preferring one whose cone has been seen."""
    situation = acts.situation
    me, ga, drive = situation.me, situation.gesturer, acts.resources.drive
    assert me is not None, "a pick is planned from the observer's pose"
    target_zone = Disc(target[0], target[1], drive.pick_distance_m[0] - 0.1)
    motion = MotionParams(
        linear_speed_m_s=situation.linear_speed_m_s, angular_speed_rad_s=situation.angular_speed_rad_s
    )
    gesturer = () if ga is None else (Disc(ga.x_m, ga.y_m, drive.gesturer_radius_m + drive.safety_margin_m),)
    # Everything remembered first; if that leaves no way, the base may drive over what was
    # remembered before this task, keeping what this task's views showed and what it touched,
    # and then over all but the newest view and the contacts: older memories may be objects
    # the experimenter moved away from the camera's blind zone (or a view's mistake), and a
    # drive into a real one is blocked by the world and remembered as a contact, so the next
    # plan goes round it. (Keeping only the newest view at once drove over a duck seen in the
    # same task, then blocked on it: multi-task seed 43.) But every object remembered still
    # counts as one that would be picked instead (clutter seed 35: with the newest view
    # empty, the second plan knew of no neighbour and picked the block 0.39 m in front of the
    # car where the first had found no pose).
    plan: PickPlan | None = None
    neighbours = tuple(d for d in obstacles.known if math.dist((d.x_m, d.y_m), target) > TARGET_CLEARANCE_M)
    this_task = tuple(dict.fromkeys((*obstacles.this_task, *obstacles.latest_view, *obstacles.contacts)))
    newest = tuple(dict.fromkeys((*obstacles.latest_view, *obstacles.contacts)))
    passes = {frozenset(memory): memory for memory in (newest, this_task, obstacles.known)}  # each set once
    for remembered in reversed(passes.values()):
        others = tuple(d for d in remembered if math.dist((d.x_m, d.y_m), target) > TARGET_CLEARANCE_M)
        # the target's own extent from its centre, for the base's box (what was remembered of it)
        target_radius_m = max(
            (
                math.dist((d.x_m, d.y_m), target) + d.radius_m
                for d in remembered
                if math.dist((d.x_m, d.y_m), target) <= TARGET_CLEARANCE_M and d not in obstacles.large
            ),
            default=drive.min_object_radius_m,
        )
        target_disc = Disc(target[0], target[1], target_radius_m)
        known = (*neighbours, target_disc, *gesturer)
        # where it stands nothing else can: its own footprint is not an unseen place
        free = (*known, Disc(me.x_m, me.y_m, drive.footprint_radius_m))
        grid = occupancy(
            others, None if ga is None else (ga.x_m, ga.y_m), drive, [target_zone], drive.approach_radius_m
        )

        far_m = drive.pick_distance_m[1]
        cone = ConeCheck.build(
            obstacles.floor,
            free,
            target,
            far_m + PICK_LEG_M + far_m + REACH_SPARE_M,
            far_m,
            drive.pick_reach_m[0],
            drive.pick_half_angle_rad,
            REACH_SPARE_M,
            CONE_SPARE_RAD,
            drive.footprint_radius_m + drive.safety_margin_m,
        )
        approach = pick_approach(
            grid,
            (me.x_m, me.y_m, me.yaw_rad),
            target,
            drive,
            motion,
            others,
            target_radius_m=target_radius_m,
            max_final_leg_m=PICK_LEG_M,
            region_clear=cone.clear,
            neighbours=neighbours,
        )
        if isinstance(approach, NoApproach) and approach.constraint == "route":
            # the disc it turns in has no way there: the base as a box may still drive through
            body = () if ga is None else (Disc(ga.x_m, ga.y_m, drive.gesturer_radius_m),)
            boxed = box_pick_approach(
                (me.x_m, me.y_m, me.yaw_rad),
                target,
                drive,
                motion,
                (*drive.static_obstacles, *others, target_disc, *body),
                neighbours,
                region_clear=cone.clear,
            )
            approach = boxed if isinstance(boxed, Approach) else approach
        left_out = len(obstacles.known) - len(remembered)
        plan = PickPlan(approach, others, target_disc, known, free, motion, grid, left_out)
        if isinstance(approach, Approach):
            break
    assert plan is not None
    return plan


def no_route(plan: PickPlan, ga: PlanarPose | None) -> NoRoute:
    assert isinstance(plan.approach, NoApproach)
    seen = ", ".join(f"({d.x_m:.2f}, {d.y_m:.2f}, r {d.radius_m:.2f})" for d in plan.others)
    return NoRoute(
        f"no pick pose ({plan.approach.constraint}): {plan.approach.reason}; obstacles {seen}; "
        f"gesturer at {'unknown' if ga is None else f'({ga.x_m:.2f}, {ga.y_m:.2f})'}"
    )


@dataclass(frozen=True)
class PickRoute:
    """The route planner of the drive to the pick pose (drive.RoutePlanner)."""

    symbol: str
    target_xy_m: tuple[float, float]

    def __call__(self, acts: Acts, obstacles: ObstacleMemory, announce: bool) -> Route | NoRoute:
        plan = plan_pick(acts, obstacles, self.target_xy_m)
        approach = plan.approach
        if isinstance(approach, NoApproach):
            return no_route(plan, acts.situation.gesturer)
        if announce:
            unseen = "" if approach.region_seen else "; part of the gripper's cone unseen"
            if plan.left_out > 0:
                unseen += f"; {plan.left_out} older obstacles left out (none found a way)"
            acts.say(
                LogLevel.INFO,
                f"driving to pick {self.symbol!r}: goal ({approach.goal[0]:.2f}, {approach.goal[1]:.2f}, "
                f"{math.degrees(approach.goal[2]):.0f} deg), {approach.t_motion_s:.1f} s{unseen}",
            )
        return Route(tuple(path_waypoints(approach.path)), approach.goal[2])


@dataclass(frozen=True)
class SurveyRoute:
    """The route planner of the drive to where the pick region is looked at from."""

    target_xy_m: tuple[float, float]
    avoid_xy_m: tuple[tuple[float, float], ...] = ()

    def __call__(self, acts: Acts, obstacles: ObstacleMemory, announce: bool) -> Route | NoRoute:
        survey = plan_survey(acts, obstacles, self.target_xy_m, self.avoid_xy_m)
        if survey is None:
            return NoRoute(CONE_SEEN_NOW)
        approach, places = survey
        if isinstance(approach, NoApproach):
            return NoRoute(f"no pose to look at the gripper's cone from: {approach.reason}")
        if announce:
            acts.say(
                LogLevel.INFO,
                f"looking at the gripper's cone first ({places} places unseen): from ({approach.goal[0]:.2f}, "
                f"{approach.goal[1]:.2f}, {math.degrees(approach.goal[2]):.0f} deg), {approach.t_motion_s:.1f} s",
            )
        return Route(tuple(path_waypoints(approach.path)), approach.goal[2])


def plan_survey(
    acts: Acts, obstacles: ObstacleMemory, target: tuple[float, float], avoid: tuple[tuple[float, float], ...]
) -> tuple[Approach | NoApproach, int] | None:
    """Where to look at the unseen part of the planned pick pose's cone from, and how many
    places are unseen; None when the pick pose's cone is seen (or there is no pick pose)."""
    me, drive = acts.situation.me, acts.resources.drive
    assert me is not None, "a survey is planned from the observer's pose"
    plan = plan_pick(acts, obstacles, target)
    approach = plan.approach
    if isinstance(approach, NoApproach) or approach.region_seen:
        return None
    places = unseen_in_cone(approach.goal, math.dist(approach.goal[:2], target), obstacles, plan.free, drive)
    if places.shape[0] == 0:
        return None
    survey = survey_approach(plan.grid, (me.x_m, me.y_m, me.yaw_rad), places, drive, plan.motion, plan.known, avoid)
    return survey, int(places.shape[0])


@dataclass(frozen=True)
class PickUp:
    """The PickUp activity: a scan first when the position is not known, then looks at the
    gripper's cone while part of it is unseen (``survey``, then ``surveying`` for the frame),
    then the drive, then the pick request (``picking``), then backing out of a pocket
    (``backing_out``). ``surveyed_from``: where it looked from already."""

    request_id: int
    symbol: str
    target_xy_m: tuple[float, float] | None
    scan: Scan | None = None
    drive: Drive | None = None
    picking: bool = False
    survey: Drive | None = None
    surveying: bool = False
    surveyed_from: tuple[tuple[float, float], ...] = ()
    aside: PickUp | PutDown | None = None
    moved_aside: int = 0
    backing_out: bool = False
    """the base backs out of the pick pose before it answers"""
    picked_handle: str | None = None
    """the world's handle of the body picked, answered once backed out"""

    @property
    def awaits_motion(self) -> bool:
        if self.backing_out:
            return True
        if self.aside is not None:
            return self.aside.awaits_motion
        part = self.drive or self.survey or self.scan
        return not self.picking and not self.surveying and part is not None and part.awaits_motion

    def step(self, event: Event, situation: Situation) -> Step:
        return self.step_in(event, Acts(situation))

    def step_in(self, event: Event, acts: Acts) -> Step:
        """``step`` on a step being built (a neighbour's pick inside this one shares it)."""
        if self.aside is not None:
            return self._aside_step(self.aside.step_in(event, acts), acts)
        if self.backing_out:
            if not isinstance(event, MotionEnded):
                return acts.step(self)
            if event.status == "blocked":
                acts.touched(event.contact)
            return acts.step(None, self._done(True, self.picked_handle))
        if isinstance(event, Begin):
            if self.target_xy_m is not None:
                return self._approach(self.target_xy_m, acts)
            # No set-aside places here: the policy sends a PickUp only after a detection or
            # a gesture located the object (target_xy_m), and those looks had the places.
            scan = start_scan(self.symbol, acts)
            if scan is None:
                return acts.step(None, self._done(False, reason="no positioning pose of the observer"))
            return self._scanned(scan, acts)
        if self.picking:
            if not isinstance(event, PickAnswered):
                return acts.step(self)
            return self._picked(event, acts)
        if self.surveying:
            return self._survey_seen(event, acts)
        if self.survey is not None:
            return self._surveyed(self.survey.step(event, acts), acts)
        if self.drive is not None:
            return self._driven(self.drive.step(event, acts), acts)
        assert self.scan is not None  # neither picking, surveying nor driving: scanning
        return self._scanned(self.scan.step(event, acts), acts)

    def _scanned(self, scan: Scan | Found | NotFound | ScanFailed, acts: Acts) -> Step:
        if isinstance(scan, Found):
            return self._approach(scan.object_xy_m, acts)
        if isinstance(scan, NotFound):
            return acts.step(None, self._done(False, reason=f"object not found: {scan.detail}"))
        if isinstance(scan, ScanFailed):
            return acts.step(None, self._done(False, reason=scan.reason))
        return acts.step(replace(self, scan=scan))

    def _approach(self, target_xy_m: tuple[float, float], acts: Acts) -> Step:
        me = acts.situation.me
        if me is None:
            return acts.step(None, self._done(False, reason="no positioning pose of the observer"))
        this = replace(self, target_xy_m=target_xy_m, scan=None, survey=None, surveying=False)
        if len(self.surveyed_from) < acts.params.max_pick_surveys:
            survey = plan_survey(acts, acts.obstacles, target_xy_m, self.surveyed_from)
            if survey is not None and isinstance(survey[0], Approach):
                drive = Drive(SurveyRoute(target_xy_m, self.surveyed_from)).begin(acts)
                return this._surveyed(drive, acts)
            if survey is not None:
                acts.say(LogLevel.INFO, "part of the gripper's cone is unseen and no pose shows it: picking as planned")
        drive = Drive(PickRoute(self.symbol, target_xy_m)).begin(acts)
        return self._driven(drive, acts, this)

    def _surveyed(self, drive: Drive | Arrived | DriveFailed, acts: Acts) -> Step:
        if isinstance(drive, Drive):
            return acts.step(replace(self, survey=drive))
        me = acts.situation.me
        assert me is not None and self.target_xy_m is not None
        looked = replace(self, survey=None, surveyed_from=(*self.surveyed_from, (me.x_m, me.y_m)))
        if isinstance(drive, DriveFailed):
            if drive.reason == CONE_SEEN_NOW:  # a look before the drive showed it
                acts.say(LogLevel.INFO, f"{CONE_SEEN_NOW}; planning the pick")
            else:
                acts.say(LogLevel.WARNING, f"no look at the gripper's cone ({drive.reason}); planning the pick")
            return looked._approach(self.target_xy_m, acts)
        acts.capture()
        return acts.step(replace(looked, surveying=True))

    def _survey_seen(self, event: Event, acts: Acts) -> Step:
        assert self.target_xy_m is not None
        if isinstance(event, Captured):
            acts.look(event.frame, acts.situation.gesturer)
        elif not isinstance(event, CaptureFailed):
            return acts.step(self)
        return replace(self, surveying=False)._approach(self.target_xy_m, acts)

    def _driven(self, drive: Drive | Arrived | DriveFailed, acts: Acts, this: PickUp | None = None) -> Step:
        this = this or self
        if isinstance(drive, DriveFailed):
            aside = this._move_aside(acts)
            if aside is not None:
                return aside
            return acts.step(None, this._done(False, reason=drive.reason))
        if isinstance(drive, Arrived):
            acts.pick()
            return acts.step(replace(this, drive=None, picking=True))
        return acts.step(replace(this, drive=drive))

    def _picked(self, answer: PickAnswered, acts: Acts) -> Step:
        result = answer.result
        acts.say(
            LogLevel.INFO if result.success else LogLevel.WARNING,
            f"pick {self.symbol!r}: {'picked ' + str(result.body_handle) if result.success else result.reason}",
        )
        if result.success and self.target_xy_m is not None:
            acts.obstacles = acts.obstacles.picked(self.target_xy_m)
            back_m = back_out_m(acts)
            if back_m > 0.0:
                acts.straight(-back_m)
                acts.say(
                    LogLevel.INFO,
                    f"no room to turn round at the pick pose: backing {back_m:.2f} m the way it came, where it can",
                )
                return acts.step(replace(self, backing_out=True, picked_handle=result.body_handle))
        return acts.step(None, self._done(result.success, result.body_handle, result.reason))

    def _done(self, success: bool, body_handle: str | None = None, reason: str = "") -> io.PickDone:
        return io.PickDone(self.request_id, success, body_handle, reason)

    # -- a neighbour in the way ----------------------------------------------------------------------
    def _move_aside(self, acts: Acts) -> Step | None:
        """When from every free pick position another object would be picked instead (the
        ``neighbour`` constraint), pick the neighbour whose absence leaves a pick pose, put it
        down at a free spot outside the target's pick ring, and plan the pick again; at most
        MAX_MOVED_ASIDE times. None: no such neighbour (or it is not the constraint that failed)."""
        target = self.target_xy_m
        if target is None or self.moved_aside >= MAX_MOVED_ASIDE or acts.situation.me is None:
            return None
        plan = plan_pick(acts, acts.obstacles, target)
        if not isinstance(plan.approach, NoApproach) or plan.approach.constraint != "neighbour":
            return None
        neighbour = neighbour_to_move(acts, target)
        if neighbour is None:
            return None
        acts.say(
            LogLevel.WARNING,
            f"every pick pose of {self.symbol!r} would pick a neighbour first: putting the one at"
            f" ({neighbour[0]:.2f}, {neighbour[1]:.2f}) aside",
        )
        label = f"the neighbour at ({neighbour[0]:.2f}, {neighbour[1]:.2f})"
        pick = PickUp(self.request_id, label, neighbour, moved_aside=MAX_MOVED_ASIDE)  # its own neighbours stay
        this = replace(self, drive=None, moved_aside=self.moved_aside + 1)
        return this._aside_step(pick.step_in(Begin(), acts), acts)

    def _aside_step(self, step: Step, acts: Acts) -> Step:
        """Go on with the neighbour's pick, then its put-down, then this pick again."""
        from agents.observer.activities.put_down import PutDown

        if step.activity is not None:
            assert isinstance(step.activity, PickUp | PutDown)
            return acts.step(replace(self, aside=step.activity))
        answer = step.answer
        assert self.target_xy_m is not None
        if isinstance(answer, io.PickDone):
            if not answer.success:
                return acts.step(None, self._done(False, reason=f"putting a neighbour aside: {answer.reason}"))
            drive = acts.resources.drive
            ring = Disc(self.target_xy_m[0], self.target_xy_m[1], drive.pick_distance_m[1] + drive.footprint_radius_m)
            put = PutDown(self.request_id, "the neighbour", None, keep_clear=(ring,))
            return self._aside_step(put.step_in(Begin(), acts), acts)
        assert isinstance(answer, io.PutDownDone)
        if not answer.success:
            return acts.step(None, self._done(False, reason=f"putting a neighbour aside: {answer.reason}"))
        return replace(self, aside=None)._approach(self.target_xy_m, acts)


MAX_MOVED_ASIDE = 2
"""Neighbours one pick puts aside at most before it gives up."""
MOVE_ASIDE_RADIUS_M = 0.8
"""Known objects this near the target (centre to centre, m) may be the neighbour in the way."""


def neighbour_to_move(acts: Acts, target: tuple[float, float]) -> tuple[float, float] | None:
    """The known object near the target (not a contact point, nothing too large to be an
    object) whose absence leaves a pick pose
    of the target and that has a pick pose itself, nearest the observer first; None if none."""
    me = acts.situation.me
    assert me is not None, "a neighbour is chosen from the observer's pose"
    obstacles = acts.obstacles
    candidates = sorted(
        (
            d
            for d in obstacles.objects
            if d not in obstacles.contacts
            and TARGET_CLEARANCE_M < math.dist((d.x_m, d.y_m), target) <= MOVE_ASIDE_RADIUS_M
        ),
        key=lambda d: math.dist((d.x_m, d.y_m), (me.x_m, me.y_m)),
    )
    for disc in candidates:
        xy = (disc.x_m, disc.y_m)
        if isinstance(plan_pick(acts, obstacles.picked(xy), target).approach, Approach) and isinstance(
            plan_pick(acts, obstacles, xy).approach, Approach
        ):
            return xy
    return None


def spin_clear(pose: tuple[float, float, float], discs: Sequence[Disc], drive: DriveParams) -> bool:
    """Whether the base at ``pose`` (x_m, y_m, yaw_rad) can turn to every heading in place:
    its box (with the safety margin) off every one of ``discs`` and the map's structure. The
    box is symmetric, so a half turn (approach.turn_clear, every 5 deg) shows every heading."""
    return turn_clear(pose, pose[2] + math.pi, (*drive.static_obstacles, *discs), drive)


def back_out_m(acts: Acts) -> float:
    """How far (m) to back straight up after a pick for room to turn round: 0 when the base can
    turn round where it stands; else the shortest ROOM_STEP_M multiple, up to PICK_LEG_M (the
    longest straight final leg into a pick pose), where it can, keeping off what it knows and
    the gesturer and inside the room; 0 when there is no such point. Backing goes straight
    back along the pick heading: the way it came when the route ended in a straight leg, and
    otherwise floor beside where it came. Mixed seed 19: picked in a pocket between
    four objects, the base stood where no turn was clear, and before it moved the gesturer
    stopped to point right behind it, on its only way out; every round then failed."""
    me = acts.situation.me
    if me is None:
        return 0.0
    drive = acts.resources.drive
    ga = acts.situation.gesturer
    keep_off = (*acts.obstacles.known, *(() if ga is None else (Disc(ga.x_m, ga.y_m, drive.gesturer_radius_m),)))
    pose = (me.x_m, me.y_m, me.yaw_rad)
    if spin_clear(pose, keep_off, drive):
        return 0.0
    free_now = [d for d in keep_off if box_clear_at(pose, (d,), drive)]
    room_m = min(PICK_LEG_M, room_to_back_m(pose, me.yaw_rad, free_now, drive))
    c, s = math.cos(me.yaw_rad), math.sin(me.yaw_rad)
    for k in range(1, int(room_m / ROOM_STEP_M + 1e-9) + 1):
        away_m = k * ROOM_STEP_M
        if spin_clear((me.x_m - away_m * c, me.y_m - away_m * s, me.yaw_rad), keep_off, drive):
            return away_m
    return 0.0
