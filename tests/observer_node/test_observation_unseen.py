"""A spot from which a whole round saw no arm is not planned again while the GA stands where
it stood (multi-task seeds 8 and 9: the same pose three rounds running, 0 of 9 gestures seen)."""

from __future__ import annotations

import math

import pytest

from agents.observer import policy_io as io
from agents.observer.activities.observation_pose import UNSEEN_RADIUS_M, plan_observation_route
from agents.observer.obstacles import ObstacleMemory
from agents.planning.lattice import MotionParams
from agents.planning.objective import NoPlan
from tests.observer_node.harness import resources

RESOURCES = resources()
MOTION = MotionParams(0.5, 1.0)


@pytest.mark.parametrize("gesturer", [(1.4, 0.0, math.pi), (1.2, 0.8, -2.5), (-0.9, -1.0, 0.8)])
@pytest.mark.parametrize("arm", ["left", "right"])
def test_the_next_round_watches_from_elsewhere_unless_the_gesturer_moved(gesturer, arm):
    start = (0.0, 0.0, 0.0)
    first = plan_observation_route(ObstacleMemory(), start, gesturer, arm, RESOURCES, MOTION)
    assert not isinstance(first, NoPlan)
    spot_xy = (first.best.x_m, first.best.y_m)
    here = (*spot_xy, first.yaw_rad)
    unseen = (io.UnseenSpot(spot_xy, gesturer[:2]),)
    again = plan_observation_route(ObstacleMemory(), here, gesturer, arm, RESOURCES, MOTION, unseen)
    assert not isinstance(again, NoPlan)
    assert math.dist((again.best.x_m, again.best.y_m), spot_xy) > UNSEEN_RADIUS_M
    moved = (io.UnseenSpot(spot_xy, (gesturer[0] + 0.5, gesturer[1])),)  # another view of the GA
    anew = plan_observation_route(ObstacleMemory(), here, gesturer, arm, RESOURCES, MOTION, moved)
    plain = plan_observation_route(ObstacleMemory(), here, gesturer, arm, RESOURCES, MOTION)
    assert not isinstance(anew, NoPlan) and not isinstance(plain, NoPlan)
    assert (anew.best.x_m, anew.best.y_m) == (plain.best.x_m, plain.best.y_m)
