"""PickUp: drive to the object and ask the world to pick it; answer PickDone (P-6.4).

Without a known position the object is first found by its stored models (detect.Scan). The
approach pose is the quickest reachable one at a pick distance facing the object, where the
base touches no known object and from which no other known object would be picked instead
(approach.pick_approach). The node never judges whether it picked the right object: that is
for truth (P-9.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Begin, Event, PickAnswered, Situation, Step
from agents.observer.activities.detect import Found, NotFound, Scan, ScanFailed, start_scan
from agents.observer.activities.drive import Arrived, Drive, DriveFailed, NoRoute, Route
from agents.observer.approach import Approach, NoApproach, occupancy, pick_approach
from agents.observer.obstacles import ObstacleMemory
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams, path_waypoints
from agents.runtime.logs import LogLevel

TARGET_CLEARANCE_M = 0.15  # remembered obstacles this close to the target are the target


@dataclass(frozen=True)
class PickRoute:
    """The route planner of the drive to the pick pose (drive.RoutePlanner)."""

    symbol: str
    target_xy_m: tuple[float, float]

    def __call__(self, acts: Acts, obstacles: ObstacleMemory, announce: bool) -> Route | NoRoute:
        situation, target = acts.situation, self.target_xy_m
        me, ga, drive = situation.me, situation.gesturer, acts.resources.drive
        assert me is not None, "a pick is planned from the observer's pose"
        target_zone = Disc(target[0], target[1], drive.pick_distance_m[0] - 0.1)
        motion = MotionParams(
            linear_speed_m_s=situation.linear_speed_m_s, angular_speed_rad_s=situation.angular_speed_rad_s
        )
        # Everything remembered first; if that leaves no way, only what the newest view showed
        # plus what the base touched: older memories may be objects the experimenter moved
        # away from the camera's blind zone, and a drive into a real one is blocked by the
        # world and remembered as a contact, so the next plan goes round it.
        for remembered in (obstacles.known, obstacles.latest_view + obstacles.contacts):
            others = [d for d in remembered if math.dist((d.x_m, d.y_m), target) > TARGET_CLEARANCE_M]
            # the target's own extent from its centre, for the base's box (what was remembered of it)
            target_radius_m = max(
                (
                    math.dist((d.x_m, d.y_m), target) + d.radius_m
                    for d in remembered
                    if math.dist((d.x_m, d.y_m), target) <= TARGET_CLEARANCE_M
                ),
                default=drive.min_object_radius_m,
            )
            grid = occupancy(
                others, None if ga is None else (ga.x_m, ga.y_m), drive, [target_zone], drive.approach_radius_m
            )
            approach = pick_approach(
                grid, (me.x_m, me.y_m, me.yaw_rad), target, drive, motion, others, target_radius_m=target_radius_m
            )
            if isinstance(approach, Approach):
                break
        if isinstance(approach, NoApproach):
            seen = ", ".join(f"({d.x_m:.2f}, {d.y_m:.2f}, r {d.radius_m:.2f})" for d in others)
            return NoRoute(
                f"no pick pose ({approach.constraint}): {approach.reason}; obstacles {seen}; "
                f"gesturer at {'unknown' if ga is None else f'({ga.x_m:.2f}, {ga.y_m:.2f})'}"
            )
        if announce:
            acts.say(
                LogLevel.INFO,
                f"driving to pick {self.symbol!r}: goal ({approach.goal[0]:.2f}, {approach.goal[1]:.2f}, "
                f"{math.degrees(approach.goal[2]):.0f} deg), {approach.t_motion_s:.1f} s",
            )
        return Route(tuple(path_waypoints(approach.path)), approach.goal[2])


@dataclass(frozen=True)
class PickUp:
    """The PickUp activity: a scan first when the position is not known, then the drive, then
    the pick request (``picking``)."""

    request_id: int
    symbol: str
    target_xy_m: tuple[float, float] | None
    scan: Scan | None = None
    drive: Drive | None = None
    picking: bool = False

    @property
    def awaits_motion(self) -> bool:
        part = self.drive or self.scan
        return not self.picking and part is not None and part.awaits_motion

    def step(self, event: Event, situation: Situation) -> Step:
        acts = Acts(situation)
        if isinstance(event, Begin):
            if self.target_xy_m is not None:
                return self._approach(self.target_xy_m, acts)
            scan = start_scan(self.symbol, acts)
            if scan is None:
                return acts.step(None, self._done(False, reason="no positioning pose of the observer"))
            return self._scanned(scan, acts)
        if self.picking:
            if not isinstance(event, PickAnswered):
                return acts.step(self)
            return self._picked(event, acts)
        if self.drive is not None:
            return self._driven(self.drive.step(event, acts), acts)
        assert self.scan is not None  # neither picking nor driving: scanning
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
        if acts.situation.me is None:
            return acts.step(None, self._done(False, reason="no positioning pose of the observer"))
        drive = Drive(PickRoute(self.symbol, target_xy_m)).begin(acts)
        return self._driven(drive, acts, replace(self, target_xy_m=target_xy_m, scan=None))

    def _driven(self, drive: Drive | Arrived | DriveFailed, acts: Acts, this: PickUp | None = None) -> Step:
        this = this or self
        if isinstance(drive, DriveFailed):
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
        return acts.step(None, self._done(result.success, result.body_handle, result.reason))

    def _done(self, success: bool, body_handle: str | None = None, reason: str = "") -> io.PickDone:
        return io.PickDone(self.request_id, success, body_handle, reason)
