"""Cells freed round the start so the robot can leave a no-go zone are a way out, never the
observation pose (multi-task seeds 1, 3 and 5: the start, 0.57-0.73 m from the gesturer and
inside its 0.85 m zone, was planned round after round, and no gesture was seen in 21
attempts)."""

from __future__ import annotations

import math

import pytest

from agents.observer.activities.observation_pose import plan_observation_route
from agents.observer.obstacles import ObstacleMemory
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams
from agents.planning.objective import NoPlan
from tests.observer_node.harness import resources

RESOURCES = resources()


@pytest.mark.parametrize("distance_m", [0.6, 0.7, 0.8])
@pytest.mark.parametrize("bearing_deg", [0.0, 135.0, -100.0])
@pytest.mark.parametrize("arm", ["left", "right"])
def test_a_start_near_the_gesturer_is_left_for_a_pose_outside_its_zone(distance_m, bearing_deg, arm):
    """The observer stands ``distance_m`` from the GA, facing it, an object 0.65 m to its
    left (its blind zone covers the start); the GA faces the observer."""
    bearing = math.radians(bearing_deg)
    ga = (-0.3 + distance_m * math.cos(bearing), 0.2 + distance_m * math.sin(bearing), bearing + math.pi)
    start = (-0.3, 0.2, bearing)
    side = bearing + math.pi / 2
    mug = Disc(start[0] + 0.65 * math.cos(side), start[1] + 0.65 * math.sin(side), 0.07)
    memory = ObstacleMemory(known=(mug,))
    planned = plan_observation_route(memory, start, ga, arm, RESOURCES, MotionParams(0.5, 1.0))
    assert not isinstance(planned, NoPlan)
    best = planned.best
    away_m = math.dist((best.x_m, best.y_m), ga[:2])
    assert away_m >= RESOURCES.drive.min_observation_distance_m - 1e-9
