"""The observation pose is not planned where the chance of seeing the gesture is negligible
while better cells are reachable (similar-colour seed 11: the start at P(D and O) 0.01-0.06
chosen over cells of 0.45-0.5, 0 of 9 gestures seen), and still planned when no cell is better."""

from __future__ import annotations

import pytest

from agents.observer.activities import observation_pose
from agents.observer.activities.observation_pose import LOW_WATCH_SUCCESS, plan_observation_route
from agents.observer.obstacles import ObstacleMemory
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams
from agents.planning.objective import NoPlan
from tests.observer_node.harness import resources

RESOURCES = resources()
MOTION = MotionParams(0.5, 1.0)
OBJECTS = (
    (-0.51, 0.81),
    (-0.36, 1.3),
    (-1.01, 0.68),
    (-0.09, 1.07),
    (1.38, -0.87),
    (-0.77, -1.27),
    (1.0, -0.7),
    (-0.53, 0.4),
)
KNOWN = ObstacleMemory(known=tuple(Disc(x, y, 0.1) for x, y in OBJECTS))
GESTURER = (0.15, 0.25, 2.41)  # pointing at the teddy, its back to the observer
START = (-0.30, -0.955, 1.47)


@pytest.mark.parametrize("arm", ["left", "right"])
def test_a_pose_with_a_real_chance_is_planned_over_staying_behind_the_gesturer(arm):
    plan = plan_observation_route(KNOWN, START, GESTURER, arm, RESOURCES, MOTION)
    assert not isinstance(plan, NoPlan), plan
    assert plan.best.success > LOW_WATCH_SUCCESS


def test_with_no_cell_above_the_floor_it_plans_over_every_cell(monkeypatch):
    monkeypatch.setattr(observation_pose, "LOW_WATCH_SUCCESS", 0.999)
    plan = plan_observation_route(KNOWN, START, GESTURER, "right", RESOURCES, MOTION)
    assert not isinstance(plan, NoPlan), plan
    assert 0.0 < plan.best.success <= 0.999
