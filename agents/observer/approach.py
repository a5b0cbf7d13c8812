"""Where the observer drives: obstacle maps from its own cloud, the observation heading, and
the approach pose for a pick. Pure (numpy and the Planning core); poses are world-frame
(x_m, y_m, yaw_rad), lengths in metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from agents.observer.perception.frames import RgbdFrame
from agents.observer.perception.segmentation import Cluster
from agents.observer.view import ViewGeometry
from agents.planning.grid import Disc, GridSpec, OccupancyGrid, build_occupancy, free_start
from agents.planning.inputs import clamp_into_grid, finite_problem
from agents.planning.lattice import MotionParams, Pose, motion_field, wrap_angle_rad
from agents.planning.static_map import structure_discs
from protocol.messages import PriorMap, RobotDescription


@dataclass(frozen=True)
class DriveParams:
    """The observer's geometry for driving and picking.

    ``workspace_m``: (x_min, x_max, y_min, y_max) of the floor the robot may use: the prior
    map's bounds (P-6.8), None until the node has read the map; ``static_obstacles`` the map's
    structure as discs (agents/planning/static_map.py). The body's numbers (footprint, base
    box, pick reach) are the defaults of the simulated YouBot-like base; the node replaces them
    with its RobotDescription's (P-6.7, :func:`drive_params`).
    ``footprint_radius_m``: the base's half diagonal (0.58 x 0.38 m), for free driving;
    ``base_half_length_m``/``base_half_width_m``: the base as a box, for the pose it picks
    from; ``approach_radius_m``: the disc used for the drive to that pose (between the half
    width and the half diagonal: near objects it drives mostly straight, and a touch is
    stopped by the world and remembered as a contact). ``gesturer_radius_m``:
    the GA's footprint, for its no-go buffer. ``pick_distance_m``: the band of centre-to-object
    distances the approach aims at, inside the world's 0.2-0.75 m reach and outside the base's
    front (0.29 m plus the object's half size); drive_params keeps its far end REACH_SPARE_M
    inside the described reach. ``max_gesturer_offset_rad``: how far the
    observation heading may turn from facing the GA (the calibration turned it at most 15 deg;
    beyond about 25 deg the GA leaves the 57 deg field of view). ``observation_planner``: which
    observation pose a plan acts from (agents/planning/planners.py: expected-time, nearest, stay).
    ``view``: the camera's geometry (agents/observer/view.py), from the description too.
    ``obstacle_cell_m``: a seen cluster wider than this (in radius) is remembered as a disc per
    square of this side (:func:`cluster_discs`)."""

    workspace_m: tuple[float, float, float, float] | None = None
    static_obstacles: tuple[Disc, ...] = ()
    resolution_m: float = 0.1
    footprint_radius_m: float = 0.35
    base_half_length_m: float = 0.29
    base_half_width_m: float = 0.19
    approach_radius_m: float = 0.31
    gesturer_radius_m: float = 0.15
    safety_margin_m: float = 0.05
    min_object_radius_m: float = 0.05
    obstacle_cell_m: float = 0.2
    pick_distance_m: tuple[float, float] = (0.42, 0.72)
    pick_reach_m: tuple[float, float] = (0.2, 0.75)
    pick_half_angle_rad: float = math.radians(35.0)
    max_gesturer_offset_rad: float = math.radians(15.0)
    max_view_offset_rad: float = math.radians(22.0)
    min_observation_distance_m: float = 0.85
    blind_radius_m: float = 0.85
    observation_planner: str = "expected-time"
    view: ViewGeometry = field(default_factory=ViewGeometry)


BLIND_ZONE_OBJECT_HEIGHT_M = 0.05
"""The height (m) whose near view limit makes an object's blind zone: the lower half of a
tabletop-sized object is in the image from there on (view.ViewGeometry.band_from_base_m)."""


def drive_params(description: RobotDescription, room: PriorMap, base: DriveParams | None = None) -> DriveParams:
    """``base`` (default DriveParams()) with the robot's body from its RobotDescription and the
    room from the PriorMap: the map's bounds and structure, the footprint, the base box, the
    gripper's reach, the camera's view and with it the blind zone's radius. ValueError when
    the description has no gripper (an observer picks)."""
    if description.gripper is None:
        raise ValueError(f"the description of {description.agent_id!r} has no gripper; the observer picks objects")
    bounds, body, gripper = room.bounds, description.base, description.gripper
    view = ViewGeometry.of(description.camera)
    base = base or DriveParams()
    # the far end REACH_SPARE_M inside the reach: a perceived centre is the visible surface's,
    # nearer the camera than the true one (measured: a ball perceived 3.4 cm short was out
    # of reach from a pose planned 0.72 m from it, far-facing-away seed 54)
    far_m = min(base.pick_distance_m[1], gripper.reach_max_m - REACH_SPARE_M)
    return replace(
        base,
        pick_distance_m=(min(base.pick_distance_m[0], far_m), far_m),
        workspace_m=(bounds.x_min_m, bounds.x_max_m, bounds.y_min_m, bounds.y_max_m),
        static_obstacles=structure_discs(room.structures),
        footprint_radius_m=body.footprint_radius_m,
        base_half_length_m=body.length_m / 2.0,
        base_half_width_m=body.width_m / 2.0,
        pick_reach_m=(gripper.reach_min_m, gripper.reach_max_m),
        pick_half_angle_rad=gripper.half_angle_rad,
        view=view,
        blind_radius_m=view.band_from_base_m(BLIND_ZONE_OBJECT_HEIGHT_M)[0],
    )


def blind_zones(objects: Sequence[Disc], params: DriveParams) -> list[Disc]:
    """No-go discs that keep the observer's centre ``blind_radius_m`` from every known object:
    one keep-away rule for what may be pointed at and what lies near the path, whatever the
    gesturer's pose (issue 15, item 4).

    The camera sees no floor within about 0.77 m of itself (view.ViewGeometry; 0.22 m ahead of
    the base centre): from closer an object is below the image, so the gesture's target cannot
    be found there and an obstacle there is not seen on the way. The observation planner's FOV
    model is horizontal only, so the node adds these zones; which object the gesturer will
    point at is not known when the pose is planned, so every known object gets one (an earlier
    rule kept only those in front of the gesturer, and a target beside it was then watched
    from inside its blind zone). Hand-written: no library models a sensor's blind zone on a
    planning grid."""
    return [Disc(d.x_m, d.y_m, params.blind_radius_m) for d in objects]


def seen_empty(
    frame: RgbdFrame,
    disc: Disc,
    min_range_m: float,
    max_range_m: float,
    heights_m: tuple[float, ...] = (0.03, 0.08),
    beyond_m: float = 0.02,
    margin_px: int = 8,
) -> bool:
    """Whether ``frame`` shows only floor where ``disc`` was remembered: every sample point of
    the disc's volume (its centre and eight points on a ring at 0.7 of its radius, at each of
    ``heights_m``) projects inside the image (``margin_px`` in from the border) within the
    depth range, and the depth at each reaches ``beyond_m`` past the point (the floor behind
    it). Any sample hidden, outside the view or hit by a surface keeps the memory: a hollow
    mug seen from above shows depth beyond its centre, but not beyond its rim. Hand-written
    free-space carving for a few points per obstacle; open3d's voxel carving needs a volume
    grid this does not."""
    angles = np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)
    ring = 0.7 * disc.radius_m
    xy = np.vstack(
        [[disc.x_m, disc.y_m], np.column_stack([disc.x_m + ring * np.cos(angles), disc.y_m + ring * np.sin(angles)])]
    )
    points = np.array([[x, y, h, 1.0] for h in heights_m for x, y in xy])
    camera = (np.linalg.inv(frame.cam2world) @ points.T).T
    z_m = camera[:, 2]
    if not np.all((z_m >= min_range_m) & (z_m <= max_range_m)):
        return False
    k = frame.intrinsics
    u = k.fx_px * camera[:, 0] / z_m + k.cx_px
    v = k.fy_px * camera[:, 1] / z_m + k.cy_px
    inside = (u >= margin_px) & (u < k.width_px - margin_px) & (v >= margin_px) & (v < k.height_px - margin_px)
    if not np.all(inside):
        return False
    seen_m = frame.depth_m[v.astype(int), u.astype(int)]
    return bool(np.all((seen_m > 0.0) & (seen_m >= z_m + beyond_m)))


def cluster_disc(cluster: Cluster, min_radius_m: float) -> Disc:
    """The cluster's floor footprint: centroid and the farthest point's horizontal distance."""
    centre = cluster.centroid_m[:2]
    radius = float(np.max(np.hypot(*(cluster.points_m[:, :2] - centre).T))) if cluster.point_count else 0.0
    return Disc(float(centre[0]), float(centre[1]), max(radius, min_radius_m))


def cluster_discs(cluster: Cluster, min_radius_m: float, cell_m: float) -> tuple[Disc, ...]:
    """The cluster's floor footprint as discs that cover every point (metres, world frame):
    one disc (:func:`cluster_disc`) when its radius is at most ``cell_m``; a larger cluster (a
    low wall, furniture) as one disc per occupied square of side ``cell_m``, each through its
    own points, so that the floor beside a long thin wall stays usable (one disc of a 0.8 m
    wall's half-length would close 0.4 m on either side of it). Hand-written: binning points
    on a grid is a few lines of numpy."""
    if cell_m <= 0:
        raise ValueError(f"cell_m must be positive, got {cell_m}")
    whole = cluster_disc(cluster, min_radius_m)
    if whole.radius_m <= cell_m or cluster.point_count == 0:
        return (whole,)
    xy = cluster.points_m[:, :2]
    cells = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    _, which = np.unique(cells, axis=0, return_inverse=True)
    discs = []
    for index in range(int(which.max()) + 1):
        member = xy[which.ravel() == index]
        centre = member.mean(axis=0)
        radius = float(np.max(np.hypot(*(member - centre).T)))
        discs.append(Disc(float(centre[0]), float(centre[1]), max(radius, min_radius_m)))
    return tuple(discs)


def grid_spec(params: DriveParams) -> GridSpec:
    """Cells where the robot's centre may go: the workspace shrunk by the footprint."""
    if params.workspace_m is None:
        raise ValueError("DriveParams.workspace_m: the observer plans on its prior map's bounds (P-6.8); none read")
    x0, x1, y0, y1 = params.workspace_m
    inset = params.footprint_radius_m
    return GridSpec.from_bounds(x0 + inset, x1 - inset, y0 + inset, y1 - inset, params.resolution_m)


def occupancy(
    objects: Sequence[Disc],
    gesturer_xy_m: tuple[float, float] | None,
    params: DriveParams,
    extra_no_go: Sequence[Disc] = (),
    radius_m: float | None = None,
) -> OccupancyGrid:
    """Objects and the map's structure grown by the robot's disc (``radius_m``, default the
    footprint) plus margin, and the GA's no-go buffer (both footprints plus margin), as the
    Planning core's scenes do."""
    radius_m = params.footprint_radius_m if radius_m is None else radius_m
    objects = (*params.static_obstacles, *objects)
    no_go = list(extra_no_go)
    if gesturer_xy_m is not None:
        no_go.append(
            Disc(gesturer_xy_m[0], gesturer_xy_m[1], params.gesturer_radius_m + radius_m + params.safety_margin_m)
        )
    return build_occupancy(grid_spec(params), objects, radius_m + params.safety_margin_m, no_go)


def box_clear(
    x_m: np.ndarray, y_m: np.ndarray, yaw_rad: np.ndarray, discs: Sequence[Disc], params: DriveParams
) -> np.ndarray:
    """Per cell: the base as a box (half length and width plus the safety margin) at (x, y)
    facing ``yaw_rad`` touches none of ``discs``. Hand-written: distance from a disc centre to
    an oriented rectangle, vectorized over the grid."""
    clear = np.ones(np.shape(x_m), dtype=bool)
    cos, sin = np.cos(yaw_rad), np.sin(yaw_rad)
    for disc in discs:
        dx, dy = disc.x_m - x_m, disc.y_m - y_m
        along, across = dx * cos + dy * sin, -dx * sin + dy * cos
        out_l = np.maximum(np.abs(along) - params.base_half_length_m, 0.0)
        out_w = np.maximum(np.abs(across) - params.base_half_width_m, 0.0)
        clear &= np.hypot(out_l, out_w) > disc.radius_m + params.safety_margin_m
    return clear


def leavable_occupancy(
    objects: Sequence[Disc],
    gesturer_xy_m: tuple[float, float],
    params: DriveParams,
    zones: Sequence[Disc],
    start: Pose,
    leave_m: float,
) -> OccupancyGrid:
    """Occupancy for planning from ``start`` when the robot may stand inside a no-go area:
    the GA's buffer and ``zones`` (areas to avoid, not to collide with) are freed within
    ``leave_m`` of the start so the robot can leave them; the grown objects only within
    0.25 m (the robot stands there, a noisy pose may put it inside one). Freeing the objects
    as far as the zones put real obstacles near the start out of the plan, and the drive ran
    into them (a mug 0.3 m away, measured in the conformance kit's runs)."""
    solid = free_start(occupancy(objects, None, params), start, 0.25, (*params.static_obstacles, *objects))
    avoid = free_start(occupancy([], gesturer_xy_m, params, zones), start, leave_m)
    return OccupancyGrid(solid.spec, solid.occupied | avoid.occupied)


TURN_STEP_RAD = math.radians(5.0)


def turn_clear(pose: Pose, to_yaw_rad: float, discs: Sequence[Disc], params: DriveParams) -> bool:
    """Whether the base, turning in place at ``pose`` (x_m, y_m, yaw_rad) the short way to
    ``to_yaw_rad`` as the world turns it, keeps its box (box_clear, with the safety margin)
    off every one of ``discs``: checked every 5 deg, both ends included."""
    turn = float(wrap_angle_rad(to_yaw_rad - pose[2]))
    steps = max(1, math.ceil(abs(turn) / TURN_STEP_RAD))
    yaws = pose[2] + np.linspace(0.0, turn, steps + 1)
    xs, ys = np.full(yaws.shape, pose[0]), np.full(yaws.shape, pose[1])
    return bool(box_clear(xs, ys, yaws, discs, params).all())


def way_back(
    start: Pose,
    waypoints_xy_m: Sequence[tuple[float, float]],
    me: Pose,
    heading_tolerance_rad: float = math.radians(10.0),
    at_point_m: float = 0.05,
) -> tuple[str, float]:
    """How to leave what a drive from ``start`` through the waypoints (turn in place towards
    each, then straight, P-6.2) ran into at ``me``: the way it came was free. Driving straight
    (its yaw is the leg's heading): ("back", heading), back straight up. Turning in place at
    a leg's start: ("turn", the heading it turned from); at the route's end (the final turn):
    ("turn", the last leg's heading). Poses (x_m, y_m, yaw_rad)."""
    legs = []
    here, before = (start[0], start[1]), start[2]
    for point in waypoints_xy_m:
        if math.dist(here, point) < 1e-6:
            continue
        heading = math.atan2(point[1] - here[1], point[0] - here[0])
        legs.append((here, tuple(point), before, heading))
        here, before = tuple(point), heading
    if not legs:
        return "turn", float(start[2])
    position = np.array(me[:2])

    def distance_m(leg) -> float:
        a, b = np.array(leg[0]), np.array(leg[1])
        t = float(np.clip((position - a) @ (b - a) / max(float((b - a) @ (b - a)), 1e-12), 0.0, 1.0))
        return float(np.linalg.norm(position - (a + t * (b - a))))

    index = min(range(len(legs)), key=lambda i: (round(distance_m(legs[i]), 6), -i))  # at a waypoint: the leg it starts
    a, b, turned_from, heading = legs[index]
    if abs(float(wrap_angle_rad(me[2] - heading))) <= heading_tolerance_rad:
        return "back", heading
    if math.dist(me[:2], a) <= at_point_m:
        return "turn", turned_from
    if index == len(legs) - 1 and math.dist(me[:2], b) <= at_point_m:
        return "turn", heading
    return "back", heading


def observation_yaw(
    observer_xy_m: tuple[float, float], gesturer_xy_m: tuple[float, float], beta_rad: float, max_offset_rad: float
) -> float:
    """The planner's beta, turned back towards the GA so that it stays in view."""
    towards = math.atan2(gesturer_xy_m[1] - observer_xy_m[1], gesturer_xy_m[0] - observer_xy_m[0])
    offset = float(wrap_angle_rad(beta_rad - towards))
    return float(wrap_angle_rad(towards + max(-max_offset_rad, min(max_offset_rad, offset))))


def observation_no_go(gesturer_xy_m: tuple[float, float], params: DriveParams) -> Disc:
    """Closer than this to the GA the gesture is hardly ever seen: the GA is then nearer than
    the Kinect's 0.4 m minimum range or only partly in view (calibration, d <= 0.5 m: 0 of all
    trials; docs/perception.md, observer part), and the arm is seen foreshortened."""
    return Disc(gesturer_xy_m[0], gesturer_xy_m[1], params.min_observation_distance_m)


def cells_keeping_gesturer_in_view(
    x_m: np.ndarray, y_m: np.ndarray, beta_rad: np.ndarray, gesturer_xy_m: tuple[float, float], max_offset_rad: float
) -> np.ndarray:
    """(ny, nx) bool: cells whose best heading beta (the FOV-overlap table's) is within
    ``max_offset_rad`` of facing the GA. Elsewhere the GA's sector and the GA itself do not
    fit into the 57 deg field of view together, and a gesture nobody sees points at nothing."""
    towards = np.arctan2(gesturer_xy_m[1] - y_m, gesturer_xy_m[0] - x_m)
    return np.abs(wrap_angle_rad(beta_rad - towards)) <= max_offset_rad


@dataclass(frozen=True)
class Approach:
    """A drive to a pose facing the object: ``path`` of poses, the goal, its time (s).
    ``final_leg_m``: the straight drive towards the object that ends the path (0 when the
    goal is itself a cell the robot may turn in). ``region_seen``: for a pick pose, whether
    the gripper's cone from the goal has been seen (pick_approach's ``region_clear``; True
    when not asked)."""

    path: list[Pose]
    goal: Pose
    t_motion_s: float
    final_leg_m: float = 0.0
    region_seen: bool = True


PickConstraint = Literal["input", "reach", "footprint", "neighbour", "route"]


@dataclass(frozen=True)
class NoApproach:
    """No pose to pick from, and which constraint failed first: ``reach`` (no position at a
    pick distance inside the room), ``footprint`` (the base touches something at every such
    position, or cannot get there straight), ``neighbour`` (from every remaining one another
    object would be picked instead), ``route`` (none of those can be reached), ``input``
    (poses not finite)."""

    constraint: PickConstraint
    reason: str


FINAL_LEG_STEP_M = 0.05
HEADING_STEP_RAD = math.radians(5.0)
REACH_SPARE_M = 0.05  # how far a perceived object centre may be from the true one (both ways)
CONE_SPARE_RAD = math.radians(2.0)  # the heading's own error, on top of what REACH_SPARE_M makes of a bearing


def cone_spare_rad(distance_m: np.ndarray | float) -> np.ndarray:
    """The angle kept to spare at the pick cone's edge for an object ``distance_m`` away: the
    bearing error of a centre REACH_SPARE_M off (larger the nearer it is: measured, a ball
    0.44 m away perceived 4 cm off was 5.7 deg nearer the cone than it looked, and was picked)
    plus CONE_SPARE_RAD for the heading."""
    d = np.maximum(np.asarray(distance_m, dtype=np.float64), REACH_SPARE_M)
    return np.arcsin(np.minimum(REACH_SPARE_M / d, 1.0)) + CONE_SPARE_RAD


def pick_headings_rad(params: DriveParams) -> np.ndarray:
    """The heading offsets a pick pose may take from facing the target: every 5 deg up to the
    gripper's half angle less the spare, so the target stays in the cone the world picks from
    (0 first)."""
    limit = max(params.pick_half_angle_rad - float(cone_spare_rad(params.pick_distance_m[1])), 0.0)
    steps = int(limit / HEADING_STEP_RAD + 1e-9)
    return np.array([0.0] + [sign * k * HEADING_STEP_RAD for k in range(1, steps + 1) for sign in (1.0, -1.0)])


def pick_approach(
    grid: OccupancyGrid,
    start: Pose,
    target_xy_m: tuple[float, float],
    params: DriveParams,
    motion: MotionParams,
    others: Sequence[Disc] = (),
    max_final_leg_m: float = 0.6,
    target_radius_m: float = 0.0,
    region_clear: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    unseen_cost_s: float = 8.0,
    neighbours: Sequence[Disc] | None = None,
) -> Approach | NoApproach:
    """The quickest way to a pose at a pick distance from the target with the target inside
    the gripper's cone, where the base as a box (its real footprint, box_clear) touches none
    of the ``others``, the target (a disc of ``target_radius_m``) nor the map's structure, and
    from which none of the ``neighbours`` (known objects; default ``others``) would be picked
    instead. The world picks
    the nearest object whose centre is within the reach band and the half angle of the
    heading (world_sim/gripper.py); here with 5 cm to spare both ways on distances and on
    bearings what 5 cm makes of them, plus 2 deg (``cone_spare_rad``).

    The heading need not face the target: it may turn up to the half angle less the spare
    from it (``pick_headings_rad``), as a person turns the gripper away from a neighbour so
    that only the target is in front of it; the offset costs twice the time of turning by it,
    so the target is faced squarely when that works as well. Between neighbours every 5 deg
    of heading changes which of them the box touches and which are in the cone.

    ``grid`` (objects grown by the approach disc) says where the robot may drive and turn. In
    clutter the pick pose itself is often inside that grown area although the box fits there:
    so the route may end in a straight final leg of up to ``max_final_leg_m`` along the pick
    heading, from a free cell where it turns to that heading, along which the box touches
    nothing (checked every 5 cm). Such a pose is taken only when no reachable pose in a free
    cell exists: from a free cell the robot can turn and leave without touching what it knows
    of, and what it forgot (a restart) it will not hit when it turns. Without such a pose:
    NoApproach naming the constraint that failed. A start outside the grid (a noisy pose at
    the room's edge) plans from the nearest cell.

    ``region_clear(goals, d_targets)``: per goal (N, 3), whether the floor where an object
    would be picked instead from there has been seen (floor_seen.ConeCheck); with it, the
    quickest pose whose
    region was seen is taken when it costs at most ``unseen_cost_s`` more than the quickest
    (a look from farther away costs about that), else the quickest, ``region_seen`` False."""
    if finite_problem((*start, *target_xy_m, target_radius_m), "start and target") is not None:
        return NoApproach("input", f"start {start} or target {target_xy_m} not finite")
    spec = grid.spec
    sx, sy = clamp_into_grid(spec, start[0], start[1])
    start = (sx, sy, float(start[2]))
    tx, ty = target_xy_m
    lo, hi = params.pick_distance_m
    picked_instead = others if neighbours is None else neighbours
    x_all, y_all = spec.cell_centers_m()
    # Only cells from which a leg can end in the band are candidates (a window round the target).
    window = np.hypot(x_all - tx, y_all - ty) <= hi + max_final_leg_m + spec.resolution_m
    cells = np.nonzero(window)
    x_m, y_m = x_all[cells], y_all[cells]
    facing = np.arctan2(ty - y_m, tx - x_m)
    solid = (*params.static_obstacles, *others, Disc(tx, ty, max(target_radius_m, 0.0)))
    x_lo, x_hi, y_lo, y_hi = spec.x_min_m, spec.x_max_m, spec.y_min_m, spec.y_max_m
    steps = round(max_final_leg_m / FINAL_LEG_STEP_M)
    passable = _passable_for_the_box(grid, solid, params)
    free = grid.free[cells]
    offsets = pick_headings_rad(params)
    leg_m = np.full((offsets.size, x_m.size), np.nan)  # per offset and cell: the shortest valid final leg
    seen = {"reach": False, "footprint": False, "neighbour": False}
    for k, offset in enumerate(offsets):
        heading = facing + offset
        dir_x, dir_y = np.cos(heading), np.sin(heading)
        swept_clear = free.copy()  # the box clear all the way from the cell to here
        for step in range(steps + 1):
            u = step * FINAL_LEG_STEP_M
            gx, gy = x_m + u * dir_x, y_m + u * dir_y
            d_goal = np.hypot(tx - gx, ty - gy)
            off_axis = np.abs(wrap_angle_rad(np.arctan2(ty - gy, tx - gx) - heading))
            inside = (gx >= x_lo) & (gx < x_hi) & (gy >= y_lo) & (gy < y_hi)
            iy, ix, _ = spec.cells_of(gx, gy)
            swept_clear &= inside & passable[iy, ix] & box_clear(gx, gy, heading, solid, params)
            in_cone = off_axis <= params.pick_half_angle_rad - cone_spare_rad(d_goal)
            in_band = inside & (d_goal >= lo) & (d_goal <= hi) & in_cone
            seen["reach"] |= bool(in_band.any())
            ok = in_band & swept_clear
            seen["footprint"] |= bool(ok.any())
            ok &= ~would_pick_another(gx, gy, heading, d_goal, picked_instead, params)
            seen["neighbour"] |= bool(ok.any())
            leg_m[k] = np.where(np.isnan(leg_m[k]) & ok, u, leg_m[k])
            if not swept_clear.any():
                break
    for constraint in ("reach", "footprint", "neighbour"):
        if not seen[constraint]:
            return NoApproach(constraint, _NO_APPROACH[constraint].format(x=tx, y=ty, n=len(others), lo=lo, hi=hi))
    arrivals = motion_field(free_start(grid, start, objects=solid), start, motion)
    cost = np.full(leg_m.shape, np.inf)
    arrival_heading = np.zeros(leg_m.shape, dtype=np.int64)
    offset_cost_s = 2.0 * np.abs(offsets) / motion.angular_speed_rad_s
    for k, offset in enumerate(offsets):
        if np.isnan(leg_m[k]).all():
            continue
        wanted = np.zeros(spec.shape)
        wanted[cells] = facing + offset
        t_motion, t_turn, heading_index = arrivals.best_arrival(wrap_angle_rad(wanted))
        total = t_motion[cells] + t_turn[cells] + np.nan_to_num(leg_m[k]) / motion.linear_speed_m_s
        cost[k] = np.where(np.isnan(leg_m[k]), np.inf, total + offset_cost_s[k])
        arrival_heading[k] = heading_index[cells]
    turnable = np.where(leg_m == 0.0, cost, np.inf)  # a pose it may turn in: leaving it is easy
    if np.isfinite(turnable).any():
        cost = turnable
    k, i = np.unravel_index(int(np.argmin(cost)), cost.shape)
    if not np.isfinite(cost[k, i]):
        return NoApproach("route", _NO_APPROACH["route"].format(x=tx, y=ty, n=len(others), lo=lo, hi=hi))

    def goal_of(k: int, i: int) -> Pose:
        yaw, u = float(wrap_angle_rad(facing[i] + offsets[k])), float(leg_m[k, i])
        return (float(x_m[i] + u * math.cos(yaw)), float(y_m[i] + u * math.sin(yaw)), yaw)

    region_seen = True
    if region_clear is not None:
        within = np.isfinite(cost) & (cost <= cost[k, i] + unseen_cost_s)
        ks, js = np.nonzero(within)
        yaws = wrap_angle_rad(facing[js] + offsets[ks])
        us = leg_m[ks, js]
        goals = np.column_stack([x_m[js] + us * np.cos(yaws), y_m[js] + us * np.sin(yaws), yaws])
        clear = region_clear(goals, np.hypot(goals[:, 0] - tx, goals[:, 1] - ty))
        if clear.any():
            best = int(np.argmin(np.where(clear, cost[ks, js], np.inf)))
            k, i = int(ks[best]), int(js[best])
        else:
            region_seen = False
    goal, u = goal_of(int(k), int(i)), float(leg_m[k, i])
    iy, ix = int(cells[0][i]), int(cells[1][i])
    path = arrivals.path_to(iy, ix, int(arrival_heading[k, i]), goal[2])
    if u > 0.0:
        path = [*path, goal]
    return Approach(path, goal, float(cost[k, i] - offset_cost_s[k]), u, region_seen)


SURVEY_MISS_COST_S = 10.0  # a survey pose's cost per unit fraction of the places it would not see
SURVEY_MAX_RANGE_M = 3.0  # farther, floor pixels are too sparse to show a small object's footprint
SURVEY_MIN_SEEN = 0.5
SURVEY_CELLS = 400  # the quickest cells in the distance band whose view is predicted
SURVEY_POINTS = 48


def survey_approach(
    grid: OccupancyGrid,
    start: Pose,
    places_xy_m: np.ndarray,
    params: DriveParams,
    motion: MotionParams,
    known: Sequence[Disc] = (),
    avoid_xy_m: Sequence[tuple[float, float]] = (),
    min_seen: float = SURVEY_MIN_SEEN,
    miss_cost_s: float = SURVEY_MISS_COST_S,
) -> Approach | NoApproach:
    """A pose to look at ``places_xy_m`` (N, 2) from before a pick: the places in the
    gripper's cone nobody has seen yet (floor_seen.unseen_places). A free, reachable cell
    facing their centre, from which as many as possible are in the camera's view (farther
    than the near blind zone, ``blind_radius_m``, nearer than SURVEY_MAX_RANGE_M, inside the
    field of view) with the sight line passing no ``known`` disc; cost: the drive's time plus
    ``miss_cost_s`` (SURVEY_MISS_COST_S) times the fraction predicted unseen. Cells within 0.3 m
    of ``avoid_xy_m`` (where it looked from already) are left out. NoApproach("route") when no
    cell would show at least ``min_seen`` (SURVEY_MIN_SEEN) of them. Hand-written 2-D visibility: the
    occluders are a few discs, the places a few dozen points."""
    if places_xy_m.shape[0] == 0 or finite_problem((*start, *places_xy_m.ravel()), "start and places") is not None:
        return NoApproach("input", "no finite places to look at")
    spec = grid.spec
    sx, sy = clamp_into_grid(spec, start[0], start[1])
    start = (sx, sy, float(start[2]))
    if places_xy_m.shape[0] > SURVEY_POINTS:
        places_xy_m = places_xy_m[np.linspace(0, places_xy_m.shape[0] - 1, SURVEY_POINTS).astype(int)]
    focus = places_xy_m.mean(axis=0)
    spread = float(np.max(np.hypot(*(places_xy_m - focus).T)))
    arrivals = motion_field(free_start(grid, start, objects=(*params.static_obstacles, *known)), start, motion)
    x_m, y_m = spec.cell_centers_m()
    facing = np.arctan2(focus[1] - y_m, focus[0] - x_m)
    t_motion, t_turn, heading_index = arrivals.best_arrival(facing)
    t_total = t_motion + t_turn
    d_focus = np.hypot(x_m - focus[0], y_m - focus[1])
    near, far = params.blind_radius_m + 0.05, min(params.view.band_from_base_m(0.0)[1], SURVEY_MAX_RANGE_M)
    ok = grid.free & np.isfinite(t_total) & (d_focus >= near) & (d_focus <= far + spread)
    for ax, ay in avoid_xy_m:
        ok &= np.hypot(x_m - ax, y_m - ay) > 0.3
    if not ok.any():
        return NoApproach("route", "no free cell to look at the pick region from")
    cells = np.nonzero(ok)
    order = np.argsort(t_total[cells], kind="stable")[:SURVEY_CELLS]
    iy, ix = cells[0][order], cells[1][order]
    vx, vy, yaw = x_m[iy, ix][:, None], y_m[iy, ix][:, None], facing[iy, ix][:, None]
    cx, cy = vx + params.view.forward_m * np.cos(yaw), vy + params.view.forward_m * np.sin(yaw)
    px, py = places_xy_m[:, 0][None, :], places_xy_m[:, 1][None, :]
    distance = np.hypot(px - vx, py - vy)
    bearing = np.abs(wrap_angle_rad(np.arctan2(py - cy, px - cx) - yaw))
    visible = (distance >= near) & (distance <= far) & (bearing <= params.view.half_hfov_rad - math.radians(3.0))
    for disc in known:
        if disc.radius_m <= 0.0:
            continue
        # the sight line from the camera to a place passes through the disc before the place
        lx, ly = px - cx, py - cy
        length2 = np.maximum(lx * lx + ly * ly, 1e-12)
        t = np.clip(((disc.x_m - cx) * lx + (disc.y_m - cy) * ly) / length2, 0.0, 1.0)
        miss = np.hypot(cx + t * lx - disc.x_m, cy + t * ly - disc.y_m)
        own = np.hypot(px - disc.x_m, py - disc.y_m) <= disc.radius_m + 0.05
        visible &= own | (miss > disc.radius_m)
    seen_fraction = visible.mean(axis=1)
    cost = np.where(seen_fraction >= min_seen, t_total[iy, ix] + miss_cost_s * (1.0 - seen_fraction), np.inf)
    best = int(np.argmin(cost))
    if not np.isfinite(cost[best]):
        return NoApproach("route", "no reachable pose shows the pick region")
    goal = (float(vx[best, 0]), float(vy[best, 0]), float(yaw[best, 0]))
    path = arrivals.path_to(int(iy[best]), int(ix[best]), int(heading_index[iy[best], ix[best]]), goal[2])
    return Approach(path, goal, float(t_total[iy[best], ix[best]]))


_NO_APPROACH = {
    "reach": "no position {lo:.2f}-{hi:.2f} m from ({x:.2f}, {y:.2f}) inside the room (the arm's reach)",
    "footprint": "the base touches an obstacle at every pick position next to ({x:.2f}, {y:.2f}) "
    "({n} known objects nearby or in the way)",
    "neighbour": "from every free pick position next to ({x:.2f}, {y:.2f}) another object would be picked instead",
    "route": "no free route to any pick position next to ({x:.2f}, {y:.2f})",
}


def _passable_for_the_box(grid: OccupancyGrid, solid: Sequence[Disc], params: DriveParams) -> np.ndarray:
    """Cells the final leg's centre may cross: free ones, and blocked ones only near a disc of
    ``solid`` (the box is checked against those exactly). What else blocks the grid (the
    gesturer's no-go buffer, zones the caller keeps out) stays closed to the leg too."""
    x_m, y_m = grid.spec.cell_centers_m()
    near = np.zeros(grid.spec.shape, dtype=bool)
    grow_m = params.footprint_radius_m + params.safety_margin_m + grid.spec.resolution_m
    for disc in solid:
        near |= np.hypot(x_m - disc.x_m, y_m - disc.y_m) <= disc.radius_m + grow_m
    return grid.free | near


def would_pick_another(
    x_m: np.ndarray, y_m: np.ndarray, facing: np.ndarray, d_target: np.ndarray, others: Sequence[Disc], params
) -> np.ndarray:
    """Per position: some other known object is nearer than the target, in reach and within
    the half angle (5 cm and ``cone_spare_rad`` to spare), so the world would pick it instead."""
    blocked = np.zeros(np.shape(x_m), dtype=bool)
    for other in others:
        d_other = np.hypot(x_m - other.x_m, y_m - other.y_m)
        bearing = np.arctan2(other.y_m - y_m, other.x_m - x_m)
        in_cone = np.abs(wrap_angle_rad(bearing - facing)) <= params.pick_half_angle_rad + cone_spare_rad(d_other)
        in_reach = (d_other >= params.pick_reach_m[0] - REACH_SPARE_M) & (
            d_other <= params.pick_reach_m[1] + REACH_SPARE_M
        )
        blocked |= in_cone & in_reach & (d_other <= d_target + REACH_SPARE_M)
    return blocked


BACK_STEP_M = 0.05


def room_to_back_m(pose: Pose, facing_rad: float, keep_off: Sequence[Disc], drive: DriveParams) -> float:
    """How far (m) the base, turned to ``facing_rad`` at ``pose``, can back straight up: its
    box (approach.box_clear, checked every 5 cm) touching none of ``keep_off`` nor the map's
    structure, its footprint inside the room."""
    assert drive.workspace_m is not None, "DriveParams.workspace_m: the prior map's bounds (P-6.8)"
    x0, x1, y0, y1 = drive.workspace_m
    inset = drive.footprint_radius_m
    c, s = -math.cos(facing_rad), -math.sin(facing_rad)
    solid = (*drive.static_obstacles, *keep_off)
    room = 0.0
    for step in range(1, 41):
        u = step * BACK_STEP_M
        x, y = pose[0] + u * c, pose[1] + u * s
        if not (x0 + inset <= x <= x1 - inset and y0 + inset <= y <= y1 - inset):
            break
        if not box_clear(np.array([x]), np.array([y]), np.array([facing_rad]), solid, drive)[0]:
            break
        room = u
    return room
