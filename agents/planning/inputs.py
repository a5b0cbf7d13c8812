"""What a planner entry checks before it plans: poses that are not finite or lie outside its
grid. Each check answers the reason (for the entry's NoPlan) or None, so that every entry
turns such inputs into a typed outcome instead of an exception from deep inside the search
(an out-of-grid start once killed the observer).
Pure; lengths in metres, poses (x_m, y_m, yaw_rad) in the grid's frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from agents.planning.grid import GridSpec


def finite_problem(values: Sequence[float], what: str) -> str | None:
    """Why ``values`` cannot be planned with (not finite, or of the wrong length), or None."""
    try:
        numbers = [float(v) for v in values]
    except (TypeError, ValueError):
        return f"{what} is not a sequence of numbers: {values!r}"
    if not all(math.isfinite(v) for v in numbers):
        return f"{what} is not finite: {tuple(numbers)}"
    return None


def pose_problem(spec: GridSpec, pose: Sequence[float], what: str) -> str | None:
    """Why ``pose`` (x_m, y_m, yaw_rad) cannot be a planner's start on ``spec``: not three
    finite numbers, or outside the grid. None when it can."""
    if len(pose) != 3:
        return f"{what} must be (x_m, y_m, yaw_rad), got {tuple(pose)!r}"
    problem = finite_problem(pose, what)
    if problem is not None:
        return problem
    _, _, inside = spec.cells_of(np.array(pose[0]), np.array(pose[1]))
    if not bool(inside):
        return (
            f"{what} ({pose[0]:.2f}, {pose[1]:.2f}) m is outside the planning grid "
            f"x [{spec.x_min_m:.2f}, {spec.x_max_m:.2f}), y [{spec.y_min_m:.2f}, {spec.y_max_m:.2f}) m"
        )
    return None


def clamp_into_grid(spec: GridSpec, x_m: float, y_m: float) -> tuple[float, float]:
    """The nearest point of the grid's cells to (x_m, y_m): the centre of the border cell
    nearest to a point outside, the point itself inside. For a robot whose noisy position lies
    just outside the grid of centre positions (the room shrunk by its footprint)."""
    half = spec.resolution_m / 2.0
    x = min(max(x_m, spec.x_min_m + half), spec.x_max_m - half)
    y = min(max(y_m, spec.y_min_m + half), spec.y_max_m - half)
    return float(x), float(y)
