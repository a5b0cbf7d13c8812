"""The prior map's static structure as obstacle discs for the planning grids (P-6.8).

The planners treat obstacles as discs grown by the robot's radius (agents/planning/grid.py),
so each box or cylinder of the map becomes discs that cover its footprint: a cylinder is one
disc; a box is cut into squares of side at most ``max_cell_m`` (and at most its width), each
covered by the disc through its corners. Conservative by at most (sqrt(2) - 1) / 2 of a
square's side. Hand-written: a few lines of geometry no library offers in this form. Pure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from agents.planning.grid import Disc
from protocol.messages import StaticStructure


def structure_discs(structures: Sequence[StaticStructure], max_cell_m: float = 0.2) -> tuple[Disc, ...]:
    """Discs covering every structure's footprint (world frame, metres)."""
    if max_cell_m <= 0:
        raise ValueError(f"max_cell_m must be positive, got {max_cell_m}")
    discs: list[Disc] = []
    for structure in structures:
        pose = structure.pose
        if structure.shape == "cylinder":
            discs.append(Disc(pose.x_m, pose.y_m, min(structure.length_m, structure.width_m) / 2.0))
            continue
        along_n = max(1, math.ceil(structure.length_m / min(max_cell_m, structure.width_m)))
        across_n = max(1, math.ceil(structure.width_m / min(max_cell_m, structure.length_m)))
        step_l, step_w = structure.length_m / along_n, structure.width_m / across_n
        radius = math.hypot(step_l, step_w) / 2.0
        c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
        for i in range(along_n):
            a = -structure.length_m / 2.0 + (i + 0.5) * step_l
            for j in range(across_n):
                b = -structure.width_m / 2.0 + (j + 0.5) * step_w
                discs.append(Disc(pose.x_m + c * a - s * b, pose.y_m + s * a + c * b, radius))
    return tuple(discs)
