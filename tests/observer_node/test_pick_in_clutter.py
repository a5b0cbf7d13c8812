"""Pick-up in clutter (issue 15, item 5): the approach pose is planned with the base's box and
the arm's reach, and when no pose exists the answer says which constraint failed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.observer.approach import Approach, NoApproach, box_clear, cone_spare_rad, occupancy, pick_approach
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams
from tests.described import observer_drive
from world_sim.gripper import picked_index

PARAMS = observer_drive()
MOTION = MotionParams(linear_speed_m_s=0.5, angular_speed_rad_s=1.0)


def _plan(target, others, start=(1.4, -1.4, 2.4)):
    zone = Disc(*target, PARAMS.pick_distance_m[0] - 0.1)
    grid = occupancy(others, None, PARAMS, [zone], PARAMS.approach_radius_m)
    return pick_approach(grid, start, target, PARAMS, MOTION, others)


def _clutter(target, count, rng):
    """``count`` objects 0.25-0.55 m from the target, 0.2 m apart at least, on three sides of
    it (within 110 deg of a random direction: the clutter family's kind, 5-8 objects within
    0.55 m of a point, with one side open; closed on every side the world would pick a
    neighbour from every pose, see the neighbour test below)."""
    placed, towards = [], rng.uniform(-math.pi, math.pi)
    while len(placed) < count:
        r, a = rng.uniform(0.25, 0.55), towards + rng.uniform(-math.radians(110), math.radians(110))
        x, y = target[0] + r * math.cos(a), target[1] + r * math.sin(a)
        if all(math.dist((x, y), (d.x_m, d.y_m)) > 0.2 for d in placed):
            placed.append(Disc(x, y, 0.06))
    return placed


def _check_goal(approach: Approach, target, others):
    """In reach, the target in the cone, the box off everything along the final leg, and the
    world's own pick rule (world_sim/gripper.py) takes the target from the goal."""
    gx, gy, gyaw = approach.goal
    assert PARAMS.pick_distance_m[0] - 1e-6 <= math.dist((gx, gy), target) <= PARAMS.pick_distance_m[1] + 1e-6
    off_axis = abs(math.remainder(math.atan2(target[1] - gy, target[0] - gx) - gyaw, math.tau))
    assert off_axis <= PARAMS.pick_half_angle_rad - cone_spare_rad(math.dist((gx, gy), target)) + 1e-6
    # the box touches nothing along the straight final leg, goal included
    for u in np.arange(0.0, approach.final_leg_m + 1e-9, 0.05):
        x, y = gx - u * math.cos(gyaw), gy - u * math.sin(gyaw)
        assert box_clear(np.array([x]), np.array([y]), np.array([gyaw]), others, PARAMS)[0]
    objects = [target, *((d.x_m, d.y_m) for d in others)]
    assert picked_index(approach.goal, objects, PARAMS.pick_reach_m, PARAMS.pick_half_angle_rad) == 0
    # and still if any one neighbour's centre is 4.5 cm off where it was perceived
    for index in range(1, len(objects)):
        for angle in np.linspace(0.0, math.tau, 8, endpoint=False):
            moved = list(objects)
            moved[index] = (objects[index][0] + 0.045 * math.cos(angle), objects[index][1] + 0.045 * math.sin(angle))
            assert picked_index(approach.goal, moved, PARAMS.pick_reach_m, PARAMS.pick_half_angle_rad) == 0


@pytest.mark.parametrize("seed", range(8))
def test_a_pose_is_found_among_five_to_seven_close_neighbours(seed):
    rng = np.random.default_rng(seed)
    target = (float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3)))
    others = _clutter(target, 5 + seed % 3, rng)
    approach = _plan(target, others)
    assert isinstance(approach, Approach), approach
    _check_goal(approach, target, others)


def test_a_final_leg_reaches_a_pose_inside_the_grown_discs():
    """Neighbours on both sides of the only way in (0.64 m apart): the disc-grown grid blocks
    every pose in reach, the box (0.38 m wide) fits between them, so the route ends in a
    straight leg towards the target."""
    target = (0.0, 0.0)
    others = [Disc(0.55, 0.32, 0.06), Disc(0.55, -0.32, 0.06), Disc(-0.3, 0.3, 0.06), Disc(-0.3, -0.3, 0.06)]
    others += [Disc(0.0, 0.45, 0.06), Disc(0.0, -0.45, 0.06), Disc(-0.45, 0.0, 0.06)]
    approach = _plan(target, others)
    assert isinstance(approach, Approach), approach
    assert approach.final_leg_m > 0.0
    _check_goal(approach, target, others)


def test_a_free_pose_is_preferred_to_a_final_leg():
    """With a pose in a free cell in reach, no final leg: from there it can turn and leave."""
    target = (0.0, 0.0)
    others = [Disc(0.45, 0.36, 0.06), Disc(0.45, -0.36, 0.06), Disc(-0.3, 0.3, 0.06), Disc(-0.3, -0.3, 0.06)]
    approach = _plan(target, others)
    assert isinstance(approach, Approach) and approach.final_leg_m == 0.0
    _check_goal(approach, target, others)


def test_turning_the_gripper_away_from_a_neighbour_beside_the_way_in():
    """Open only towards +x/-y, with a neighbour 0.28 m from the target on that side: from
    every pose facing the target squarely the neighbour is nearer and inside the cone (the
    world would pick it), but with the heading turned a little away from it only the target
    is in the cone. A person turns the gripper; the planner does too."""
    target = (0.0, 0.0)
    others = [Disc(x, y, 0.06) for x, y in [(0.22, 0.18), (-0.3, 0.15), (-0.3, -0.15), (0.0, 0.38), (-0.05, -0.36)]]
    approach = _plan(target, others)
    assert isinstance(approach, Approach), approach
    _check_goal(approach, target, others)
    gx, gy, gyaw = approach.goal
    assert abs(math.remainder(math.atan2(target[1] - gy, target[0] - gx) - gyaw, math.tau)) > math.radians(2.0)


def test_the_spare_at_the_cones_edge_grows_as_a_neighbour_is_nearer():
    """Open-room seed 8: a ball 0.44 m from the pick pose looked 40 deg off the heading (35 deg
    plus a constant 5 deg to spare) but was 4 cm off, 34.7 deg in truth, and was picked. At
    0.44 m, 5 cm of position is 6.5 deg of bearing."""
    assert math.degrees(float(cone_spare_rad(0.44))) > 8.0
    assert math.degrees(float(cone_spare_rad(0.75))) < 6.0
    assert float(cone_spare_rad(0.3)) > float(cone_spare_rad(0.5)) > float(cone_spare_rad(0.7))


def test_the_target_is_faced_squarely_when_nothing_is_near():
    approach = _plan((0.0, 0.0), [Disc(0.0, 1.2, 0.06)])
    assert isinstance(approach, Approach)
    gx, gy, gyaw = approach.goal
    assert abs(math.remainder(math.atan2(-gy, -gx) - gyaw, math.tau)) < math.radians(1.0)


@pytest.mark.parametrize("block", range(4))
def test_wherever_it_plans_to_pick_from_the_world_takes_the_target(block):
    """Random clutter all round (3-7 objects 0.2-0.7 m from the target, 25 layouts a block):
    any pose planned passes the world's own pick rule, also with any one neighbour 4.5 cm off
    where it was perceived; the box fits there. (With a constant 5 deg spare at the cone's edge,
    4 of the first 200 layouts did not.)"""
    for seed in range(25 * block, 25 * (block + 1)):
        rng = np.random.default_rng(100 + seed)
        target, others = (0.0, 0.0), []
        while len(others) < 3 + seed % 5:
            r, a = rng.uniform(0.2, 0.7), rng.uniform(-math.pi, math.pi)
            x, y = r * math.cos(a), r * math.sin(a)
            if all(math.dist((x, y), (d.x_m, d.y_m)) > 0.18 for d in others):
                others.append(Disc(x, y, 0.06))
        approach = _plan(target, others)
        if isinstance(approach, Approach):
            _check_goal(approach, target, others)
        else:
            assert approach.constraint in ("footprint", "neighbour")


def test_a_ring_of_objects_leaves_no_room_for_the_base():
    target = (0.0, 0.0)
    ring = [Disc(0.4 * math.cos(a), 0.4 * math.sin(a), 0.1) for a in np.linspace(0, math.tau, 12, endpoint=False)]
    approach = _plan(target, ring)
    assert isinstance(approach, NoApproach) and approach.constraint == "footprint"


def test_a_target_outside_the_reach_of_any_position_in_the_room():
    _, x1, _, y1 = PARAMS.workspace_m
    approach = _plan((x1 + 2.0, y1 + 2.0), [])
    assert isinstance(approach, NoApproach) and approach.constraint == "reach"


def test_neighbours_in_front_from_every_side_would_be_picked_instead():
    """Objects 0.1 m from the target all round: from every pose one of them is nearer and in
    the cone (the world would pick it), though the box fits."""
    target = (0.0, 0.0)
    around = [Disc(0.12 * math.cos(a), 0.12 * math.sin(a), 0.03) for a in np.linspace(0, math.tau, 8, endpoint=False)]
    approach = _plan(target, around)
    assert isinstance(approach, NoApproach) and approach.constraint == "neighbour"


def test_a_start_outside_the_grid_plans_from_the_nearest_cell():
    _, x1, y0, _ = PARAMS.workspace_m
    approach = _plan((0.0, 0.0), [], start=(x1 - 0.05, y0 + 0.05, 2.4))  # inside the room, outside the inset grid
    assert isinstance(approach, Approach)


def test_non_finite_input_is_an_input_failure():
    approach = _plan((0.0, 0.0), [], start=(math.nan, 0.0, 0.0))
    assert isinstance(approach, NoApproach) and approach.constraint == "input"


def test_the_pick_band_ends_a_spare_inside_the_reach():
    """Far-facing-away seed 54: a ball perceived 3.4 cm nearer than it was (the visible
    surface's centre) was out of reach from a pose planned 0.72 m from it, with the reach
    0.75 m. The band's far end keeps REACH_SPARE_M inside the described reach."""
    from agents.observer.approach import REACH_SPARE_M

    assert PARAMS.pick_distance_m[1] == pytest.approx(PARAMS.pick_reach_m[1] - REACH_SPARE_M)
    assert PARAMS.pick_distance_m[0] < PARAMS.pick_distance_m[1]
