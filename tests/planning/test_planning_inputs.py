"""Every planner entry answers a typed outcome, never an exception, for inputs nothing can be
planned from: a start outside the grid, an enclosed start, degenerate poses and objects
(issue 15, item 2: an out-of-grid start once killed the observer)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.planning.gesture_plan import PointingPlan, try_plan_pointing
from agents.planning.grid import Disc, GridSpec, build_occupancy
from agents.planning.objective import NoPlan
from agents.planning.observation_plan import ObservationPlan, try_plan_observation

SPEC = GridSpec.from_bounds(-2.0, 2.0, -2.0, 2.0, 0.1)
OBJECTS_XYZ = np.array([[0.5, 0.5, 0.05], [-0.5, 0.8, 0.05], [0.9, -0.4, 0.05]])
GA_POSE = (0.0, 0.0, 0.0)
BAD_STARTS = {
    "outside the grid": (2.3, 0.0, 0.0),
    "far outside": (1e6, -1e6, 0.0),
    "not finite": (math.nan, 0.0, 0.0),
    "infinite yaw": (0.0, 0.0, math.inf),
    "too short": (0.0, 0.0),
}


def _open_grid():
    return build_occupancy(SPEC, [Disc(x, y, 0.07) for x, y, _ in OBJECTS_XYZ], 0.2)


def _enclosed_grid(centre=(-1.2, -1.2)):
    """A ring of wall around ``centre``: the start reaches its own cell only."""
    ring = [Disc(centre[0] + 0.4 * math.cos(a), centre[1] + 0.4 * math.sin(a), 0.1) for a in np.linspace(0, 6.2, 40)]
    return build_occupancy(SPEC, ring, 0.2)


@pytest.mark.parametrize("case", sorted(BAD_STARTS))
def test_observation_planner_bad_start_is_no_plan(case, synthetic_model, fov_table):
    plan = try_plan_observation(_open_grid(), BAD_STARTS[case], GA_POSE, "right", synthetic_model, fov_table)
    assert isinstance(plan, NoPlan) and "start" in plan.reason


@pytest.mark.parametrize("case", sorted(BAD_STARTS))
def test_pointing_planner_bad_start_is_no_plan(case):
    plan = try_plan_pointing(_open_grid(), BAD_STARTS[case], OBJECTS_XYZ, 0)
    assert isinstance(plan, NoPlan) and "start" in plan.reason


def test_observation_planner_degenerate_inputs(synthetic_model, fov_table):
    grid, start = _open_grid(), (-1.5, -1.5, 0.0)
    for ga_pose, arm in [((math.nan, 0.0, 0.0), "right"), ((0.0, 0.0), "right"), (GA_POSE, "middle")]:
        plan = try_plan_observation(grid, start, ga_pose, arm, synthetic_model, fov_table)
        assert isinstance(plan, NoPlan), (ga_pose, arm)


@pytest.mark.parametrize(
    ("objects_xyz", "target", "says"),
    [
        (np.zeros((0, 3)), 0, "shape"),
        (OBJECTS_XYZ[:, :2], 0, "shape"),
        (np.array([[math.nan, 0.0, 0.0]]), 0, "finite"),
        (OBJECTS_XYZ, 3, "target_index"),
        (OBJECTS_XYZ, -1, "target_index"),
    ],
)
def test_pointing_planner_degenerate_objects(objects_xyz, target, says):
    plan = try_plan_pointing(_open_grid(), (-1.5, -1.5, 0.0), objects_xyz, target)
    assert isinstance(plan, NoPlan) and says in plan.reason


def test_enclosed_start_stays_or_answers_no_plan(synthetic_model, fov_table):
    """Enclosed, the only reachable cell is the start: a plan stays there; NoPlan otherwise."""
    grid, start = _enclosed_grid(), (-1.2, -1.2, 0.0)
    start_cell = SPEC.cell_of(start[0], start[1])
    for plan in (
        try_plan_observation(grid, start, GA_POSE, "right", synthetic_model, fov_table),
        try_plan_pointing(grid, start, OBJECTS_XYZ, 0),
    ):
        assert isinstance(plan, ObservationPlan | PointingPlan | NoPlan)
        if not isinstance(plan, NoPlan):
            assert SPEC.cell_of(plan.best.x_m, plan.best.y_m) == start_cell


def test_every_cell_blocked_is_still_an_answer(synthetic_model, fov_table):
    """A grid with no free cell at all (the start counts as free): stay, or NoPlan."""
    blocked = build_occupancy(SPEC, [Disc(0.0, 0.0, 10.0)])
    start = (-1.5, -1.5, 0.0)
    for plan in (
        try_plan_observation(blocked, start, GA_POSE, "right", synthetic_model, fov_table),
        try_plan_pointing(blocked, start, OBJECTS_XYZ, 0),
    ):
        assert isinstance(plan, ObservationPlan | PointingPlan | NoPlan)
