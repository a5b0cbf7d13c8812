"""The planner alternatives (agents/planning/planners.py): each picks what its name says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.gesturer.settings import GesturerSettings
from agents.observer.approach import cells_keeping_gesturer_in_view
from agents.observer.settings import ObserverSettings
from agents.planning.gesture_plan import PointingParams, plan_pointing
from agents.planning.grid import Disc, GridSpec, build_occupancy
from agents.planning.observation_plan import plan_observation
from agents.planning.planners import GESTURER_PLANNERS, OBSERVER_PLANNERS, choose_observation, choose_pointing
from tests.described import gesturer_scene

START = (0.4, 0.4, 0.0)


def _pointing_scene():
    spec = GridSpec.from_bounds(0.0, 4.0, 0.0, 4.0, 0.1)
    objects_xyz = np.array([[1.2, 2.0, 0.05], [1.7, 2.0, 0.05], [2.2, 2.0, 0.03], [2.7, 2.0, 0.05], [2.2, 2.6, 0.05]])
    return build_occupancy(spec, [Disc(x, y, 0.07) for x, y, _ in objects_xyz], 0.2), objects_xyz


@pytest.mark.parametrize("target", [0, 2, 4])
def test_gesturer_planners_choose_the_optimum_the_most_probable_cell_and_the_start(target):
    grid, objects_xyz = _pointing_scene()
    plans = {p: plan_pointing(grid, START, objects_xyz, target, PointingParams(planner=p)) for p in GESTURER_PLANNERS}
    expected, top, stay = plans["expected-time"], plans["max-probability"], plans["stay"]
    active = expected.objective.active
    assert expected.best.t_total_s == pytest.approx(np.min(expected.t_total_s[active]))
    assert top.best.success == pytest.approx(np.max(top.success[active]))
    assert top.best == expected.max_success and stay.best == expected.stay
    assert (stay.best.x_m, stay.best.y_m, stay.best.t_motion_s) == (START[0], START[1], 0.0)
    tx, ty = objects_xyz[target, :2]
    assert stay.best.yaw_rad == pytest.approx(math.atan2(ty - START[1], tx - START[0]))
    # The paper's claim at the level of the model: the optimum is never slower in expectation.
    assert expected.best.t_total_s <= top.best.t_total_s + 1e-9
    assert expected.best.t_total_s <= stay.best.t_total_s + 1e-9
    # The maps do not depend on the choice.
    np.testing.assert_array_equal(expected.t_total_s, top.t_total_s)


def test_an_unknown_planner_is_refused():
    grid, objects_xyz = _pointing_scene()
    plan = plan_pointing(grid, START, objects_xyz, 0)
    with pytest.raises(ValueError, match="unknown gesturer planner"):
        choose_pointing(plan.best, plan.max_success, plan.stay, "fastest")
    with pytest.raises(ValueError, match="unknown observer planner"):
        choose_observation(plan, "fastest", np.ones(plan.spec.shape, bool))


def _observation_plan(synthetic_model, fov_table):
    spec = GridSpec.from_bounds(-3.0, 3.0, -3.0, 3.0, 0.15)
    objects = [Disc(0.8, 0.0, 0.05), Disc(1.1, 0.4, 0.05), Disc(1.1, -0.4, 0.05)]
    grid = build_occupancy(spec, objects, 0.33, [Disc(0.0, 0.0, 0.48)])
    plan = plan_observation(grid, (-2.6, 2.6, -0.8), (0.0, 0.0, 0.0), "right", synthetic_model, fov_table)
    x_m, y_m = spec.cell_centers_m()
    return plan, cells_keeping_gesturer_in_view(x_m, y_m, plan.final_yaw_rad, (0.0, 0.0), math.radians(22.0))


def test_observer_planners_choose_the_optimum_in_view_the_nearest_in_view_and_the_start(synthetic_model, fov_table):
    plan, in_view = _observation_plan(synthetic_model, fov_table)
    chosen = {p: choose_observation(plan, p, in_view) for p in OBSERVER_PLANNERS}
    expected, nearest, stay = (chosen[p][0] for p in ("expected-time", "nearest", "stay"))
    assert expected.t_total_s == pytest.approx(np.min(np.where(in_view, plan.t_total_s, np.inf)))
    seen = in_view & (plan.p_overlap > 0) & np.isfinite(plan.t_motion_s)
    assert nearest.t_motion_s + nearest.t_point_s == pytest.approx(np.min((plan.t_motion_s + plan.t_point_s)[seen]))
    assert in_view[nearest.cell] and in_view[expected.cell]
    assert nearest.t_motion_s <= expected.t_motion_s + 1e-9  # nearest is sooner there...
    assert expected.t_total_s <= nearest.t_total_s + 1e-9  # ...and never better in expectation
    assert (stay.x_m, stay.y_m, stay.t_motion_s) == (-2.6, 2.6, 0.0)
    for pose, path in chosen.values():  # each path ends at its pose
        assert path[-1][:2] == pytest.approx((pose.x_m, pose.y_m))


def test_no_cell_in_view_falls_back_to_the_plans_optimum(synthetic_model, fov_table):
    plan, in_view = _observation_plan(synthetic_model, fov_table)
    nothing = np.zeros_like(in_view)
    for planner in ("expected-time", "nearest"):
        assert choose_observation(plan, planner, nothing)[0] == plan.best


def test_the_planner_is_a_setting_of_each_agent():
    assert GesturerSettings().planner == "expected-time" and ObserverSettings().planner == "expected-time"
    scene = gesturer_scene(GesturerSettings(planner="stay"))
    assert scene.pointing.planner == "stay"
    with pytest.raises(ValueError):
        GesturerSettings(planner="nearest")
    with pytest.raises(ValueError):
        ObserverSettings(planner="max-probability")
