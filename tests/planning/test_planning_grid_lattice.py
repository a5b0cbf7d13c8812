"""Grid conversion, the lattice search against brute force, monotonicity, enclosures, paths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.planning.grid import Disc, GridSpec, OccupancyGrid, build_occupancy
from agents.planning.lattice import MotionParams, lattice_headings_rad, lattice_offsets, motion_field, wrap_angle_rad
from lab.benches.naive import heap_dijkstra, naive_per_cell_astar


def test_cell_conversion_round_trip():
    spec = GridSpec.from_bounds(-3.0, 3.0, -3.0, 3.0, 0.15)
    assert spec.shape == (40, 40)
    for iy, ix in [(0, 0), (39, 39), (12, 31)]:
        assert spec.cell_of(*spec.cell_center_m(iy, ix)) == (iy, ix)
    with pytest.raises(ValueError, match="outside the grid"):
        spec.cell_of(3.01, 0.0)


def test_occupancy_inflates_objects_and_adds_no_go():
    spec = GridSpec.from_bounds(0.0, 4.0, 0.0, 4.0, 0.1)
    grid = build_occupancy(spec, [Disc(1.0, 1.0, 0.1)], object_inflation_m=0.2, no_go=[Disc(3.0, 3.0, 0.3)])
    x_m, y_m = spec.cell_centers_m()
    near_object = np.hypot(x_m - 1.0, y_m - 1.0) <= 0.3
    near_agent = np.hypot(x_m - 3.0, y_m - 3.0) <= 0.3
    assert np.array_equal(grid.occupied, near_object | near_agent)


@pytest.mark.parametrize("radius, n", [(1, 8), (2, 16), (3, 32)])
def test_lattice_heading_counts(radius, n):
    headings = lattice_headings_rad(radius)
    assert headings.size == n
    assert np.all(np.diff(headings) > 0)


def _segment_cells(iy, ix, dx, dy, ny, nx):
    """Independent brute-force swept test: every cell a dense sampling of the segment
    between the two centres touches (closed squares, so corners count)."""
    cells = set()
    for t in np.linspace(0.0, 1.0, 401):
        px, py = ix + 0.5 + t * dx, iy + 0.5 + t * dy
        for cx in {math.floor(px - 1e-7), math.floor(px + 1e-7)}:
            for cy in {math.floor(py - 1e-7), math.floor(py + 1e-7)}:
                cells.add((cy, cx))
    return cells


def brute_force_costs(occupied, start_cell, start_yaw, params: MotionParams, resolution_m):
    """Bellman-Ford over every (cell, heading) state, moves written out independently."""
    ny, nx = occupied.shape
    offsets = lattice_offsets(params.lattice_radius)
    headings = np.array([math.atan2(dy, dx) for dx, dy in offsets])
    n_h = len(offsets)
    free = ~occupied
    free[start_cell] = True
    cost = np.full((ny, nx, n_h), np.inf)
    for h in range(n_h):
        cost[start_cell + (h,)] = abs(math.remainder(headings[h] - start_yaw, 2 * math.pi)) / params.angular_speed_rad_s
    edges = []
    for iy in range(ny):
        for ix in range(nx):
            if not free[iy, ix]:
                continue
            for h, (dx, dy) in enumerate(offsets):
                for h2 in ((h + 1) % n_h, (h - 1) % n_h):
                    turn = abs(math.remainder(headings[h2] - headings[h], 2 * math.pi))
                    edges.append(((iy, ix, h), (iy, ix, h2), turn / params.angular_speed_rad_s))
                cells = _segment_cells(iy, ix, dx, dy, ny, nx)
                if all(0 <= cy < ny and 0 <= cx < nx and free[cy, cx] for cy, cx in cells):
                    edges.append(
                        (
                            (iy, ix, h),
                            (iy + dy, ix + dx, h),
                            math.hypot(dx, dy) * resolution_m / params.linear_speed_m_s,
                        )
                    )
    for _ in range(ny * nx * n_h):
        changed = False
        for a, b, w in edges:
            if cost[a] + w < cost[b] - 1e-12:
                cost[b] = cost[a] + w
                changed = True
        if not changed:
            break
    return cost


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    size=st.integers(4, 6),
    yaw=st.floats(-math.pi, math.pi),
    fill=st.floats(0.0, 0.35),
)
def test_lattice_search_matches_brute_force_on_tiny_grids(seed, size, yaw, fill):
    rng = np.random.default_rng(seed)
    occupied = rng.random((size, size)) < fill
    spec = GridSpec(0.0, 0.0, 0.1, size, size)
    grid = OccupancyGrid(spec, occupied)
    start_cell = (int(rng.integers(size)), int(rng.integers(size)))
    x0, y0 = spec.cell_center_m(*start_cell)
    params = MotionParams(linear_speed_m_s=0.4, angular_speed_rad_s=0.1, lattice_radius=2)
    field = motion_field(grid, (x0, y0, yaw), params)
    expected = brute_force_costs(occupied, start_cell, yaw, params, 0.1)
    assert np.array_equal(np.isfinite(field.cost_s), np.isfinite(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(field.cost_s[finite], expected[finite], rtol=1e-9, atol=1e-9)


def test_naive_baselines_agree_with_single_source_search():
    spec = GridSpec.from_bounds(0.0, 2.0, 0.0, 2.0, 0.1)
    grid = build_occupancy(spec, [Disc(1.0, 1.0, 0.15), Disc(0.5, 1.5, 0.1)], 0.1)
    start = (0.25, 0.25, 0.7)
    field = motion_field(grid, start)
    np.testing.assert_allclose(heap_dijkstra(grid, start, MotionParams()), field.min_cost_s())
    cells = [(19, 19), (15, 3), (0, 19), (10, 10)]
    naive = naive_per_cell_astar(grid, start, MotionParams(), cells)
    np.testing.assert_allclose(naive, [field.min_cost_s()[c] for c in cells])


def test_costs_grow_with_distance_in_an_empty_world():
    spec = GridSpec.from_bounds(0.0, 4.0, 0.0, 4.0, 0.1)
    grid = build_occupancy(spec)
    start_cell = (20, 20)
    x0, y0 = spec.cell_center_m(*start_cell)
    params = MotionParams()
    field = motion_field(grid, (x0, y0, 0.0), params)
    t = field.min_cost_s()
    x_m, y_m = spec.cell_centers_m()
    distance = np.hypot(x_m - x0, y_m - y0)
    assert np.all(t >= distance / params.linear_speed_m_s - 1e-9)
    for dx, dy in lattice_offsets(2):
        along = [t[start_cell[0] + k * dy, start_cell[1] + k * dx] for k in range(9)]
        assert all(b > a for a, b in zip(along, along[1:])), (dx, dy, along)
    # Straight ahead costs exactly distance / v.
    assert t[20, 30] == pytest.approx(1.0 / params.linear_speed_m_s)


def test_enclosed_cell_is_unreachable_and_path_raises():
    spec = GridSpec(0.0, 0.0, 0.1, 15, 15)
    occupied = np.zeros(spec.shape, dtype=bool)
    occupied[5:10, 5:10] = True
    occupied[7, 7] = False
    field = motion_field(OccupancyGrid(spec, occupied), (0.05, 0.05, 0.0))
    assert not np.isfinite(field.cost_s[7, 7]).any()
    assert np.isfinite(field.min_cost_s()[~occupied & (np.arange(15)[:, None] != 7)]).all()
    with pytest.raises(ValueError, match="unreachable"):
        field.path_to(7, 7, 0)


def _path_time(path, params: MotionParams) -> float:
    total = 0.0
    for (x0, y0, a0), (x1, y1, a1) in zip(path, path[1:]):
        moved = math.hypot(x1 - x0, y1 - y0)
        if moved < 1e-9:
            total += abs(float(wrap_angle_rad(a1 - a0))) / params.angular_speed_rad_s
        else:
            heading = math.atan2(y1 - y0, x1 - x0)
            assert abs(float(wrap_angle_rad(heading - a0))) < 1e-9, "a straight segment must follow the yaw"
            assert abs(float(wrap_angle_rad(a1 - a0))) < 1e-9
            total += moved / params.linear_speed_m_s
    return total


@settings(max_examples=25, deadline=None, derandomize=True)
@given(iy=st.integers(0, 39), ix=st.integers(0, 39), final=st.floats(-math.pi, math.pi))
def test_recovered_path_is_turns_and_straight_moves_with_the_searched_time(iy, ix, final):
    spec = GridSpec.from_bounds(0.0, 4.0, 0.0, 4.0, 0.1)
    grid = build_occupancy(spec, [Disc(2.0, 2.0, 0.2), Disc(1.0, 3.0, 0.2)], 0.2)
    params = MotionParams()
    field = motion_field(grid, (0.45, 0.45, 0.3), params)
    if not np.isfinite(field.cost_s[iy, ix]).any():
        return
    final_yaw = np.full(spec.shape, final)
    t_motion, t_turn, heading = field.best_arrival(final_yaw)
    path = field.path_to(iy, ix, int(heading[iy, ix]), final)
    assert path[-1][:2] == pytest.approx(spec.cell_center_m(iy, ix))
    assert abs(float(wrap_angle_rad(path[-1][2] - final))) < 1e-9
    assert _path_time(path, params) == pytest.approx(t_motion[iy, ix] + t_turn[iy, ix], abs=1e-6)
    occupied_cells = {spec.cell_of(x, y) for x, y, _ in path}
    assert not any(grid.occupied[c] for c in occupied_cells)
    # The best arrival heading is never worse than arriving with any single heading.
    turn_each = np.abs(wrap_angle_rad(final - field.headings_rad)) / params.angular_speed_rad_s
    assert t_motion[iy, ix] + t_turn[iy, ix] <= np.min(field.cost_s[iy, ix] + turn_each) + 1e-6


def test_bad_start_is_rejected():
    grid = build_occupancy(GridSpec(0.0, 0.0, 0.1, 10, 10))
    with pytest.raises(ValueError, match="outside the grid"):
        motion_field(grid, (5.0, 0.5, 0.0))
    with pytest.raises(ValueError, match="finite"):
        motion_field(grid, (float("nan"), 0.5, 0.0))
