"""Plan the pointing pose so that the target stays in the GA's camera view at that pose.

The policy re-detects the target at the pointing pose before it points ("confirm"). The GA's
head camera looks 20 deg down with a 47 deg vertical field of view, so the floor within about
0.6 m of its feet is never in the image: a pose closer than that to the target (which the
expected-time planner likes, because pointing is least ambiguous from close by) can never be
confirmed. ``pointing_pose.plan_pointing_pose`` has no such limit, so this module adds a no-go
disc around the target of the camera's near-floor distance plus a margin, measured from the
last frame (its calibration and ``cam2world``) rather than assumed, and plans as that module
does. Pure: numpy and the planning library. Metres, radians, world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.gesturer.perception.localization import LocalizationError, intersect_plane_z, pixel_ray
from agents.gesturer.pointing_pose import SceneParams, plan_on_grid, planning_grid
from agents.gesturer.policy_types import PlanComputed, PlanPointingPose
from agents.planning.gesture_plan import PointingPlan
from agents.planning.grid import OccupancyGrid
from protocol.messages.geometry import PlanarPose

VIEW_MARGIN_M = 0.15
"""Beyond the nearest visible floor point: the target's half depth and a few rows of image."""


@dataclass(frozen=True)
class ViewLimit:
    """The nearest floor distance (m) from the base centre that the camera sees, straight ahead."""

    near_floor_m: float


def view_limit(
    camera_matrix: np.ndarray, image_height_px: int, cam2world: np.ndarray, base: PlanarPose
) -> ViewLimit | None:
    """Where the bottom-centre ray of the image meets the floor, as a distance from ``base``;
    None when that ray never meets the floor (a camera looking up)."""
    k = np.asarray(camera_matrix, dtype=np.float64)
    try:
        point = intersect_plane_z(*pixel_ray(k[0, 2], image_height_px - 0.5, k, cam2world), 0.0)
    except LocalizationError:
        return None
    return ViewLimit(math.hypot(point[0] - base.x_m, point[1] - base.y_m))


def plan_in_view(
    intent: PlanPointingPose, params: SceneParams, observer_xy_m: tuple[float, float] | None, limit: ViewLimit | None
) -> tuple[PlanComputed, PointingPlan | None]:
    """``plan_pointing_pose`` with poses nearer the target than the camera sees excluded
    (unless the GA already stands within that distance, where the planner must start)."""
    sighting = intent.sighting
    grid = planning_grid(params, sighting.objects_xyz_m, observer_xy_m, intent.obstacles)
    if limit is not None:
        target_x, target_y = (float(c) for c in sighting.target_xyz_m[:2])
        radius_m = limit.near_floor_m + VIEW_MARGIN_M
        if math.hypot(intent.base.x_m - target_x, intent.base.y_m - target_y) > radius_m:
            x_m, y_m = grid.spec.cell_centers_m()
            too_near = (x_m - target_x) ** 2 + (y_m - target_y) ** 2 <= radius_m**2
            grid = OccupancyGrid(grid.spec, grid.occupied | too_near)
    return plan_on_grid(intent, grid, params)
