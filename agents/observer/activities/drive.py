"""Driving to a planned pose: turn and look before the drive, go, and back away from what a
drive ran into. A part of the observation-pose and pick activities, which give it the route
planner (``RoutePlanner``) and act on how it ended (``Arrived``, ``DriveFailed``).

The camera sees only what is ahead: before a drive the robot turns towards its first leg and
looks, so that obstacles off to the side of its start heading are known. What it sees may
change the plan and so the first leg: it turns and looks again, up to ``max_looks`` times,
until the leg it is about to drive is one it has looked along. A blocked drive leaves the
base touching what it met, and every other move may sweep a corner into it: it undoes a
little of what it was doing, where it came from was free (turning: turns back; driving:
backs straight up), then looks and plans again with the contact known. The route planners
free the cells round the start (the robot stands there), so a route may begin with a turn in
place that sweeps the base's box into an object it knows, next to which it stands: before
such a turn it first drives straight, forwards or back, to where the turn is clear
(``_room_to_turn``; demo-like seed 24 bumped into the teddy beside it five times so).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum
from typing import Protocol

import numpy as np

from agents.observer.activities.base import Acts, Captured, CaptureFailed, Event, MotionEnded
from agents.observer.approach import DriveParams, box_clear, room_to_back_m, turn_clear, way_back
from agents.observer.obstacles import ObstacleMemory
from agents.planning.grid import Disc
from agents.planning.lattice import Pose
from agents.runtime.logs import LogLevel
from protocol.messages.geometry import PlanarPose, Point2D


@dataclass(frozen=True)
class Route:
    """Waypoints (x_m, y_m) from the current position, and the heading to end in (None: any)."""

    points: tuple[tuple[float, float], ...]
    final_yaw_rad: float | None


@dataclass(frozen=True)
class NoRoute:
    """No way to the goal from here; ``reason`` says why (it ends the activity)."""

    reason: str


class RoutePlanner(Protocol):
    def __call__(self, acts: Acts, obstacles: ObstacleMemory, announce: bool) -> Route | NoRoute:
        """The route from where the robot is, over the obstacles known now. ``announce``: this
        is the route that will be driven (its telemetry and log line go into ``acts``)."""
        ...


@dataclass(frozen=True)
class Arrived:
    pass


@dataclass(frozen=True)
class DriveFailed:
    reason: str


DriveEnd = Arrived | DriveFailed


class Leg(Enum):
    """What the drive waits for."""

    TURNING_TO_LOOK = "turning_to_look"  # turning towards the first leg, then a look
    LOOKING = "looking"  # the frame of a look
    DRIVING = "driving"  # the route itself
    TURNING_BACK = "turning_back"  # undoing the turn that was blocked
    BACKING_UP = "backing_up"  # backing straight up from what blocked it


@dataclass(frozen=True)
class Drive:
    """``looks``: turn-and-look steps since the last drive or recovery; ``recoveries``: times
    it backed away; ``route_start`` (x_m, y_m, yaw_rad) and ``route_points``: the last route
    sent, which the way back retraces."""

    planner: RoutePlanner
    leg: Leg = Leg.LOOKING
    looks: int = 0
    recoveries: int = 0
    route_start: Pose = (0.0, 0.0, 0.0)
    route_points: tuple[tuple[float, float], ...] = ()
    contact_xy_m: tuple[float, float] | None = None

    @property
    def awaits_motion(self) -> bool:
        return self.leg is not Leg.LOOKING

    def begin(self, acts: Acts) -> Drive | DriveEnd:
        """Plan from here: turn and look along the first leg, or go."""
        return self._turn_and_look(acts)

    def step(self, event: Event, acts: Acts) -> Drive | DriveEnd:
        """The next state, or how the drive ended; requests go into ``acts``."""
        if self.leg is Leg.LOOKING:
            if isinstance(event, CaptureFailed):
                return DriveFailed(f"world: {event.reason}")
            if isinstance(event, Captured):
                acts.look(event.frame, acts.situation.gesturer)
                return self._turn_and_look(acts)
            return self
        if not isinstance(event, MotionEnded):
            return self
        if self.leg in (Leg.TURNING_BACK, Leg.BACKING_UP):
            after = replace(self, looks=0)
            if event.status == "blocked" and self.recoveries < acts.params.max_recoveries:
                # Wedged between two things (a long low wall beside the base: occluders seed 46;
                # multi-task 40): what this leg touched is remembered too, and the plan from here
                # keeps off both, while recoveries remain. Before, the drive failed at once,
                # and every round planned the same blocked move from the same spot.
                acts.touched(event.contact)
                beside = after._turn_away(acts, event.contact) if self.leg is Leg.BACKING_UP else None
                if beside is not None:
                    return beside
                acts.say(LogLevel.WARNING, "blocked while moving away from an obstacle; planning again from here")
                return after._look(acts)
            if event.status != "arrived":
                return DriveFailed(f"backing away from an obstacle: {event.status} {event.reason}".strip())
            if self.leg is Leg.TURNING_BACK:  # now the way it came is straight behind: back up for room to turn
                return after._back_up(acts)
            return after._look(acts)  # free again: look, and plan round what it touched
        if event.status != "arrived":
            if event.status == "blocked":
                acts.touched(event.contact)
                # a route, a turn to look or a route that is only a turn (no waypoints: way_back
                # turns back to where it began) can all be undone
                if self.recoveries < acts.params.max_recoveries:
                    contact = None if event.contact is None else (event.contact.x_m, event.contact.y_m)
                    return replace(self, contact_xy_m=contact)._back_away(acts)
            return DriveFailed(f"drive {event.status}: {event.reason}".strip())
        if self.leg is Leg.TURNING_TO_LOOK:
            return self._look(acts)
        return Arrived()

    # -- the legs -----------------------------------------------------------------------------------
    def _look(self, acts: Acts) -> Drive:
        acts.capture()
        return replace(self, leg=Leg.LOOKING)

    def _turn_and_look(self, acts: Acts) -> Drive | DriveEnd:
        route = self.planner(acts, acts.obstacles, False)
        if isinstance(route, NoRoute):
            return DriveFailed(route.reason)
        me = acts.situation.me
        assert me is not None, "a drive starts only once the observer's pose is known"
        if (
            not route.points
            or math.dist(route.points[0], (me.x_m, me.y_m)) < 0.05
            or self.looks >= acts.params.max_looks
        ):
            return self._go(acts)
        heading = math.atan2(route.points[0][1] - me.y_m, route.points[0][0] - me.x_m)
        if abs(math.remainder(heading - me.yaw_rad, math.tau)) < acts.params.look_heading_tolerance_rad:
            return self._go(acts)
        first = self._room_to_turn(acts, heading)
        if first is not None:
            return first
        acts.move((), heading)
        start = (me.x_m, me.y_m, me.yaw_rad)  # a blocked turn to look is undone like a route's
        return replace(self, leg=Leg.TURNING_TO_LOOK, looks=self.looks + 1, route_start=start, route_points=())

    def _go(self, acts: Acts) -> Drive | DriveEnd:
        route = self.planner(acts, acts.obstacles, True)
        if isinstance(route, NoRoute):
            return DriveFailed(route.reason)
        me = acts.situation.me
        assert me is not None, "a drive starts only once the observer's pose is known"
        if route.points and math.dist(route.points[0], (me.x_m, me.y_m)) >= 0.05:
            turn_to = math.atan2(route.points[0][1] - me.y_m, route.points[0][0] - me.x_m)
        else:
            turn_to = me.yaw_rad if route.final_yaw_rad is None else route.final_yaw_rad
        first = self._room_to_turn(acts, turn_to)
        if first is not None:
            return first
        acts.move(route.points, route.final_yaw_rad)
        return replace(
            self, leg=Leg.DRIVING, route_start=(me.x_m, me.y_m, me.yaw_rad), route_points=tuple(route.points)
        )

    def _back_away(self, acts: Acts) -> Drive | DriveEnd:
        """Undo a little of what it was doing: turning, turn back; driving, back straight up."""
        me = acts.situation.me
        assert me is not None, "a drive starts only once the observer's pose is known"
        how, yaw_rad = way_back(self.route_start, self.route_points, (me.x_m, me.y_m, me.yaw_rad))
        recovering = replace(self, recoveries=self.recoveries + 1)
        if how == "turn":
            acts.move((), yaw_rad)
            acts.say(LogLevel.WARNING, f"turning back to {math.degrees(yaw_rad):.0f} deg from what blocked the turn")
            return replace(recovering, leg=Leg.TURNING_BACK)
        return recovering._back_up(acts)

    def _back_up(self, acts: Acts) -> Drive | DriveEnd:
        """Back straight up ``back_away_m`` so that turning in place no longer sweeps a corner
        into what it touched; forwards instead when the world said where it touched and that is
        behind the base centre (a rear corner swept into something while turning: backing would
        push into it). As far as the base's box keeps off every other known object and inside
        the room (what it touches now it moves away from: ``_touched``); without a contact point
        forwards when there is no room behind; with no room, it plans from here."""
        me = acts.situation.me
        assert me is not None, "a drive starts only once the observer's pose is known"
        drive = acts.resources.drive
        c, s = math.cos(me.yaw_rad), math.sin(me.yaw_rad)
        forwards = (
            self.contact_xy_m is not None
            and (self.contact_xy_m[0] - me.x_m) * c + (self.contact_xy_m[1] - me.y_m) * s < 0.0
        )
        keep_off = [d for d in acts.obstacles.known if not self._touched(d, me, drive)]
        pose = (me.x_m, me.y_m, me.yaw_rad)
        # away from the contact when the world said where it is; else back, or on if no room behind
        for ahead in (forwards,) if self.contact_xy_m is not None else (False, True):
            facing = me.yaw_rad + (math.pi if ahead else 0.0)  # room_to_back_m backs up from ``facing``
            room = min(room_to_back_m(pose, facing, keep_off, drive), room_behind_m(me, drive, ahead=ahead))
            away_m = min(acts.params.back_away_m, room)
            if away_m >= acts.params.min_back_away_m:
                sign = 1.0 if ahead else -1.0
                acts.straight(sign * away_m)
                way = "moving forwards" if ahead else "backing"
                acts.say(LogLevel.WARNING, f"{way} {away_m:.2f} m away from what blocked the drive; planning again")
                return replace(self, leg=Leg.BACKING_UP)
        return self._look(acts)  # no room either way: plan from here

    def _turn_away(self, acts: Acts, contact: Point2D | None) -> Drive | None:
        """A straight move blocked by what touches the base's side, between its front and rear
        corners: an object whose outline reaches past the side's line on both sides of the
        contact stops the base backing and driving on alike, and every turn towards it sweeps
        into it (clutter seed 87: the base hugged a duck with its left side and was blocked 14
        times in a row, moving back 2.5 cm at most). A turn in place moves the side's stretch
        at the contact sideways by the turn times its distance along the base from the centre,
        so a turn of TURN_AWAY_RAD the way that moves it outwards frees it; then it plans again.
        Only if that turn keeps off every other known obstacle; None otherwise (and for a
        contact on the front or rear face, which a straight move leaves)."""
        me = acts.situation.me
        if contact is None or me is None:
            return None
        drive = acts.resources.drive
        c, s = math.cos(me.yaw_rad), math.sin(me.yaw_rad)
        dx, dy = contact.x_m - me.x_m, contact.y_m - me.y_m
        along, across = dx * c + dy * s, -dx * s + dy * c
        on_side = abs(across) >= drive.base_half_width_m - SIDE_TOLERANCE_M
        if not on_side or abs(along) >= drive.base_half_length_m - SIDE_TOLERANCE_M or abs(along) < SIDE_TOLERANCE_M:
            return None
        yaw_rad = me.yaw_rad - math.copysign(TURN_AWAY_RAD, along * across)
        touching = replace(self, contact_xy_m=(contact.x_m, contact.y_m))
        others = [d for d in acts.obstacles.known if not touching._touched(d, me, drive)]
        if not turn_clear((me.x_m, me.y_m, me.yaw_rad), yaw_rad, others, drive):
            return None
        acts.move((), yaw_rad)
        side = "left" if across > 0.0 else "right"
        acts.say(
            LogLevel.WARNING,
            f"blocked by what touches the base's {side} side; turning {math.degrees(yaw_rad - me.yaw_rad):+.0f} deg"
            " away from it, then planning again",
        )
        return replace(touching, leg=Leg.BACKING_UP, recoveries=self.recoveries + 1)

    def _room_to_turn(self, acts: Acts, heading_rad: float) -> Drive | None:
        """When turning in place to ``heading_rad`` here sweeps the base's box into a known
        object (``turn_clear``), drive straight first, in steps of ROOM_STEP_M up to
        MAX_ROOM_M, to the nearest point where that turn is clear and the box keeps off what
        it knows; away from what is in the way first (back when it is ahead), then the other
        way; within the room. It counts as a recovery; None: turn at once (the turn is clear,
        no such point, or no recovery left)."""
        me = acts.situation.me
        assert me is not None, "a drive starts only once the observer's pose is known"
        drive = acts.resources.drive
        known = acts.obstacles.known
        pose = (me.x_m, me.y_m, me.yaw_rad)
        if self.recoveries >= acts.params.max_recoveries or turn_clear(pose, heading_rad, known, drive):
            return None
        c, s = math.cos(me.yaw_rad), math.sin(me.yaw_rad)
        in_the_way = [d for d in known if not turn_clear(pose, heading_rad, (d,), drive)]
        ahead_first = sum((d.x_m - me.x_m) * c + (d.y_m - me.y_m) * s for d in in_the_way) < 0.0
        # what the box touches now it moves away from; the rest it must not meet on the way
        free_now = [d for d in known if box_clear_at((me.x_m, me.y_m, me.yaw_rad), (d,), drive)]
        for ahead in (ahead_first, not ahead_first):
            sign = 1.0 if ahead else -1.0
            limit_m = min(MAX_ROOM_M, room_behind_m(me, drive, ahead=ahead))
            for k in range(1, int(limit_m / ROOM_STEP_M + 1e-9) + 1):
                away_m = k * ROOM_STEP_M
                x_m, y_m = me.x_m + sign * away_m * c, me.y_m + sign * away_m * s
                if not box_clear_at((x_m, y_m, me.yaw_rad), free_now, drive):
                    break  # the way there meets something it knows
                if turn_clear((x_m, y_m, me.yaw_rad), heading_rad, known, drive):
                    acts.straight(sign * away_m)
                    way = "forwards" if ahead else "back"
                    acts.say(
                        LogLevel.WARNING,
                        f"turning here to {math.degrees(heading_rad):.0f} deg would sweep the base into what it"
                        f" knows; moving {way} {away_m:.2f} m first, then planning again",
                    )
                    return replace(self, leg=Leg.BACKING_UP, recoveries=self.recoveries + 1)
        return None

    def _touched(self, disc: Disc, me: PlanarPose, drive: DriveParams) -> bool:
        """Whether ``disc`` is what the base touches now: remembered at the world's contact
        point (within 10 cm of its edge), or without one, a contact within the half diagonal
        and 10 cm of the base centre (remembered ahead of the base)."""
        if self.contact_xy_m is not None:
            return math.dist((disc.x_m, disc.y_m), self.contact_xy_m) <= disc.radius_m + 0.1
        reach = drive.footprint_radius_m + 0.1 + disc.radius_m
        return math.dist((disc.x_m, disc.y_m), (me.x_m, me.y_m)) <= reach


def box_clear_at(pose: Pose, discs: Sequence[Disc], drive: DriveParams) -> bool:
    """``box_clear`` at one pose (x_m, y_m, yaw_rad)."""
    x_m, y_m, yaw_rad = (np.array([value]) for value in pose)
    return bool(box_clear(x_m, y_m, yaw_rad, discs, drive).all())


TURN_AWAY_RAD = math.radians(20.0)
"""Turn in place that frees the base's side from what touches it (rad): at 0.15 m along the
side it moves the side 5 cm outwards."""
SIDE_TOLERANCE_M = 0.03
"""A contact this near the side's line (m) is on the side; this near a corner or the centre
it is not one a turn frees."""
ROOM_STEP_M = 0.05
"""Step of the straight moves tried before a turn that would sweep into something (m)."""
MAX_ROOM_M = 0.6
"""Longest straight move made for room to turn (m): a little more than the base's length
(0.58 m). It was 0.4 m: in mixed seed 4, wedged among six objects after a pick, the turn the
base needed was clear 0.45 m back, and it turned into what it knew instead, three rounds in a
row."""


def room_behind_m(me: PlanarPose, drive: DriveParams, ahead: bool = False) -> float:
    """How far (m) the base can back straight up (``ahead``: drive straight on) before its
    footprint leaves the workspace."""
    assert drive.workspace_m is not None, "DriveParams.workspace_m: the prior map's bounds (P-6.8)"
    x0, x1, y0, y1 = drive.workspace_m
    inset = drive.footprint_radius_m
    sign = 1.0 if ahead else -1.0
    c, s = sign * math.cos(me.yaw_rad), sign * math.sin(me.yaw_rad)
    room = math.inf
    for position, step, low, high in ((me.x_m, c, x0 + inset, x1 - inset), (me.y_m, s, y0 + inset, y1 - inset)):
        if step > 1e-9:
            room = min(room, (high - position) / step)
        elif step < -1e-9:
            room = min(room, (low - position) / step)
    return max(room, 0.0)
