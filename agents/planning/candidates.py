"""What a plan chooses between: candidate poses and the maps they are read from.

Shared by the gesturer's and the observer's planners.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from agents.planning.grid import GridSpec
from agents.planning.lattice import MotionField, Pose
from agents.planning.objective import argmin_cell


@dataclass(frozen=True)
class CandidatePose:
    """One place to act from: cell, final pose, its success probability and times (s)."""

    cell: tuple[int, int]
    x_m: float
    y_m: float
    yaw_rad: float
    success: float
    t_motion_s: float
    t_point_s: float
    t_total_s: float
    path: list[Pose]


class HasPlanMaps(Protocol):
    """What candidate_from_maps reads: a plan's grid, motion field and per-cell maps."""

    @property
    def spec(self) -> GridSpec: ...
    @property
    def motion(self) -> MotionField: ...
    @property
    def success(self) -> np.ndarray: ...
    @property
    def t_motion_s(self) -> np.ndarray: ...
    @property
    def t_point_s(self) -> np.ndarray: ...
    @property
    def t_total_s(self) -> np.ndarray: ...
    @property
    def final_yaw_rad(self) -> np.ndarray: ...
    @property
    def arrival_heading_index(self) -> np.ndarray: ...


def candidate_from_maps(maps: HasPlanMaps, iy: int, ix: int) -> CandidatePose:
    """The CandidatePose of cell (iy, ix) from any object carrying a plan's maps
    (``spec``, ``motion``, ``success``, ``t_*_s``, ``final_yaw_rad``, ``arrival_heading_index``)."""
    x_m, y_m = maps.spec.cell_center_m(iy, ix)
    final_yaw = float(maps.final_yaw_rad[iy, ix])
    return CandidatePose(
        cell=(iy, ix),
        x_m=x_m,
        y_m=y_m,
        yaw_rad=final_yaw,
        success=float(maps.success[iy, ix]),
        t_motion_s=float(maps.t_motion_s[iy, ix]),
        t_point_s=float(maps.t_point_s[iy, ix]),
        t_total_s=float(maps.t_total_s[iy, ix]),
        path=maps.motion.path_to(iy, ix, int(maps.arrival_heading_index[iy, ix]), final_yaw),
    )


@dataclass(frozen=True)
class PlanMaps:
    """The maps of a plan before its candidates are chosen (see candidate_from_maps)."""

    spec: GridSpec
    motion: MotionField
    success: np.ndarray
    t_motion_s: np.ndarray
    t_point_s: np.ndarray
    t_total_s: np.ndarray
    final_yaw_rad: np.ndarray
    arrival_heading_index: np.ndarray


def max_success_cell(success: np.ndarray, active: np.ndarray, t_motion_s: np.ndarray) -> tuple[int, int]:
    """Argmax of the success map over active cells (the [25] baseline); exact ties go to the
    cell reached soonest."""
    masked = np.where(active, success, -np.inf)
    best = masked.max()
    ties = masked >= best - 1e-12
    return argmin_cell(np.where(ties, t_motion_s, np.inf))
