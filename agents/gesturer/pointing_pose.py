"""From what the GA saw to where it points from: executes the policy's PlanPointingPose intent.

Builds the planning scene from the prior map and the sighting alone (never from ground truth):
the map's bounds are the grid, its static structure obstacle discs (P-6.8); every detected
object centroid is an obstacle disc of an assumed radius (the GA's 2-D detector gives no
footprint) grown by the GA's own radius and a margin; the observer's positioning-system pose,
when known, and the pointing poses of earlier failed rounds are no-go discs. Then the
Planning core's expected-time planner (Sec. IV-C) picks the pose, and its path becomes
FollowPath waypoints.

Pure: numpy and the planning library only. Lengths in metres, angles in radians, world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agents.gesturer.policy_types import PlanComputed, PlannedPose, PlanPointingPose
from agents.planning.gesture_plan import PointingParams, PointingPlan, plan_pointing
from agents.planning.grid import Disc, GridSpec, OccupancyGrid, build_occupancy
from agents.planning.lattice import path_waypoints
from protocol.messages.geometry import PlanarPose


@dataclass(frozen=True)
class SceneParams:
    """The GA's map and body for planning: the map's bounds (m), grid resolution, radii.

    ``object_radius_m`` is the footprint assumed for a detected object; ``observer_radius_m``
    the observer's footprint; ``avoid_radius_m`` the no-go radius around a failed pose;
    ``static_discs`` the prior map's structure (agents/planning/static_map.py).
    ``pointing`` carries the speeds, kappa and the pointing origin height (the GA's shoulder,
    from its RobotDescription: GesturerSettings.scene_params passes it).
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
    pointing: PointingParams = field(default_factory=PointingParams)
    static_discs: tuple[Disc, ...] = ()


def planning_grid(
    params: SceneParams,
    objects_xyz_m: np.ndarray,
    avoid: tuple[PlanarPose, ...] = (),
    observer_xy_m: tuple[float, float] | None = None,
    obstacles: tuple[Disc, ...] = (),
) -> OccupancyGrid:
    """Occupancy for the GA's centre from the map's structure, perceived objects (n, 3), failed
    poses, the observer and ``obstacles`` it cannot recognise (learnt from bumps)."""
    spec = GridSpec.from_bounds(params.x_min_m, params.x_max_m, params.y_min_m, params.y_max_m, params.resolution_m)
    objects = [Disc(float(x), float(y), params.object_radius_m) for x, y, _ in np.asarray(objects_xyz_m, dtype=float)]
    objects += params.static_discs
    objects += obstacles
    no_go = [Disc(p.x_m, p.y_m, params.avoid_radius_m) for p in avoid]
    if observer_xy_m is not None:
        no_go.append(
            Disc(
                observer_xy_m[0],
                observer_xy_m[1],
                params.observer_radius_m + params.footprint_radius_m + params.safety_margin_m,
            )
        )
    return build_occupancy(spec, objects, params.footprint_radius_m + params.safety_margin_m, no_go)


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
    grid = planning_grid(params, intent.sighting.objects_xyz_m, intent.avoid, observer_xy_m, intent.obstacles)
    return plan_on_grid(intent, grid, params)


def plan_on_grid(
    intent: PlanPointingPose, grid: OccupancyGrid, params: SceneParams
) -> tuple[PlanComputed, PointingPlan | None]:
    """``plan_pointing_pose`` over a given occupancy grid (a caller's extra no-go cells)."""
    sighting = intent.sighting
    start = (intent.base.x_m, intent.base.y_m, intent.base.yaw_rad)
    try:
        plan = plan_pointing(grid, start, sighting.objects_xyz_m, sighting.target_index, params.pointing)
    except ValueError as error:
        return PlanComputed(intent.request_id, None, str(error)), None
    if not math.isfinite(plan.best.t_total_s):
        return PlanComputed(intent.request_id, None, "no reachable pose with a chance of success"), None
    return PlanComputed(intent.request_id, planned_pose(plan)), plan
