"""Pick poses the base reaches as a box: the fallback when its turning disc finds no route.

The pick planner (approach.pick_approach) drives the base as a disc of its half diagonal
(0.35 m) plus margin, because a disc may turn anywhere it fits. That closes passages the
base, 0.58 x 0.38 m, drives through straight: measured (issue 15), a target 0.47 m from a
wall behind an object 0.7 m from that wall, and one past the gesturer 0.71 m from a wall,
had no route by 1 cm, and both pick-ups failed although a straight drive along the wall
reached a pick pose. Here the lattice's states carry the box (agents.planning.lattice's
``standing``): the base stands facing a heading where its box is clear, turns only where
its disc is, and the pick pose is a lattice state (cell and heading) from which the world
would pick the target, so it arrives facing it and never turns in the narrow place.
Pure (numpy and the Planning core); poses world-frame (x_m, y_m, yaw_rad), lengths in metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from agents.observer.approach import (
    Approach,
    DriveParams,
    NoApproach,
    box_clear,
    cone_spare_rad,
    would_pick_another,
)
from agents.planning.grid import Disc, GridSpec, OccupancyGrid, build_occupancy
from agents.planning.inputs import clamp_into_grid, finite_problem
from agents.planning.lattice import MotionParams, Pose, lattice_headings_rad, motion_field, wrap_angle_rad

BOX_CELLS_PER_CELL = 2
"""The box lattice's cells per side of one of the disc planner's: a passage is found to within
a cell, and 10 cm cells missed the 0.70 m gap of multi-task 72 (its one lattice column with
the box clear was 1 mm short); 5 cm cells keep a plan under about 0.2 s in a 4 x 4 m room."""


def box_grid_spec(params: DriveParams) -> GridSpec:
    """Cells where the base's centre may be when it stands with its long side along a wall:
    the workspace shrunk by the box's half width plus the safety margin, at a finer
    resolution than the disc planner's (BOX_CELLS_PER_CELL)."""
    if params.workspace_m is None:
        raise ValueError("DriveParams.workspace_m: the observer plans on its prior map's bounds (P-6.8); none read")
    x0, x1, y0, y1 = params.workspace_m
    inset = params.base_half_width_m + params.safety_margin_m
    return GridSpec.from_bounds(
        x0 + inset, x1 - inset, y0 + inset, y1 - inset, params.resolution_m / BOX_CELLS_PER_CELL
    )


def standing_by_heading(
    spec: GridSpec, solid: Sequence[Disc], params: DriveParams, headings_rad: np.ndarray
) -> np.ndarray:
    """(ny, nx, H): the base as a box facing each heading touches none of ``solid`` (with the
    safety margin) and lies inside the workspace (the margin to spare) wherever its centre is
    in the cell, not only at the cell's centre: the discs are grown by half the cell's
    diagonal and the walls by half its side. A straight lattice move passes only through
    cells it checks (lattice._swept_cells), so the box is clear all along it."""
    assert params.workspace_m is not None
    x0, x1, y0, y1 = params.workspace_m
    x_m, y_m = spec.cell_centers_m()
    half_cell = spec.resolution_m / 2.0
    grown = [Disc(d.x_m, d.y_m, d.radius_m + half_cell * math.sqrt(2.0)) for d in solid]
    margin = params.safety_margin_m + half_cell
    out = np.empty((*spec.shape, headings_rad.size), dtype=bool)
    for h, yaw in enumerate(headings_rad.tolist()):
        c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
        reach_x = params.base_half_length_m * c + params.base_half_width_m * s + margin
        reach_y = params.base_half_length_m * s + params.base_half_width_m * c + margin
        inside = (x_m - reach_x >= x0) & (x_m + reach_x <= x1) & (y_m - reach_y >= y0) & (y_m + reach_y <= y1)
        out[..., h] = inside & box_clear(x_m, y_m, np.full_like(x_m, yaw), grown, params)
    return out


def turning_grid(spec: GridSpec, solid: Sequence[Disc], params: DriveParams) -> OccupancyGrid:
    """Where the base may turn in place: its disc (the half diagonal) plus the margin clear of
    ``solid`` and its disc inside the workspace."""
    assert params.workspace_m is not None
    x0, x1, y0, y1 = params.workspace_m
    grid = build_occupancy(spec, solid, params.footprint_radius_m + params.safety_margin_m)
    x_m, y_m = spec.cell_centers_m()
    r = params.footprint_radius_m
    outside = (x_m - r < x0) | (x_m + r > x1) | (y_m - r < y0) | (y_m + r > y1)
    return OccupancyGrid(spec, grid.occupied | outside)


def box_pick_approach(
    start: Pose,
    target_xy_m: tuple[float, float],
    params: DriveParams,
    motion: MotionParams,
    solid: Sequence[Disc],
    neighbours: Sequence[Disc],
    region_clear: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    unseen_cost_s: float = 8.0,
) -> Approach | NoApproach:
    """The quickest lattice state (cell, heading) from which the world would pick the target
    (its centre in the reach band and the cone, with the spares of pick_approach) and no
    neighbour instead, reached by the base as a box that turns only where its disc is clear.
    ``solid``: everything the base must not touch (the map's structure, objects, the target's
    disc, the gesturer's body), each grown by the margin only. ``region_clear`` as in
    pick_approach. NoApproach("route") when no such state is reachable either."""
    tx, ty = target_xy_m
    if finite_problem((*start, tx, ty), "start and target") is not None:
        return NoApproach("input", f"start {start} or target {target_xy_m} not finite")
    spec = box_grid_spec(params)
    sx, sy = clamp_into_grid(spec, start[0], start[1])
    start = (sx, sy, float(start[2]))
    headings = lattice_headings_rad(motion.lattice_radius)
    standing = standing_by_heading(spec, solid, params, headings)
    field = motion_field(turning_grid(spec, solid, params), start, motion, standing)
    x_m, y_m = spec.cell_centers_m()
    lo, hi = params.pick_distance_m
    d_target = np.hypot(tx - x_m, ty - y_m)
    bearing = np.arctan2(ty - y_m, tx - x_m)
    cost = np.full(field.cost_s.shape, np.inf)
    for h, yaw in enumerate(headings.tolist()):
        off_axis = np.abs(wrap_angle_rad(bearing - yaw))
        picks = (
            (d_target >= lo) & (d_target <= hi) & (off_axis <= params.pick_half_angle_rad - cone_spare_rad(d_target))
        )
        picks &= ~would_pick_another(x_m, y_m, np.full_like(x_m, yaw), d_target, neighbours, params)
        cost[..., h] = np.where(picks, field.cost_s[..., h], np.inf)
    if not np.isfinite(cost).any():
        return NoApproach(
            "route", f"no free route to any pick position next to ({tx:.2f}, {ty:.2f}), the base as a box"
        )
    iy, ix, h = np.unravel_index(int(np.argmin(cost)), cost.shape)
    region_seen = True
    if region_clear is not None:
        ys, xs, hs = np.nonzero(np.isfinite(cost) & (cost <= cost[iy, ix, h] + unseen_cost_s))
        goals = np.column_stack([x_m[ys, xs], y_m[ys, xs], headings[hs]])
        clear = region_clear(goals, d_target[ys, xs])
        if clear.any():
            best = int(np.argmin(np.where(clear, cost[ys, xs, hs], np.inf)))
            iy, ix, h = int(ys[best]), int(xs[best]), int(hs[best])
        else:
            region_seen = False
    goal = (float(x_m[iy, ix]), float(y_m[iy, ix]), float(wrap_angle_rad(float(headings[h]))))
    path = field.path_to(int(iy), int(ix), int(h))
    return Approach(path, goal, float(cost[iy, ix, h]), 0.0, region_seen)
