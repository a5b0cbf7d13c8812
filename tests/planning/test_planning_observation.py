"""Detection GP (eqs 10-11), FOV overlap (eq 12) and the observer's plan (eqs 9, 13)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from agents.planning.detection_gp import (
    DetectionModelError,
    Trials,
    fit_detection_model,
    load_detection_model,
    load_shipped_detection_model,
    load_trials,
    save_detection_model,
    save_trials,
    synthetic_trials,
)
from agents.planning.fov import FovParams, fov_overlap, fov_overlap_at_heading
from agents.planning.grid import Disc, GridSpec, build_occupancy
from agents.planning.lattice import wrap_angle_rad
from agents.planning.observation_plan import plan_observation

DEG = math.pi / 180


def test_gp_recovers_the_occlusion_sector_of_its_training_data(synthetic_model):
    d = np.full(5, 0.8)
    inside = np.deg2rad([95.0, 112.5, 130.0, 100.0, 125.0])  # the synthetic sector: 67.5-157.5 deg
    outside = np.deg2rad([-90.0, -30.0, 0.0, 30.0, 180.0])
    right_in = synthetic_model.predict_success(d, inside, "right")
    right_out = synthetic_model.predict_success(d, outside, "right")
    assert np.all(right_in < 0.25), right_in
    assert np.all(right_out > 0.8), right_out
    # The left arm is the mirror image.
    np.testing.assert_allclose(synthetic_model.predict_success(d, -inside, "left"), right_in)
    assert np.all(synthetic_model.predict_success(d, inside, "left") > 0.8)


def test_gp_fitted_per_arm_also_finds_each_sector():
    model = fit_detection_model(synthetic_trials(np.random.default_rng(3)), mirror=False)
    assert not model.mirrored
    d = np.full(2, 0.7)
    assert np.all(model.predict_success(d, np.deg2rad([110.0, 120.0]), "right") < 0.25)
    assert np.all(model.predict_success(d, np.deg2rad([-110.0, -120.0]), "left") < 0.25)
    assert np.all(model.predict_success(d, np.deg2rad([-110.0, -120.0]), "right") > 0.8)


def test_gp_predictions_are_probabilities_and_wrap_around(synthetic_model):
    rng = np.random.default_rng(0)
    d = rng.uniform(0.0, 4.0, 500)
    a = rng.uniform(-10.0, 10.0, 500)
    p = synthetic_model.predict_success(d, a, "right")
    assert p.shape == (500,) and np.all((p >= 0) & (p <= 1))
    np.testing.assert_allclose(p, synthetic_model.predict_success(d, a + 2 * math.pi, "right"), atol=1e-9)
    near_pi = synthetic_model.predict_success(np.array([0.6, 0.6]), np.array([math.pi - 1e-4, -math.pi + 1e-4]))
    assert abs(near_pi[0] - near_pi[1]) < 1e-3
    grid = synthetic_model.predict_success(np.ones((3, 4)), np.zeros((3, 4)), "left")
    assert grid.shape == (3, 4)


def test_tabulated_prediction_is_close_to_the_exact_gp(synthetic_model):
    rng = np.random.default_rng(5)
    d, a = rng.uniform(0.0, 5.0, 3000), rng.uniform(-7.0, 7.0, 3000)
    for arm in ("right", "left"):
        exact = synthetic_model.predict_success(d, a, arm)
        fast = synthetic_model.predict_success(d, a, arm, tabulated=True)
        assert np.max(np.abs(exact - fast)) < 0.02


def test_model_and_trials_files_round_trip(tmp_path, synthetic_model):
    path = tmp_path / "model.json"
    save_detection_model(synthetic_model, path)
    loaded = load_detection_model(path)
    d, a = np.linspace(0.1, 2.0, 30), np.linspace(-3, 3, 30)
    for arm in ("right", "left"):
        np.testing.assert_allclose(
            loaded.predict_success(d, a, arm), synthetic_model.predict_success(d, a, arm), atol=1e-6
        )
    trials = synthetic_trials(np.random.default_rng(1))
    assert len(trials) == 4480 and trials.synthetic
    csv_path = tmp_path / "trials.csv"
    save_trials(trials, csv_path)
    back = load_trials(csv_path)
    assert len(back) == 4480
    assert np.array_equal(back.success, trials.success) and list(back.arm) == list(trials.arm)


def test_shipped_model_loads_and_is_labelled():
    model = load_shipped_detection_model()
    assert model.synthetic, "replace this assertion when the calibrated model ships"
    assert 0.0 <= float(model.predict_success(np.array(1.0), np.array(0.0))) <= 1.0


@pytest.mark.parametrize(
    "content, message",
    [
        ("not json", "not JSON"),
        (json.dumps({"format": "other"}), "not a detection model"),
        (json.dumps({"format": "anchoring.detection-gp", "version": 99}), "version 99"),
        (json.dumps({"format": "anchoring.detection-gp", "version": 1, "right": {}}), "malformed"),
    ],
)
def test_bad_model_files_give_clear_errors(tmp_path, content, message):
    path = tmp_path / "m.json"
    path.write_text(content)
    with pytest.raises(DetectionModelError, match=message):
        load_detection_model(path)


@pytest.mark.parametrize(
    "content, message",
    [
        ("a,b,c,d\n", "header"),
        ("distance_m,direction_rad,arm,success\n0.5,0.1,right\n", "expected 4 fields"),
        ("distance_m,direction_rad,arm,success\n0.5,0.1,middle,1\n", "arm must be"),
        ("distance_m,direction_rad,arm,success\n0.5,x,right,1\n", "must be numbers"),
        ("distance_m,direction_rad,arm,success\n0.5,0.1,right,2\n", "success must be 0 or 1"),
    ],
)
def test_bad_trials_files_give_clear_errors(tmp_path, content, message):
    path = tmp_path / "t.csv"
    path.write_text(content)
    with pytest.raises(DetectionModelError, match=message):
        load_trials(path)


def test_trials_validation():
    with pytest.raises(DetectionModelError, match="length"):
        Trials(np.zeros(2), np.zeros(3), np.array(["left", "left"]), np.zeros(2, bool))


# ----------------------------------------------------------------------------- FOV


def test_fov_overlap_of_coincident_equal_agents_is_one():
    params = FovParams(oa_hfov_deg=61.0, oa_range_m=1.5)
    overlap, beta = fov_overlap(np.zeros((1, 2)), params)
    assert overlap[0] == pytest.approx(1.0, abs=1e-9)
    assert beta[0] == pytest.approx(0.0, abs=1.0 * DEG)
    assert fov_overlap_at_heading(np.zeros((1, 2)), np.zeros(1), params)[0] == pytest.approx(1.0)


def test_fov_overlap_of_back_to_back_agents_far_apart_is_zero():
    params = FovParams()
    behind = np.array([[-0.5, 0.0], [-2.0, 0.3]])
    assert np.all(fov_overlap_at_heading(behind, np.full(2, math.pi), params) == 0.0)
    far = np.array([[-3.2, 0.0], [0.0, 3.1], [5.0, 5.0]])  # beyond both ranges, any heading
    overlap, _ = fov_overlap(far, params)
    assert np.all(overlap == 0.0)


def test_fov_max_matches_brute_force_over_headings():
    params = FovParams()
    rng = np.random.default_rng(4)
    rel = rng.uniform(-2.0, 2.5, size=(12, 2))
    overlap, beta = fov_overlap(rel, params)
    headings = np.deg2rad(np.arange(360.0))
    brute = np.stack([fov_overlap_at_heading(rel, np.full(len(rel), h), params) for h in headings], axis=1)
    np.testing.assert_allclose(overlap, brute.max(axis=1), atol=0.02)
    at_beta = fov_overlap_at_heading(rel, beta, params)
    np.testing.assert_allclose(at_beta, overlap, atol=0.02)


def test_fov_table_is_mirror_symmetric_and_bounded(fov_table):
    assert fov_table.overlap.shape == (40, 40) and fov_table.spec.resolution_m == pytest.approx(0.15)
    assert np.all((fov_table.overlap >= 0) & (fov_table.overlap <= 1))
    np.testing.assert_allclose(fov_table.overlap, fov_table.overlap[::-1], atol=0.01)
    seen = fov_table.overlap > 0.05
    np.testing.assert_allclose(
        np.abs(wrap_angle_rad(fov_table.beta_rad + fov_table.beta_rad[::-1]))[seen], 0.0, atol=3 * DEG
    )


# ----------------------------------------------------------------------------- OA plan


def _symmetric_oa_scene():
    spec = GridSpec.from_bounds(-3.0, 3.0, -3.0, 3.0, 0.15)
    objects = [Disc(0.8, 0.0, 0.05), Disc(1.1, 0.4, 0.05), Disc(1.1, -0.4, 0.05)]
    return build_occupancy(spec, objects, 0.33, [Disc(0.0, 0.0, 0.48)])


@pytest.mark.parametrize("arm", ["right", "left"])
def test_observation_plan_invariants(arm, synthetic_model, fov_table):
    grid = _symmetric_oa_scene()
    plan = plan_observation(grid, (-2.6, 2.6, -0.8), (0.0, 0.0, 0.0), arm, synthetic_model, fov_table)
    finite = np.isfinite(plan.t_total_s)
    assert np.all(plan.t_total_s[finite] >= plan.t_motion_s[finite] + plan.t_point_s[finite] - 1e-9)
    np.testing.assert_allclose(plan.success, plan.p_detect * plan.p_overlap)
    assert np.all((plan.success >= 0) & (plan.success <= 1))
    assert plan.best.success > 0 and plan.objective.active[plan.best.cell]
    assert not grid.occupied[plan.best.cell]
    assert plan.final_heading_rad == pytest.approx(plan.final_yaw_rad[plan.best.cell])
    assert plan.path[-1][2] == pytest.approx(plan.final_heading_rad)
    assert plan.best.t_total_s <= min(plan.max_success.t_total_s, plan.stay.t_total_s) + 1e-9
    # Outside both FOV ranges nothing can be seen: inactive.
    x_m, y_m = grid.spec.cell_centers_m()
    assert not plan.objective.active[np.hypot(x_m, y_m) > 3.05].any()


def test_left_and_right_plans_mirror_each_other(synthetic_model, fov_table):
    grid = _symmetric_oa_scene()
    assert np.array_equal(grid.occupied, grid.occupied[::-1])
    right = plan_observation(grid, (-2.625, 2.625, -0.8), (0.0, 0.0, 0.0), "right", synthetic_model, fov_table)
    left = plan_observation(grid, (-2.625, -2.625, 0.8), (0.0, 0.0, 0.0), "left", synthetic_model, fov_table)
    np.testing.assert_allclose(left.success, right.success[::-1], atol=0.02)
    finite = np.isfinite(right.t_total_s[::-1]) & np.isfinite(left.t_total_s)
    np.testing.assert_allclose(left.t_total_s[finite], right.t_total_s[::-1][finite], rtol=0.05)


def test_rotated_gesturer_rotates_the_success_map(synthetic_model, fov_table):
    spec = GridSpec.from_bounds(-3.0, 3.0, -3.0, 3.0, 0.15)
    grid = build_occupancy(spec, [], 0.0, [Disc(0.0, 0.0, 0.45)])
    facing_x = plan_observation(grid, (-2.6, -2.6, 0.0), (0.0, 0.0, 0.0), "right", synthetic_model, fov_table)
    facing_y = plan_observation(grid, (-2.6, -2.6, 0.0), (0.0, 0.0, math.pi / 2), "right", synthetic_model, fov_table)
    # Turning the world a quarter turn CCW maps the cell [iy, ix] to [ix, n - 1 - iy].
    np.testing.assert_allclose(np.rot90(facing_x.success, k=-1), facing_y.success, atol=1e-6)


def test_bad_arm_is_rejected(synthetic_model, fov_table):
    with pytest.raises(ValueError, match="arm"):
        plan_observation(_symmetric_oa_scene(), (-2.6, 2.6, 0.0), (0.0, 0.0, 0.0), "middle", synthetic_model, fov_table)
