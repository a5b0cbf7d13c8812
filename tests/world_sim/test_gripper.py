"""The world's pick rule (world_sim/gripper.py): the nearest object whose centre is in the
reach band and within the half angle of the heading."""

from __future__ import annotations

import math

from world_sim.gripper import picked_index

REACH = (0.2, 0.75)
HALF = math.radians(35.0)


def test_the_nearest_in_the_cone_is_taken():
    objects = [(0.6, 0.0), (0.4, 0.2), (0.3, 0.0)]
    assert picked_index((0.0, 0.0, 0.0), objects, REACH, HALF) == 2


def test_outside_the_cone_or_the_band_nothing_is_taken():
    objects = [(0.3, 0.3), (0.1, 0.0), (0.9, 0.0), (-0.5, 0.0)]  # 45 deg off, too near, too far, behind
    assert picked_index((0.0, 0.0, 0.0), objects, REACH, HALF) is None


def test_the_heading_decides_not_the_direction_to_an_object():
    objects = [(0.5, 0.0), (0.4, 0.25)]  # the second is nearer, 32 deg to the left
    assert picked_index((0.0, 0.0, 0.0), objects, REACH, HALF) == 1
    assert picked_index((0.0, 0.0, math.radians(-10.0)), objects, REACH, HALF) == 0
