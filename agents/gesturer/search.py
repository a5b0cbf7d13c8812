"""Active search for a target not in view: a full circle on the spot, then next-best views.

The GA knows its camera from its RobotDescription (mount, field of view, image size, P-6.7)
and the room from the prior map (bounds and static structure, P-6.8); nothing else of the
room. The search keeps a coverage grid over the map: per floor cell the probability that a
target standing there was missed by every look so far (1 before any look). A look from a base
pose multiplies it, on the cells its camera sees, by the detector's miss probability at that
range (``SearchParams``): sure within ``sure_m``, unsure up to ``reach_m``, blind beyond and
behind static structure. A cell counts as covered once its miss probability is at most
``covered_miss``.

The search first turns on the spot through headings spaced by less than the horizontal field
of view (``circle_headings``: no gaps, whatever the start heading), then drives to the
reachable pose (cell and heading, the lattice planner's time-optimal motion) whose view covers
most uncovered floor per second of driving and looking (a greedy next-best view). The floor
within the camera's near limit around the GA is uncovered, so a target too close to see
draws the GA away from it and back. It ends when no reachable view covers at least
``min_gain_cells`` more floor (the reachable room is covered), or after ``max_views``.

Pure: numpy and the planning library. Metres, radians, seconds, world frame (z up).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agents.planning.grid import Disc, GridSpec, OccupancyGrid, build_occupancy, free_start
from agents.planning.lattice import STAY_INDEX, MotionParams, motion_field, path_waypoints
from protocol.frames import Pinhole
from protocol.kinematics import RobotBody
from protocol.messages.geometry import PlanarPose


@dataclass(frozen=True)
class SearchParams:
    """How the search models the detector and when it stops.

    ``sure_m``/``reach_m``: ranges (from the base centre) within which a look detects a target
    with probability ``p_sure`` / ``p_far``; ``covered_miss``: a cell is covered once its
    miss probability is at most this; ``circle_overlap``: the circle's heading step is this
    fraction of the horizontal field of view; ``candidate_step_cells`` and ``n_headings``: the
    viewpoints tried (every k-th cell, headings evenly spaced); ``look_s``: the cost of one
    look besides driving (capture, detection); ``min_gain_cells``: a view must cover at least
    this much more floor (cells) to be worth driving to; ``max_views``: looks per search;
    ``shortlist``: at most this many views re-scored exactly (best estimates first).
    """

    sure_m: float = 1.8
    reach_m: float = 2.8
    p_sure: float = 0.85
    p_far: float = 0.5
    covered_miss: float = 0.25
    circle_overlap: float = 0.8
    candidate_step_cells: int = 2
    n_headings: int = 8
    look_s: float = 3.0
    min_gain_cells: float = 3.0
    max_views: int = 60
    shortlist: int = 400

    def __post_init__(self) -> None:
        if not 0.0 < self.sure_m <= self.reach_m:
            raise ValueError("SearchParams: 0 < sure_m <= reach_m required")
        if not (0.0 < self.p_far <= self.p_sure < 1.0):
            raise ValueError("SearchParams: 0 < p_far <= p_sure < 1 required")
        if not 0.0 < self.circle_overlap < 1.0:
            raise ValueError("SearchParams: circle_overlap must be in (0, 1)")


@dataclass(frozen=True)
class SearchMap:
    """The room as the search sees it: the grid, the cells the GA's centre may not enter
    (structure grown by the footprint and a margin), and the cells that block the view
    (structure itself)."""

    spec: GridSpec
    blocked: np.ndarray
    opaque: np.ndarray
    clearance_m: float

    @classmethod
    def from_prior_map(
        cls,
        bounds: tuple[float, float, float, float],
        structure: tuple[Disc, ...],
        footprint_radius_m: float,
        resolution_m: float = 0.1,
        margin_m: float = 0.05,
    ) -> SearchMap:
        """From the PriorMap's bounds (x_min, x_max, y_min, y_max) and its structure as discs
        (agents/planning/static_map.py)."""
        spec = GridSpec.from_bounds(*bounds, resolution_m)
        clearance_m = footprint_radius_m + margin_m
        blocked = build_occupancy(spec, structure, clearance_m).occupied
        x_m, y_m = spec.cell_centers_m()
        edge = (
            (x_m - spec.x_min_m < clearance_m)
            | (spec.x_max_m - x_m < clearance_m)
            | (y_m - spec.y_min_m < clearance_m)
            | (spec.y_max_m - y_m < clearance_m)
        )
        opaque = build_occupancy(spec, structure, 0.0).occupied
        return cls(spec, blocked | edge, opaque, clearance_m)


@dataclass(frozen=True)
class ViewTemplate:
    """The floor the camera sees from a base at the origin facing +x: sample points (k, 2) in
    the base frame (metres) and their distance from the base centre (k,)."""

    points_xy_m: np.ndarray
    distance_m: np.ndarray
    camera_xy_m: tuple[float, float]
    step_m: float


def view_template(body: RobotBody, reach_m: float, step_m: float = 0.05) -> ViewTemplate:
    """Floor points within ``reach_m`` whose image falls inside the described camera's frame
    (protocol/frames.py's intrinsics of the described image size, the mount's transform)."""
    camera = body.camera
    pinhole = Pinhole.from_description(camera)
    cam2base = body.cam2base
    base2cam = np.linalg.inv(cam2base)
    ticks = np.arange(-reach_m, reach_m + step_m / 2, step_m)
    gx, gy = np.meshgrid(ticks, ticks)
    points = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size), np.ones(gx.size)], axis=0)
    in_cam = base2cam @ points
    z = in_cam[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = pinhole.fx_px * in_cam[0] / z + pinhole.cx_px
        v = pinhole.fy_px * in_cam[1] / z + pinhole.cy_px
    distance = np.hypot(points[0], points[1])
    inside = (
        (z > 0.05)
        & (u >= 0)
        & (u <= pinhole.width_px - 1)
        & (v >= 0)
        & (v <= pinhole.height_px - 1)
        & (distance <= reach_m)
    )
    camera_xy = (float(cam2base[0, 3]), float(cam2base[1, 3]))
    return ViewTemplate(np.stack([points[0][inside], points[1][inside]], axis=1), distance[inside], camera_xy, step_m)


def circle_headings(start_yaw_rad: float, hfov_rad: float, overlap: float = 0.8) -> tuple[float, ...]:
    """Headings after ``start_yaw_rad`` that, with it, cover the full circle: n views evenly
    spaced by 2 pi / n <= ``overlap`` * hfov, so neighbouring views overlap (no gaps)."""
    if not 0.0 < hfov_rad < 2.0 * math.pi:
        raise ValueError(f"hfov_rad must be in (0, 2 pi), got {hfov_rad}")
    n = max(1, math.ceil(2.0 * math.pi / (overlap * hfov_rad)))
    return tuple(math.remainder(start_yaw_rad + k * 2.0 * math.pi / n, 2.0 * math.pi) for k in range(1, n))


def detection_probability(distance_m: np.ndarray, params: SearchParams) -> np.ndarray:
    """The detector's chance of finding a target at ``distance_m`` from the base (in view)."""
    d = np.asarray(distance_m, dtype=np.float64)
    return np.where(d <= params.sure_m, params.p_sure, np.where(d <= params.reach_m, params.p_far, 0.0))


def _world_points(template: ViewTemplate, base: PlanarPose) -> np.ndarray:
    c, s = math.cos(base.yaw_rad), math.sin(base.yaw_rad)
    px, py = template.points_xy_m[:, 0], template.points_xy_m[:, 1]
    return np.stack([base.x_m + c * px - s * py, base.y_m + s * px + c * py], axis=1)


def seen_cells(
    search_map: SearchMap, template: ViewTemplate, base: PlanarPose, params: SearchParams
) -> tuple[np.ndarray, np.ndarray]:
    """The cells (flat indices) a look from ``base`` sees and the detection probability on
    each; cells behind static structure (on the line from the camera) are not seen."""
    spec = search_map.spec
    points = _world_points(template, base)
    iy, ix, inside = spec.cells_of(points[:, 0], points[:, 1])
    flat = (iy * spec.nx + ix)[inside]
    p = detection_probability(template.distance_m[inside], params)
    if flat.size == 0:
        return flat, p
    order = np.argsort(-p, kind="stable")  # keep each cell's best (nearest) sample
    cells, first = np.unique(flat[order], return_index=True)
    p = p[order][first]
    c, s = math.cos(base.yaw_rad), math.sin(base.yaw_rad)
    cam_x = base.x_m + c * template.camera_xy_m[0] - s * template.camera_xy_m[1]
    cam_y = base.y_m + s * template.camera_xy_m[0] + c * template.camera_xy_m[1]
    if search_map.opaque.any():
        cy, cx = np.divmod(cells, spec.nx)
        tx = spec.x_min_m + (cx + 0.5) * spec.resolution_m
        ty = spec.y_min_m + (cy + 0.5) * spec.resolution_m
        fractions = np.linspace(0.0, 1.0, 24)[1:-1, None]
        sx, sy = cam_x + fractions * (tx - cam_x), cam_y + fractions * (ty - cam_y)
        sy_i, sx_i, sin = spec.cells_of(sx, sy)
        hit = search_map.opaque[sy_i, sx_i] & sin & ((sy_i * spec.nx + sx_i) != cells[None, :])
        clear = ~hit.any(axis=0)
        cells, p = cells[clear], p[clear]
    return cells, p


def fresh_coverage(search_map: SearchMap) -> np.ndarray:
    """Miss probability 1 on every cell a target may stand on (not structure), 0 elsewhere."""
    return np.where(search_map.opaque, 0.0, 1.0)


def after_look(
    coverage: np.ndarray, search_map: SearchMap, template: ViewTemplate, base: PlanarPose, params: SearchParams
) -> np.ndarray:
    """The coverage after a look from ``base`` that did not find the target (a new array)."""
    cells, p = seen_cells(search_map, template, base, params)
    updated = coverage.copy().ravel()
    updated[cells] *= 1.0 - p
    return updated.reshape(coverage.shape)


def uncovered(coverage: np.ndarray, params: SearchParams) -> np.ndarray:
    """Where a target could still stand unseen: miss probability above ``covered_miss``."""
    return coverage > params.covered_miss


@dataclass(frozen=True)
class SearchMove:
    """Where to look next: drive through ``waypoints_xy_m`` (empty: turn on the spot) and face
    ``yaw_rad``; ``gain_cells`` the uncovered floor the view is expected to cover,
    ``t_s`` the motion time."""

    waypoints_xy_m: tuple[tuple[float, float], ...]
    yaw_rad: float
    gain_cells: float
    t_s: float


def drivable(search_map: SearchMap, obstacles: Sequence[Disc], base: PlanarPose) -> OccupancyGrid:
    """Where the GA's centre may go: off the map's structure and off ``obstacles`` grown by
    the clearance, with the way out of a grown disc the GA stands in left open
    (planning.grid.free_start: only cells no nearer to any obstacle than it is). A bump met
    in the blind zone leaves the GA inside the contact's grown disc even after it backed up;
    without the way out nothing was reachable, and the search turned on the spot until its
    budget ran out (clutter seed 94)."""
    spec = search_map.spec
    grown = build_occupancy(spec, tuple(obstacles), search_map.clearance_m)
    iy, ix = spec.cell_of(base.x_m, base.y_m)
    if grown.occupied[iy, ix]:  # inside: the way out only, no cell nearer to anything
        radius_m = search_map.clearance_m + spec.resolution_m
        grown = free_start(grown, (base.x_m, base.y_m), radius_m, tuple(obstacles), keep_own=False)
    return OccupancyGrid(spec, search_map.blocked | grown.occupied)


def next_view(
    coverage: np.ndarray,
    search_map: SearchMap,
    template: ViewTemplate,
    base: PlanarPose,
    params: SearchParams,
    motion: MotionParams,
    obstacles: tuple[Disc, ...] = (),
) -> SearchMove | None:
    """The reachable pose whose look covers most uncovered floor per second (motion time from
    the lattice planner plus ``look_s``), avoiding the map's structure and ``obstacles`` (the
    objects it saw, what it bumped into, other robots); None when no view gains
    ``min_gain_cells``: the reachable room is covered."""
    spec = search_map.spec
    grid = drivable(search_map, obstacles, base)
    try:
        field = motion_field(grid, (base.x_m, base.y_m, base.yaw_rad), motion)
    except ValueError:
        return None
    reachable = field.reachable()
    step = max(1, params.candidate_step_cells)
    mask = np.zeros(spec.shape, dtype=bool)
    mask[::step, ::step] = True
    mask[field.start_cell] = True
    iy, ix = np.nonzero(reachable & mask)
    if iy.size == 0:
        return None
    open_cells = uncovered(coverage, params).ravel()
    weight = np.where(open_cells, coverage.ravel(), 0.0)
    p = detection_probability(template.distance_m, params)
    cell_area = (template.step_m / spec.resolution_m) ** 2  # cells per template sample
    px, py = template.points_xy_m[:, 0], template.points_xy_m[:, 1]
    cx = spec.x_min_m + (ix + 0.5) * spec.resolution_m
    cy = spec.y_min_m + (iy + 0.5) * spec.resolution_m
    shortlist: list[tuple[float, int, float, float]] = []  # (utility, candidate, yaw, time)
    for yaw in np.linspace(-math.pi, math.pi, params.n_headings, endpoint=False):
        c, s = math.cos(yaw), math.sin(yaw)
        wx = cx[:, None] + c * px[None, :] - s * py[None, :]
        wy = cy[:, None] + s * px[None, :] + c * py[None, :]
        gy, gx, inside = spec.cells_of(wx, wy)
        gain = (np.where(inside, weight[gy * spec.nx + gx], 0.0) * p[None, :]).sum(axis=1) * cell_area
        t_motion, t_turn, _ = field.best_arrival(np.full(spec.shape, yaw))
        t_s = (t_motion + t_turn)[iy, ix]
        utility = np.where(gain >= params.min_gain_cells, gain / (t_s + params.look_s), -np.inf)
        for k in np.flatnonzero(np.isfinite(utility)):
            shortlist.append((float(utility[k]), int(k), float(yaw), float(t_s[k])))
    # The template ignores what blocks the view: the best views by the estimate are re-scored
    # with the structure's occlusion (seen_cells), best first, until no estimate can beat the
    # best exact score (occlusion only lowers a gain), so a view facing a wall is not chosen.
    best: tuple[float, int, float, float] | None = None
    for estimate, k, yaw, t_s in sorted(shortlist, reverse=True)[: params.shortlist]:
        if best is not None and estimate <= best[0]:
            break
        cells, p_cells = seen_cells(
            search_map, template, PlanarPose(x_m=float(cx[k]), y_m=float(cy[k]), yaw_rad=yaw), params
        )
        gain_cells = float((weight[cells] * p_cells).sum())
        utility = gain_cells / (t_s + params.look_s)
        if gain_cells >= params.min_gain_cells and (best is None or utility > best[0]):
            best = (utility, k, yaw, gain_cells)
    if best is None:
        return None
    _, k, yaw, gain_cells = best
    final = np.full(spec.shape, yaw)
    t_motion, t_turn, heading = field.best_arrival(final)
    cell = (int(iy[k]), int(ix[k]))
    t_s = float(t_motion[cell] + t_turn[cell])
    if int(heading[cell]) == STAY_INDEX:
        return SearchMove((), yaw, gain_cells, t_s)
    path = field.path_to(cell[0], cell[1], int(heading[cell]), yaw)
    return SearchMove(tuple(path_waypoints(path)), yaw, gain_cells, t_s)


def uncovered_near(
    coverage: np.ndarray,
    search_map: SearchMap,
    xy_m: tuple[float, float],
    inner_m: float,
    outer_m: float,
    params: SearchParams,
) -> bool:
    """Whether floor a target may stand on lies uncovered between ``inner_m`` and ``outer_m``
    (metres) of ``xy_m``: round a GA that only turned on the spot, the ring under its camera's
    near limit, which no look from there sees."""
    x_m, y_m = search_map.spec.cell_centers_m()
    distance_m = np.hypot(x_m - xy_m[0], y_m - xy_m[1])
    ring = (distance_m >= inner_m) & (distance_m <= outer_m) & ~search_map.opaque
    return bool((uncovered(coverage, params) & ring).any())


def covered_fraction(coverage: np.ndarray, search_map: SearchMap, params: SearchParams) -> float:
    """The share of the map's floor (not structure) that is covered, 0..1."""
    floor = ~search_map.opaque
    total = int(floor.sum())
    return float((~uncovered(coverage, params) & floor).sum()) / total if total else 1.0
