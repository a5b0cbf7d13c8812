"""The vMF pointing model (eq 3) and the gesturer's expected-time plan (eqs 4-8)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.planning.gesture_plan import PointingParams, plan_pointing
from agents.planning.grid import Disc, GridSpec, OccupancyGrid, build_occupancy
from agents.planning.objective import count_local_minima, expected_time
from agents.planning.pointing import selection_probabilities, success_probability

objects_strategy = st.lists(st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(0.0, 0.3)), min_size=1, max_size=6)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(objects=objects_strategy, kappa=st.floats(1.0, 200.0), origin=st.tuples(st.floats(-3, 3), st.floats(-3, 3)))
def test_success_in_unit_interval_and_selection_rows_sum_to_one(objects, kappa, origin):
    objects_xyz = np.array(objects)
    origins = np.array([[origin[0], origin[1], 0.43], [0.0, 0.0, 0.43]])
    selection = selection_probabilities(origins, objects_xyz, kappa)
    assert selection.shape == (2, len(objects), len(objects))
    np.testing.assert_allclose(selection.sum(axis=-1), 1.0)
    for i in range(len(objects)):
        p = success_probability(origins, objects_xyz, i, kappa)
        assert np.all((p > 0.0) & (p <= 1.0))
        np.testing.assert_allclose(p, selection[:, i, i])


def test_single_object_always_succeeds_and_collinear_objects_split():
    origin = np.array([0.0, 0.0, 1.0])
    assert success_probability(origin, np.array([[1.0, 0.0, 0.0]]), 0) == pytest.approx(1.0)
    same_direction = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, -1.0]])  # both on one 3-D ray
    assert success_probability(origin, same_direction, 0) == pytest.approx(0.5)


def test_pointing_from_shoulder_height_passes_over_a_nearer_lower_object():
    """Collinear on the floor plane, the two objects are apart in 3-D from the shoulder."""
    objects_xyz = np.array([[0.5, 0.0, 0.05], [1.0, 0.0, 0.05]])
    at_floor = success_probability(np.array([0.0, 0.0, 0.05]), objects_xyz, 1)
    at_shoulder = success_probability(np.array([0.0, 0.0, 0.43]), objects_xyz, 1)
    assert at_floor == pytest.approx(0.5)
    assert at_shoulder > 0.9


def _paper_like_scene():
    spec = GridSpec.from_bounds(0.0, 4.0, 0.0, 4.0, 0.1)
    objects_xyz = np.array([[1.2, 2.0, 0.05], [1.7, 2.0, 0.05], [2.2, 2.0, 0.03], [2.7, 2.0, 0.05], [2.2, 2.6, 0.05]])
    grid = build_occupancy(spec, [Disc(x, y, 0.07) for x, y, _ in objects_xyz], 0.2)
    return grid, objects_xyz


@pytest.mark.parametrize("target", range(5))
def test_plan_invariants_on_the_paper_like_scene(target):
    grid, objects_xyz = _paper_like_scene()
    plan = plan_pointing(grid, (0.4, 0.4, 0.0), objects_xyz, target)
    finite = np.isfinite(plan.t_total_s)
    assert finite.any()
    assert np.all(plan.t_total_s[finite] >= plan.t_motion_s[finite] + plan.t_point_s[finite] - 1e-9)
    assert np.all(plan.t_point_s[finite] >= PointingParams().t_detect_s + PointingParams().t_arm_s)
    assert np.all((plan.success > 0) & (plan.success <= 1))
    assert not np.isfinite(plan.t_total_s[grid.occupied & (plan.motion.min_cost_s() > 0)]).any()
    assert plan.t_total == pytest.approx(np.min(plan.t_total_s[finite]))
    assert plan.best.t_total_s <= plan.max_success.t_total_s + 1e-9
    assert plan.best.t_total_s <= plan.stay.t_total_s + 1e-9 or plan.stay.success > plan.best.success
    assert plan.max_success.success == pytest.approx(np.max(plan.success[finite]))
    # The final pose faces the target and the path ends there.
    x, y, yaw = plan.path[-1]
    tx, ty = objects_xyz[target, :2]
    assert (x, y) == pytest.approx((plan.best.x_m, plan.best.y_m))
    assert yaw == pytest.approx(math.atan2(ty - y, tx - x))
    # Eqs 6-8 recomputed from the maps.
    active = plan.objective.active
    p = plan.success[active]
    t_avg = np.sum(p * plan.t_motion_s[active]) / np.sum(p)
    assert plan.objective.t_avg_motion_s == pytest.approx(t_avg)
    assert plan.objective.t_rest_s == pytest.approx(t_avg / (1 - np.mean(1 - p)))


def test_mirror_symmetric_scene_gives_mirror_symmetric_maps():
    # 31 rows from y = -1.55 m: the middle row is centred on y = 0, the mirror axis.
    spec = GridSpec(0.0, -1.55, 0.1, 30, 31)
    objects_xyz = np.array([[1.5, 0.0, 0.05], [2.0, 0.4, 0.05], [2.0, -0.4, 0.05], [1.0, 0.7, 0.05], [1.0, -0.7, 0.05]])
    # Inflated radius 0.23 m: no cell centre lies on a disc boundary, where rounding would
    # break the symmetry of the occupancy itself.
    grid = build_occupancy(spec, [Disc(x, y, 0.05) for x, y, _ in objects_xyz], 0.18)
    assert np.array_equal(grid.occupied, grid.occupied[::-1])
    plan = plan_pointing(grid, (0.25, 0.0, 0.0), objects_xyz, 0)
    for name in ("success", "t_motion_s", "t_point_s", "t_total_s"):
        values = getattr(plan, name)
        np.testing.assert_allclose(values, values[::-1], rtol=1e-9, atol=1e-9, err_msg=name)


def test_enclosed_cell_is_never_chosen_even_if_it_is_the_best_spot():
    spec = GridSpec(0.0, 0.0, 0.1, 30, 30)
    objects_xyz = np.array([[1.55, 1.55, 0.05], [1.05, 1.05, 0.05]])
    occupied = np.zeros(spec.shape, dtype=bool)
    occupied[18:23, 18:23] = True  # a walled pocket right next to the target...
    occupied[20, 20] = False  # ...with a free but enclosed cell inside
    grid = OccupancyGrid(spec, occupied)
    plan = plan_pointing(grid, (0.25, 0.25, 0.0), objects_xyz, 0)
    assert not np.isfinite(plan.t_total_s[20, 20])
    assert plan.best.cell != (20, 20) and plan.max_success.cell != (20, 20)
    assert not plan.objective.active[20, 20]


def test_expected_time_formula_and_errors():
    success = np.array([[1.0, 0.5], [0.25, 0.0]])
    t_motion = np.array([[10.0, 2.0], [np.inf, 1.0]])
    t_point = np.full((2, 2), 3.0)
    result = expected_time(success, t_motion, t_point)
    assert result.active.tolist() == [[True, True], [False, False]]
    t_avg = (1.0 * 10 + 0.5 * 2) / 1.5
    n_avg = 1 / (1 - np.mean([0.0, 0.5]))
    assert result.t_rest_s == pytest.approx(t_avg * n_avg)
    assert result.t_total_s[0, 1] == pytest.approx(2 + 3 + 0.5 * t_avg * n_avg)
    assert np.isinf(result.t_total_s[1]).all()
    with pytest.raises(ValueError, match="no reachable"):
        expected_time(np.zeros((2, 2)), t_motion, t_point)


def test_count_local_minima():
    values = np.full((9, 9), 5.0)
    values[2, 2] = 1.0
    values[6, 6] = 2.0
    values[6, 5] = 2.0  # a two-cell plateau counts once
    values[0, 8] = np.inf
    assert count_local_minima(values) == 2
    x, y = np.meshgrid(np.arange(9.0), np.arange(9.0))
    assert count_local_minima((x - 4) ** 2 + (y - 4) ** 2) == 1


def test_bad_inputs_are_rejected():
    grid, objects_xyz = _paper_like_scene()
    with pytest.raises(ValueError, match="target_index"):
        plan_pointing(grid, (0.4, 0.4, 0.0), objects_xyz, 7)
    with pytest.raises(ValueError, match="shape"):
        plan_pointing(grid, (0.4, 0.4, 0.0), objects_xyz[:, :2], 0)
    with pytest.raises(ValueError, match="outside the grid"):
        plan_pointing(grid, (9.0, 0.4, 0.0), objects_xyz, 0)
