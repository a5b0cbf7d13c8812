"""Baselines for the benchmark: the paper's naive method (one A* per grid cell, Sec. IV-C)
and a pure-Python heap Dijkstra over the same lattice (same language as the A*, so the two
ratios separate the algorithmic gain from the C-vs-Python gain).

Both search the very graph ``lattice.motion_field`` hands to scipy (rebuilt here from the
same MotionField data), so they return the same times. Written by hand on purpose: they are
the slow references the benchmark measures against.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from agents.planning.grid import OccupancyGrid
from agents.planning.lattice import (
    MotionParams,
    Pose,
    _swept_cells,
    lattice_headings_rad,
    lattice_offsets,
    wrap_angle_rad,
)


class _Lattice:
    """Neighbour function over (iy, ix, h) states, with the same moves and costs."""

    def __init__(self, grid: OccupancyGrid, start_pose: Pose, params: MotionParams):
        self.spec = grid.spec
        self.params = params
        self.offsets = lattice_offsets(params.lattice_radius)
        self.headings = lattice_headings_rad(params.lattice_radius)
        self.n_h = len(self.offsets)
        self.free = grid.free.copy()
        self.start_cell = self.spec.cell_of(start_pose[0], start_pose[1])
        self.free[self.start_cell] = True
        self.start_yaw = start_pose[2]
        h = self.headings
        self.step_ccw = ((np.roll(h, -1) - h) % (2 * math.pi)) / params.angular_speed_rad_s
        self.step_cw = np.roll(self.step_ccw, 1)
        self.trans = [math.hypot(dx, dy) * self.spec.resolution_m / params.linear_speed_m_s for dx, dy in self.offsets]
        self.swept = [_swept_cells(dx, dy) for dx, dy in self.offsets]

    def is_free(self, iy: int, ix: int) -> bool:
        return 0 <= iy < self.spec.ny and 0 <= ix < self.spec.nx and bool(self.free[iy, ix])

    def sources(self):
        iy, ix = self.start_cell
        for h in range(self.n_h):
            yield (
                abs(float(wrap_angle_rad(self.headings[h] - self.start_yaw))) / self.params.angular_speed_rad_s,
                (iy, ix, h),
            )

    def neighbours(self, state):
        iy, ix, h = state
        yield float(self.step_ccw[h]), (iy, ix, (h + 1) % self.n_h)
        yield float(self.step_cw[h]), (iy, ix, (h - 1) % self.n_h)
        dx, dy = self.offsets[h]
        if self.is_free(iy + dy, ix + dx) and all(self.is_free(iy + sy, ix + sx) for sx, sy in self.swept[h]):
            yield self.trans[h], (iy + dy, ix + dx, h)


def astar_to_cell(lattice: _Lattice, goal: tuple[int, int]) -> float:
    """Least time to reach ``goal`` with any heading (A*, Euclidean / v heuristic)."""
    gy, gx = goal
    res, v = lattice.spec.resolution_m, lattice.params.linear_speed_m_s

    def heuristic(state) -> float:
        return math.hypot(state[0] - gy, state[1] - gx) * res / v

    best: dict = {}
    heap = []
    for cost, state in lattice.sources():
        best[state] = cost
        heapq.heappush(heap, (cost + heuristic(state), cost, state))
    while heap:
        _, cost, state = heapq.heappop(heap)
        if cost > best.get(state, math.inf):
            continue
        if state[0] == gy and state[1] == gx:
            return cost
        for step, nxt in lattice.neighbours(state):
            new = cost + step
            if new < best.get(nxt, math.inf):
                best[nxt] = new
                heapq.heappush(heap, (new + heuristic(nxt), new, nxt))
    return math.inf


def naive_per_cell_astar(
    grid: OccupancyGrid, start_pose: Pose, params: MotionParams, cells: list[tuple[int, int]]
) -> np.ndarray:
    """One A* per listed cell (the paper's method); returns the times, shape (len(cells),)."""
    lattice = _Lattice(grid, start_pose, params)
    return np.array([astar_to_cell(lattice, cell) if lattice.is_free(*cell) else math.inf for cell in cells])


def heap_dijkstra(grid: OccupancyGrid, start_pose: Pose, params: MotionParams) -> np.ndarray:
    """Single-source Dijkstra in pure Python; returns the (ny, nx) least arrival times."""
    lattice = _Lattice(grid, start_pose, params)
    best: dict = {}
    heap = []
    for cost, state in lattice.sources():
        best[state] = cost
        heapq.heappush(heap, (cost, state))
    while heap:
        cost, state = heapq.heappop(heap)
        if cost > best.get(state, math.inf):
            continue
        for step, nxt in lattice.neighbours(state):
            new = cost + step
            if new < best.get(nxt, math.inf):
                best[nxt] = new
                heapq.heappush(heap, (new, nxt))
    out = np.full(grid.spec.shape, np.inf)
    for (iy, ix, _), cost in best.items():
        out[iy, ix] = min(out[iy, ix], cost)
    return out
