"""The world's pick rule (P-6.4): which object a pick from a pose takes. Pure (math only);
``World.pick`` applies it to the bodies, and tests check the observer's pick planning
against it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from world_sim.motion import wrap_angle


def picked_index(
    pose: tuple[float, float, float],
    objects_xy_m: Sequence[tuple[float, float]],
    reach_m: tuple[float, float],
    half_angle_rad: float,
) -> int | None:
    """The index of the object a pick from ``pose`` (x_m, y_m, yaw_rad) takes: the nearest
    whose centre is within the reach band (``reach_m``: min, max distance from the base
    centre) and within ``half_angle_rad`` of the heading; None when none is. Ties go to the
    first."""
    best: tuple[float, int] | None = None
    for index, (x_m, y_m) in enumerate(objects_xy_m):
        dx, dy = x_m - pose[0], y_m - pose[1]
        distance = math.hypot(dx, dy)
        bearing = abs(wrap_angle(math.atan2(dy, dx) - pose[2]))
        if reach_m[0] <= distance <= reach_m[1] and bearing <= half_angle_rad and (best is None or distance < best[0]):
            best = (distance, index)
    return None if best is None else best[1]
