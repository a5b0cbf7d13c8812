"""The observation pose ends in a turn to face the gesturer: a pose where the base's corners
would sweep into a remembered obstacle is not planned while another one is (open-room seed 3:
the start, next to an object the base had touched, planned three rounds running, and each
final turn was blocked)."""

from __future__ import annotations

import math

import pytest

from agents.observer.activities.observation_pose import _arrival_yaw, plan_observation_route
from agents.observer.approach import turn_clear
from agents.observer.obstacles import ObstacleMemory
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams
from agents.planning.objective import NoPlan
from tests.observer_node.harness import resources

RESOURCES = resources()


@pytest.mark.parametrize("contact", [(-0.25, -0.2), (-0.3, 0.0), (0.0, -0.33), (0.2, -0.3)])
@pytest.mark.parametrize("gesturer", [(1.4, 0.0, math.pi), (1.2, 0.8, -2.5), (0.9, -1.0, 2.3)])
def test_the_final_turn_keeps_off_what_the_base_touched(contact, gesturer):
    touched = Disc(*contact, 0.06)
    memory = ObstacleMemory(known=(touched,), contacts=(touched,))
    start = (0.0, 0.0, 0.0)
    planned = plan_observation_route(memory, start, gesturer, "right", RESOURCES, MotionParams(0.5, 1.0))
    assert not isinstance(planned, NoPlan)
    best = planned.best
    arrival = (best.x_m, best.y_m, _arrival_yaw(start, planned.path))
    assert turn_clear(arrival, planned.yaw_rad, [touched], RESOURCES.drive)
