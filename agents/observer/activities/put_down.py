"""PutDown: put the carried object down on the floor; answer PutDownDone (P-6.10).

At a given point (a ``place`` or ``bring`` task) the observer drives to a pose from which the
point is in the gripper's reach, as for a pick (pick.PickRoute), then asks the world to put
the object there. Without a point (a later pick-up needs the gripper) it chooses a free floor
spot itself (``free_spot``): in reach from where it stands when one is free, else the nearest
free one in a ring around it, driven to the same way. A spot is free when it keeps clear of
every remembered obstacle, of the gesturer, of the map's structure and of the room's edge,
and when it leaves the robot its way out: put there, it cuts the robot's centre off from at
most 1 - WAY_OUT_KEPT of the free cells it reaches from where it stands (multi-task seed 61:
the block put back where it had been picked, in front of a base standing 0.4 m from the
wall, closed the pocket the pick had been driven into, and every later plan found no
reachable cell). The object put down is remembered as an obstacle, so later drives go round
it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Begin, Event, PlaceAnswered, Situation, Step
from agents.observer.activities.drive import Arrived, Drive, DriveFailed
from agents.observer.activities.pick import PickRoute
from agents.observer.approach import DriveParams, occupancy
from agents.observer.perception.segmentation import PlanarPose
from agents.planning.grid import Disc, free_start
from agents.runtime.logs import LogLevel

PLACED_RADIUS_M = 0.12  # an object put down, remembered as an obstacle of this radius (its size is not known)
SPOT_CLEARANCE_M = 0.12  # free space kept between a chosen spot's object and any obstacle
REACH_MARGIN_M = 0.08  # chosen spots stay this far inside the reach band (positioning noise)
ANGLE_MARGIN_RAD = math.radians(12.0)  # and this far inside the half-angle
RING_RADII_M = (0.8, 1.1, 1.4)  # spots to drive to when none is free in reach
RING_BEARINGS = 16
WAY_OUT_KEPT = 0.8  # of the floor cells the robot's centre reaches, what a spot must leave it


def spot_is_free(
    xy_m: tuple[float, float], obstacles: Sequence[Disc], gesturer_xy_m: tuple[float, float] | None, drive: DriveParams
) -> bool:
    """Whether an object of PLACED_RADIUS_M at ``xy_m`` keeps SPOT_CLEARANCE_M from every
    obstacle, the map's structure and the room's edge, and stays clear of the gesturer's base."""
    room = PLACED_RADIUS_M + SPOT_CLEARANCE_M
    if drive.workspace_m is not None:
        x0, x1, y0, y1 = drive.workspace_m
        if not (x0 + room <= xy_m[0] <= x1 - room and y0 + room <= xy_m[1] <= y1 - room):
            return False
    for disc in (*obstacles, *drive.static_obstacles):
        if math.dist(xy_m, (disc.x_m, disc.y_m)) < disc.radius_m + room:
            return False
    return gesturer_xy_m is None or math.dist(xy_m, gesturer_xy_m) >= drive.footprint_radius_m + room + 0.2


def reachable_region(
    me: PlanarPose, obstacles: Sequence[Disc], gesturer_xy_m: tuple[float, float] | None, drive: DriveParams
) -> np.ndarray:
    """The grid cells (bool (ny, nx) over ``approach.grid_spec``) the robot's centre can reach
    from ``me`` on the disc occupancy its drives plan on: 8-connected, the cells it stands on
    freed as a drive frees them (``grid.free_start``); none when ``me`` is off the grid."""
    grid = free_start(
        occupancy(obstacles, gesturer_xy_m, drive), (me.x_m, me.y_m), 0.25, (*drive.static_obstacles, *obstacles)
    )
    iy, ix, inside = grid.spec.cells_of(np.array([me.x_m]), np.array([me.y_m]))
    labels, _ = ndimage.label(grid.free, structure=np.ones((3, 3), dtype=bool))
    label = labels[iy[0], ix[0]] if inside[0] else 0
    return (labels == label) if label != 0 else np.zeros(grid.spec.shape, dtype=bool)


def cut_off_cells(
    me: PlanarPose,
    xy_m: tuple[float, float],
    obstacles: Sequence[Disc],
    gesturer_xy_m: tuple[float, float] | None,
    drive: DriveParams,
    before: np.ndarray,
) -> int:
    """How many cells of ``before`` (reachable_region without it) an object put down at
    ``xy_m`` cuts the robot off from, not counting those it covers itself. The object is grown
    by a grid cell: the grid is coarse."""
    placed = Disc(xy_m[0], xy_m[1], PLACED_RADIUS_M + drive.resolution_m)
    after = reachable_region(me, (*obstacles, placed), gesturer_xy_m, drive)
    covered = occupancy((placed,), None, drive).occupied
    return int(np.count_nonzero(before & ~after & ~covered))


def free_spot(
    me: PlanarPose, obstacles: Sequence[Disc], gesturer_xy_m: tuple[float, float] | None, drive: DriveParams
) -> tuple[tuple[float, float], bool] | None:
    """A free floor spot (world, metres) and whether it is in reach from ``me`` already; None
    when there is none near. In reach: straight ahead first, then further to the sides; else
    the nearest spot of the ring around the robot, nearest to its heading first. A spot that
    would take away the robot's way out (cut it off from more than 1 - ``WAY_OUT_KEPT`` of the
    cells it reaches now) is not free; without a workspace or off the grid that is not checked."""
    before = (
        reachable_region(me, obstacles, gesturer_xy_m, drive)
        if drive.workspace_m is not None
        else np.zeros((0, 0), dtype=bool)
    )
    reached = int(np.count_nonzero(before))

    def usable(xy: tuple[float, float]) -> bool:
        if not spot_is_free(xy, obstacles, gesturer_xy_m, drive):
            return False
        return (
            reached == 0
            or cut_off_cells(me, xy, obstacles, gesturer_xy_m, drive, before) <= (1.0 - WAY_OUT_KEPT) * reached
        )

    low, high = drive.pick_reach_m
    ahead = [low + REACH_MARGIN_M + 0.2, (low + high) / 2.0, high - REACH_MARGIN_M]
    limit = drive.pick_half_angle_rad - ANGLE_MARGIN_RAD
    bearings = [0.0] + [sign * limit * k / 2.0 for k in (1, 2) for sign in (1.0, -1.0)]
    for bearing in bearings:
        for distance in ahead:
            heading = me.yaw_rad + bearing
            xy = (me.x_m + distance * math.cos(heading), me.y_m + distance * math.sin(heading))
            if distance <= high and usable(xy):
                return xy, True
    ring = sorted(
        (radius, abs(math.remainder(2.0 * math.pi * k / RING_BEARINGS, 2.0 * math.pi)), k)
        for radius in RING_RADII_M
        for k in range(RING_BEARINGS)
    )
    for radius, _, k in ring:
        heading = me.yaw_rad + 2.0 * math.pi * k / RING_BEARINGS
        xy = (me.x_m + radius * math.cos(heading), me.y_m + radius * math.sin(heading))
        if usable(xy):
            return xy, False
    return None


@dataclass(frozen=True)
class PutDown:
    """The PutDown activity: a drive when the spot is not in reach, then the place request
    (``placing``). ``at_xy_m``: the task's point, None to choose a free spot."""

    request_id: int
    symbol: str
    at_xy_m: tuple[float, float] | None
    spot_xy_m: tuple[float, float] | None = None
    drive: Drive | None = None
    placing: bool = False
    keep_clear: tuple[Disc, ...] = ()
    """Areas a chosen spot keeps clear of besides the obstacles (the pick ring of the object a
    neighbour is put aside for)."""

    @property
    def awaits_motion(self) -> bool:
        return not self.placing and self.drive is not None and self.drive.awaits_motion

    def step(self, event: Event, situation: Situation) -> Step:
        return self.step_in(event, Acts(situation))

    def step_in(self, event: Event, acts: Acts) -> Step:
        """``step`` on a step being built (a PickUp that puts a neighbour aside shares its own)."""
        if isinstance(event, Begin):
            return self._begin(acts)
        if self.placing:
            if not isinstance(event, PlaceAnswered):
                return acts.step(self)
            return self._placed(event, acts)
        if self.drive is not None:
            return self._driven(self.drive.step(event, acts), acts)
        return acts.step(self)

    def _begin(self, acts: Acts) -> Step:
        me = acts.situation.me
        if me is None:
            return acts.step(None, self._done(False, reason="no positioning pose of the observer"))
        if self.at_xy_m is not None:
            return self._drive_to(self.at_xy_m, acts)
        ga = acts.situation.gesturer
        keep_off = (*acts.obstacles.known, *self.keep_clear)
        spot = free_spot(me, keep_off, None if ga is None else (ga.x_m, ga.y_m), acts.resources.drive)
        if spot is None:
            return acts.step(None, self._done(False, reason="no free floor spot near the observer"))
        xy, in_reach = spot
        acts.say(LogLevel.INFO, f"putting {self.symbol!r} down at a free spot ({xy[0]:.2f}, {xy[1]:.2f})")
        if in_reach:
            return self._place(xy, acts, replace(self, spot_xy_m=xy))
        return self._drive_to(xy, acts)

    def _drive_to(self, xy: tuple[float, float], acts: Acts) -> Step:
        drive = Drive(PickRoute(self.symbol, xy)).begin(acts)
        return self._driven(drive, acts, replace(self, spot_xy_m=xy))

    def _driven(self, drive: Drive | Arrived | DriveFailed, acts: Acts, this: PutDown | None = None) -> Step:
        this = this or self
        if isinstance(drive, DriveFailed):
            return acts.step(None, this._done(False, reason=drive.reason))
        if isinstance(drive, Arrived):
            return this._place(this.spot_xy_m, acts, replace(this, drive=None))
        return acts.step(replace(this, drive=drive))

    def _place(self, xy: tuple[float, float] | None, acts: Acts, this: PutDown) -> Step:
        acts.place(xy)
        return acts.step(replace(this, placing=True))

    def _placed(self, answer: PlaceAnswered, acts: Acts) -> Step:
        result = answer.result
        if not result.success:
            detail = f"{result.reason} {result.detail}".strip()
            acts.say(LogLevel.WARNING, f"put-down of {self.symbol!r}: {detail}")
            return acts.step(None, self._done(False, reason=detail))
        at = self.spot_xy_m if result.at is None else (result.at.x_m, result.at.y_m)
        if at is not None:
            acts.obstacles = acts.obstacles.placed(at, PLACED_RADIUS_M)
        return acts.step(None, self._done(True, at))

    def _done(self, success: bool, at_xy_m: tuple[float, float] | None = None, reason: str = "") -> io.PutDownDone:
        return io.PutDownDone(self.request_id, success, at_xy_m, reason)
