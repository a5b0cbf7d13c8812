"""From what the GA saw to where it points from: executes the policy's PlanPointingPose intent.

Builds the planning scene from the prior map and the sighting alone (never from ground truth):
the map's bounds are the grid, its static structure obstacle discs (P-6.8); every detected
object centroid is an obstacle disc of an assumed radius (the GA's 2-D detector gives no
footprint) grown by the GA's own radius and a margin; the observer's positioning-system pose,
when known, and the pointing poses of earlier failed rounds are no-go discs. Then the
Planning core's expected-time planner (Sec. IV-C) picks the pose, and its path becomes
FollowPath waypoints.

Pure: numpy, scipy (through unknown_obstacles) and the planning library. Lengths in metres,
angles in radians, world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agents.gesturer.policy_types import PlanComputed, PlannedPose, PlanPointingPose
from agents.gesturer.search import SearchParams
from agents.gesturer.unknown_obstacles import UnknownObjectParams, unknown_objects
from agents.planning.gesture_plan import PointingParams, PointingPlan, plan_pointing
from agents.planning.grid import Disc, GridSpec, OccupancyGrid, build_occupancy
from agents.planning.lattice import path_waypoints
from protocol.messages.geometry import PlanarPose


@dataclass(frozen=True)
class SceneParams:
    """The GA's map and body for planning: the map's bounds (m), grid resolution, radii.

    ``object_radius_m`` is the footprint assumed for a detected object; ``observer_radius_m``
    the observer's footprint; ``avoid_radius_m`` the radius round a failed pose not to point from;
    ``static_discs`` the prior map's structure (agents/planning/static_map.py);
    ``max_pointing_range_m`` the farthest (base centre to target) to point from: at the pointing
    pose the GA's camera must confirm the target, and beyond the search's ``reach_m`` its
    detector often does not (multi-task seed 16 and open-room seed 18, seeds 12-23: planned
    from 3.3 and 4.4 m, not confirmed three times, gave up). ``min_pointing_range_m`` the
    nearest: under the camera's near limit the confirm look cannot see the target either
    (multi-task seed 47: planned 0.31, 0.35 and 0.39 m from the block, not confirmed three
    times, gave up); 0 for none.
    ``pointing`` carries the speeds, kappa and the pointing origin height (the GA's shoulder,
    from its RobotDescription: GesturerSettings.scene_params passes it).
    ``unknown_objects``: which of the things it cannot recognise count as objects in the
    success model (agents/gesturer/unknown_obstacles.py).
    """

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    resolution_m: float = 0.1
    footprint_radius_m: float = 0.15
    object_radius_m: float = 0.1
    observer_radius_m: float = 0.35
    safety_margin_m: float = 0.05
    avoid_radius_m: float = 0.3
    max_pointing_range_m: float = SearchParams.reach_m
    min_pointing_range_m: float = 0.0
    pointing: PointingParams = field(default_factory=PointingParams)
    static_discs: tuple[Disc, ...] = ()
    unknown_objects: UnknownObjectParams = field(default_factory=UnknownObjectParams)

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_pointing_range_m <= self.max_pointing_range_m:
            raise ValueError(
                f"SceneParams: 0 <= min_pointing_range_m ({self.min_pointing_range_m}) <= max_pointing_range_m"
                f" ({self.max_pointing_range_m}) required"
            )


def planning_grid(
    params: SceneParams,
    objects_xyz_m: np.ndarray,
    observer_xy_m: tuple[float, float] | None = None,
    obstacles: tuple[Disc, ...] = (),
) -> OccupancyGrid:
    """Occupancy for the GA's centre from the map's bounds (a footprint inside them) and
    structure, perceived objects (n, 3), the observer and ``obstacles`` it cannot recognise
    (learnt from bumps). Failed poses are not
    in it: the GA may drive through them, it does not point from them (``failed_pose_cells``)."""
    spec = GridSpec.from_bounds(params.x_min_m, params.x_max_m, params.y_min_m, params.y_max_m, params.resolution_m)
    objects = [Disc(float(x), float(y), params.object_radius_m) for x, y, _ in np.asarray(objects_xyz_m, dtype=float)]
    objects += params.static_discs
    objects += obstacles
    no_go: list[Disc] = []
    if observer_xy_m is not None:
        no_go.append(
            Disc(
                observer_xy_m[0],
                observer_xy_m[1],
                params.observer_radius_m + params.footprint_radius_m + params.safety_margin_m,
            )
        )
    grid = build_occupancy(spec, objects, params.footprint_radius_m + params.safety_margin_m, no_go)
    # the map's bounds keep the GA's centre a footprint inside them, as the world checks a
    # path (multi-task seed 72: a pose planned 0.05 m from the wall, refused three times)
    x_m, y_m = spec.cell_centers_m()
    r = params.footprint_radius_m
    outside = (
        (x_m - r < params.x_min_m)
        | (x_m + r > params.x_max_m)
        | (y_m - r < params.y_min_m)
        | (y_m + r > params.y_max_m)
    )
    return OccupancyGrid(spec, grid.occupied | outside)


def failed_pose_cells(grid: OccupancyGrid, avoid: tuple[PlanarPose, ...], radius_m: float) -> np.ndarray:
    """(ny, nx) bool: the cells within ``radius_m`` of a pose that failed (a pointing pose of
    an earlier round, a pose found unreachable): not to point from, free to drive through.
    When they were closed to the base instead, a GA still standing at a failed pose could not
    leave it (the planner frees the start cell only) and pointed from it again: occluders seed
    1 pointed nine times from one pose, P 0.41-0.42 in rounds 2 and 3, three objects on one
    line from there; a new round wants a new view."""
    x_m, y_m = grid.spec.cell_centers_m()
    cells = np.zeros(grid.occupied.shape, dtype=bool)
    for pose in avoid:
        cells |= (x_m - pose.x_m) ** 2 + (y_m - pose.y_m) ** 2 <= radius_m**2
    return cells


def planned_pose(plan: PointingPlan) -> PlannedPose:
    """The plan's optimum as FollowPath input: the positions where the path turns, after the start."""
    points = path_waypoints(plan.path)
    best = plan.best
    return PlannedPose(
        tuple(points),
        PlanarPose(x_m=best.x_m, y_m=best.y_m, yaw_rad=best.yaw_rad),
        float(best.success),
        float(best.t_total_s),
    )


def plan_pointing_pose(
    intent: PlanPointingPose, params: SceneParams, observer_xy_m: tuple[float, float] | None = None
) -> tuple[PlanComputed, PointingPlan | None]:
    """Answer a PlanPointingPose: the event for the policy, and the full plan (maps for
    visualization as foxglove.Grid, the max-success and stay baselines), None if it failed."""
    grid = planning_grid(params, intent.sighting.objects_xyz_m, observer_xy_m, intent.obstacles)
    return plan_on_grid(intent, grid, params)


def plan_on_grid(
    intent: PlanPointingPose, grid: OccupancyGrid, params: SceneParams
) -> tuple[PlanComputed, PointingPlan | None]:
    """``plan_pointing_pose`` over a given occupancy grid (a caller's extra no-go cells). The
    success model (eq 3) counts every object of the sighting and the object-sized unknown
    things among ``intent.seen``: the observer sees those too, and may take one for
    the target."""
    sighting = intent.sighting
    objects_xyz_m = np.vstack(
        [sighting.objects_xyz_m, unknown_objects(intent.seen, sighting.objects_xyz_m, params.unknown_objects)]
    )
    start = (intent.base.x_m, intent.base.y_m, intent.base.yaw_rad)
    failed = failed_pose_cells(grid, intent.avoid, params.avoid_radius_m)
    x_m, y_m = grid.spec.cell_centers_m()
    target_x, target_y = (float(c) for c in sighting.target_xyz_m[:2])
    range_sq_m2 = (x_m - target_x) ** 2 + (y_m - target_y) ** 2
    too_far = range_sq_m2 > params.max_pointing_range_m**2
    too_near = range_sq_m2 < params.min_pointing_range_m**2
    plan: PointingPlan | None = None
    error = "no plan"
    # The wanted poses first; with none, a farther one, then a nearer or a failed one, rather
    # than no plan.
    for no_pointing in (failed | too_far | too_near, failed | too_near, failed, None):
        try:
            plan = plan_pointing(grid, start, objects_xyz_m, sighting.target_index, params.pointing, no_pointing)
        except ValueError as problem:
            error = str(problem)
            continue
        if math.isfinite(plan.best.t_total_s):
            break
    if plan is None:
        return PlanComputed(intent.request_id, None, error), None
    if not math.isfinite(plan.best.t_total_s):
        return PlanComputed(intent.request_id, None, "no reachable pose with a chance of success"), None
    return PlanComputed(intent.request_id, planned_pose(plan)), plan
