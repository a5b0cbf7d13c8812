"""The pointing plan as the GA publishes it: maps as foxglove.Grid, the outcome as PlanSummary.

Pure: builds wire messages from a ``PointingPlan`` (agents/planning/gesture_plan.py); the node
publishes them on ``{agent}/viz/plan/<map>`` and ``{agent}/viz/plan/summary``.

Grid cells are little-endian float32 in row-major order (row = y index, column = x index),
cell (0, 0) at the workspace's (x_min, y_min) corner in the ``world`` frame. Unreachable
cells (infinite times) are written as NaN, which Foxglove leaves uncoloured.
"""

from __future__ import annotations

import math

import numpy as np

from agents.planning.gesture_plan import PointingPlan
from agents.planning.grid import GridSpec
from protocol.messages import Grid, Header, PlanarPose, PlanSummary, Point2D
from protocol.messages.foxglove import NumericType, PackedElementField, Pose, Quaternion, Time, Vector2, Vector3

FLOAT32 = NumericType.FLOAT32
"""Foxglove's NumericType for a 32-bit float."""

PLAN_MAPS: dict[str, str] = {"success": "success", "motion": "t_motion_s", "total_time": "t_total_s"}
"""viz name under ``plan/`` -> the PointingPlan map it shows (probability, seconds, seconds)."""


def grid_message(values: np.ndarray, plan: PointingPlan, stamp_ns: int, field_name: str) -> Grid:
    """One (ny, nx) map of ``plan`` as a foxglove.Grid stamped ``stamp_ns`` (simulation time)."""
    return _grid(plan.spec, values, stamp_ns, field_name)


def _grid(spec: GridSpec, values: np.ndarray, stamp_ns: int, field_name: str) -> Grid:
    cells = np.asarray(values, dtype=np.float64)
    if cells.shape != spec.shape:
        raise ValueError(f"grid_message: map shape {cells.shape} is not the grid's {spec.shape}")
    data = np.where(np.isfinite(cells), cells, np.nan).astype("<f4")
    return Grid(
        timestamp=Time.from_ns(stamp_ns),
        frame_id="world",
        pose=Pose(
            position=Vector3(x=spec.x_min_m, y=spec.y_min_m, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
        ),
        column_count=spec.nx,
        cell_size=Vector2(x=spec.resolution_m, y=spec.resolution_m),
        row_stride=4 * spec.nx,
        cell_stride=4,
        fields=[PackedElementField(name=field_name, offset=0, type=FLOAT32)],
        data=data.tobytes(),
    )


def coverage_grid(spec: GridSpec, miss: np.ndarray, stamp_ns: int) -> Grid:
    """The search's coverage (agents/gesturer/search.py) as a foxglove.Grid: per cell the
    probability that a target there was missed by every look so far (1 unseen, 0 covered)."""
    return _grid(spec, miss, stamp_ns, "miss_probability")


def plan_grids(plan: PointingPlan, stamp_ns: int) -> dict[str, Grid]:
    """``{viz name: Grid}`` for the success, motion-time and total-time maps."""
    return {
        f"plan/{name}": grid_message(getattr(plan, attribute), plan, stamp_ns, attribute)
        for name, attribute in PLAN_MAPS.items()
    }


def _clamp01(value: float) -> float:
    return min(1.0, max(0.0, float(value))) if math.isfinite(value) else 0.0


def _finite_s(value: float) -> float:
    return float(value) if math.isfinite(value) and value >= 0 else 0.0


def plan_summary(
    header: Header, plan: PointingPlan, symbol: str, round_: int, start: PlanarPose, plan_time_ms: float
) -> PlanSummary:
    """The chosen pose, its path, predicted success and times, and the max-success baseline."""
    best, top = plan.best, plan.max_success
    return PlanSummary(
        header=header,
        planner="pointing",
        symbol=symbol,
        round=round_,
        start=start,
        goal=PlanarPose(x_m=best.x_m, y_m=best.y_m, yaw_rad=best.yaw_rad),
        path=[Point2D(x_m=float(x), y_m=float(y)) for x, y, _ in plan.path],
        predicted_success=_clamp01(best.success),
        t_total_s=_finite_s(best.t_total_s),
        t_motion_s=_finite_s(best.t_motion_s),
        max_success_goal=PlanarPose(x_m=top.x_m, y_m=top.y_m, yaw_rad=top.yaw_rad),
        max_success=_clamp01(top.success),
        plan_time_ms=max(0.0, plan_time_ms),
    )
