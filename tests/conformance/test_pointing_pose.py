"""The kit's pointing pose (conformance/pointing_pose.py): invariants over random scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conformance.pointing_pose import Workspace, choose_pointing_pose

AREA = Workspace(-2.0, 2.0, -2.0, 2.0)
coordinate = st.floats(-1.5, 1.5)


@settings(max_examples=60, deadline=None)
@given(st.tuples(coordinate, coordinate), st.lists(st.tuples(coordinate, coordinate), max_size=5))
def test_the_pose_faces_the_target_at_the_distance_and_keeps_clear(target, others):
    others = [o for o in others if math.dist(o, target) > 0.2]
    try:
        x, y, yaw = choose_pointing_pose(target, others, (-1.6, -0.2), AREA, distance_m=0.7, clearance_m=0.3)
    except ValueError:
        return  # boxed in: nothing to check
    assert math.isclose(math.dist((x, y), target), 0.7, abs_tol=1e-9)
    assert abs(math.remainder(math.atan2(target[1] - y, target[0] - x) - yaw, math.tau)) < 1e-9
    assert all(math.dist((x, y), o) >= 0.3 - 1e-9 for o in others)
    assert AREA.x_min_m + 0.3 <= x <= AREA.x_max_m - 0.3 and AREA.y_min_m + 0.3 <= y <= AREA.y_max_m - 0.3


def test_the_ray_avoids_an_object_in_line_with_the_target():
    # From the start the duck lies right behind the car: the pose must look at the car across it.
    car, duck = (0.0, 0.0), (0.4, 0.0)
    x, y, _yaw = choose_pointing_pose(car, [duck], (-1.0, 0.0), AREA)
    ray = np.array(car) - (x, y)
    to_duck = np.array(duck) - (x, y)
    gap_m = abs(ray[0] * to_duck[1] - ray[1] * to_duck[0]) / np.linalg.norm(ray)
    assert gap_m >= 0.25


def test_no_pose_when_every_candidate_is_blocked():
    ring = [(0.7 * math.cos(a), 0.7 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 24, endpoint=False)]
    with pytest.raises(ValueError, match="keeps"):
        choose_pointing_pose((0.0, 0.0), ring, (-1.5, 0.0), AREA)
