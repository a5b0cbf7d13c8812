"""Pick poses reached by the base as a box (agents/observer/box_route.py): where the disc the
base turns in has no way to the target, a straight drive along a passage the box fits in
does, and the base never turns where its disc does not fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.observer.approach import Approach, NoApproach, box_clear, occupancy, pick_approach
from agents.observer.box_route import box_pick_approach
from agents.planning.grid import Disc, GridSpec, OccupancyGrid
from agents.planning.lattice import MotionParams, lattice_headings_rad, motion_field
from tests.described import observer_drive
from world_sim.gripper import picked_index

PARAMS = observer_drive()
MOTION = MotionParams(linear_speed_m_s=0.3, angular_speed_rad_s=0.6)


def _room():
    assert PARAMS.workspace_m is not None
    return PARAMS.workspace_m


def _pocket(gap_m: float):
    """A target in the room's top-left corner behind a row of objects too close together for
    the base, with one gap of ``gap_m`` between the row and the left wall (multi-task 72: a
    0.70 m gap, 1 cm short for the disc the base turns in)."""
    x0, x1, _, y1 = _room()
    target = (x0 + 0.45, y1 - 0.35)
    row_y = y1 - 1.5
    others = tuple(Disc(x, row_y, 0.06) for x in np.arange(x0 + gap_m + 0.06, x1, 0.25).tolist())
    gesturer = (x1 - 0.5, y1 - 0.5)
    start = (x0 + 1.2, y1 - 2.2, math.radians(96))
    return target, gesturer, others, start


def _box_plan(target, gesturer, others, start):
    solid = (*PARAMS.static_obstacles, *others, Disc(*target, 0.1), Disc(*gesturer, PARAMS.gesturer_radius_m))
    return box_pick_approach(start, target, PARAMS, MOTION, solid, others), solid


def _inside(x, y, yaw, reach_long, reach_wide):
    x0, x1, y0, y1 = _room()
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    ex, ey = reach_long * c + reach_wide * s - 1e-9, reach_long * s + reach_wide * c - 1e-9
    return x0 <= x - ex and x + ex <= x1 and y0 <= y - ey and y + ey <= y1


def _check_path(approach: Approach, solid):
    """Every straight segment keeps the box off everything and inside the room (checked every
    2.5 cm); every turn in place after the start (where it stands, and may turn as the drive
    makes room) happens where the disc of the half diagonal fits."""
    margin = PARAMS.safety_margin_m
    path = approach.path
    for (ax, ay, _), (bx, by, byaw) in zip(path, path[1:]):
        if math.dist((ax, ay), (bx, by)) < 1e-9:  # a turn in place
            if math.dist((ax, ay), path[0][:2]) < 1e-9:
                continue
            for d in solid:
                assert math.dist((ax, ay), (d.x_m, d.y_m)) >= d.radius_m + PARAMS.footprint_radius_m + margin - 1e-9
            assert _inside(ax, ay, 0.0, PARAMS.footprint_radius_m, PARAMS.footprint_radius_m)
            continue
        yaw = math.atan2(by - ay, bx - ax)
        assert abs(math.remainder(yaw - byaw, math.tau)) < 1e-6, "a straight move goes along the heading"
        n = max(int(math.dist((ax, ay), (bx, by)) / 0.025), 1)
        for t in np.linspace(0.0, 1.0, n + 1):
            x, y = ax + t * (bx - ax), ay + t * (by - ay)
            assert box_clear(np.array([x]), np.array([y]), np.array([yaw]), solid, PARAMS)[0], (x, y, yaw)
            assert _inside(x, y, yaw, PARAMS.base_half_length_m + margin, PARAMS.base_half_width_m + margin)


def test_a_pick_pose_past_an_object_near_a_wall_is_reached_as_a_box():
    target, gesturer, others, start = _pocket(gap_m=0.70)
    zone = Disc(*target, PARAMS.pick_distance_m[0] - 0.1)
    grid = occupancy(others, gesturer, PARAMS, [zone], PARAMS.approach_radius_m)
    disc = pick_approach(grid, start, target, PARAMS, MOTION, others, target_radius_m=0.1)
    assert isinstance(disc, NoApproach) and disc.constraint == "route", disc
    approach, solid = _box_plan(target, gesturer, others, start)
    assert isinstance(approach, Approach), approach
    _check_path(approach, solid)
    assert max(y for _, y, _ in approach.path) > others[0].y_m, "through the gap"
    objects = [target, *((d.x_m, d.y_m) for d in others)]
    assert picked_index(approach.goal, objects, PARAMS.pick_reach_m, PARAMS.pick_half_angle_rad) == 0
    assert approach.path[-1] == pytest.approx(approach.goal)


def test_a_gap_narrower_than_the_box_has_no_route():
    """0.30 m between the object and the wall: less than the box's 0.38 m width."""
    approach, _ = _box_plan(*_pocket(gap_m=0.30))
    assert isinstance(approach, NoApproach) and approach.constraint == "route"


@pytest.mark.parametrize("seed", range(6))
def test_box_routes_keep_the_box_clear_in_random_rooms(seed):
    """Random objects, target and start: whenever a route exists it is clear as a box."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = _room()
    found = 0
    for _ in range(6):
        target = (float(rng.uniform(x0 + 0.3, x1 - 0.3)), float(rng.uniform(y0 + 0.3, y1 - 0.3)))
        others = tuple(Disc(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), 0.06) for _ in range(6))
        others = tuple(d for d in others if math.dist((d.x_m, d.y_m), target) > 0.3)
        gesturer = (float(rng.uniform(x0 + 0.3, x1 - 0.3)), float(rng.uniform(y0 + 0.3, y1 - 0.3)))
        start = (float(rng.uniform(x0 + 0.4, x1 - 0.4)), float(rng.uniform(y0 + 0.4, y1 - 0.4)), 0.3)
        approach, solid = _box_plan(target, gesturer, others, start)
        if isinstance(approach, Approach):
            found += 1
            _check_path(approach, solid)
    assert found >= 2


def test_a_standing_mask_of_the_free_cells_changes_nothing():
    """The lattice with ``standing`` equal to the free cells at every heading is the round
    robot's lattice: the same times to every state."""
    spec = GridSpec.from_bounds(0.0, 2.0, 0.0, 1.5, 0.1)
    occupied = np.zeros(spec.shape, dtype=bool)
    occupied[5:9, 6:12] = True
    grid = OccupancyGrid(spec, occupied)
    n_h = lattice_headings_rad(MOTION.lattice_radius).size
    standing = np.repeat(grid.free[..., None], n_h, axis=2)
    plain = motion_field(grid, (0.25, 0.25, 0.4), MOTION)
    masked = motion_field(grid, (0.25, 0.25, 0.4), MOTION, standing)
    np.testing.assert_allclose(masked.cost_s, plain.cost_s)
