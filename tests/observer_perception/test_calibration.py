"""The calibration experiment: its trial grid, single trials in the simulator, and the model
files it ships."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lab.observer_calibration import gesture_trials as gt

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"
MODELS = Path(__file__).resolve().parents[2] / "agents" / "observer" / "models"
SYMBOLS = ("car", "duck", "mug", "teddy", "ball", "block")


def test_grid_is_the_papers_4480_trials():
    specs = gt.trial_grid(0, SYMBOLS)
    assert len(specs) == 4480
    assert [s.index for s in specs] == list(range(4480))
    cells = {(s.distance_m, s.direction_deg, s.arm) for s in specs}
    assert len(cells) == 14 * 16 * 2
    assert {s.distance_m for s in specs} == {round(0.1 * i, 1) for i in range(1, 15)}
    assert sorted({s.direction_deg for s in specs}) == [22.5 * i for i in range(16)]


def test_layouts_are_seeded_spread_out_and_targets_on_the_arms_side():
    specs = gt.trial_grid(3, SYMBOLS)
    assert specs[:50] == gt.trial_grid(3, SYMBOLS)[:50]
    assert specs[:50] != gt.trial_grid(4, SYMBOLS)[:50]
    for spec in specs[:400]:
        xy = np.array([(x, y) for _, x, y, _ in spec.layout])
        gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(len(xy)) * 9
        assert gaps.min() >= 0.25
        target_y = next(y for symbol, _, y, _ in spec.layout if symbol == spec.target)
        assert target_y <= 0.05 if spec.arm == "right" else target_y >= -0.05


def _spec(distance_m, direction_deg, arm, repeat=0):
    grid = gt.trial_grid(0, SYMBOLS)
    return next(
        s for s in grid if (s.distance_m, s.direction_deg, s.arm, s.repeat) == (distance_m, direction_deg, arm, repeat)
    )


@pytest.fixture(scope="module")
def runner():
    runner = gt.TrialRunner(str(DEMO), 0)
    yield runner
    runner.close()


def test_a_trial_in_clear_view_succeeds_and_one_behind_the_torso_fails(runner):
    clear = runner.run(_spec(1.2, 315.0, "right"))
    assert clear.seen and clear.success and clear.ray_error_deg < 10.0
    hidden = runner.run(_spec(1.2, 112.5, "right"))
    assert not hidden.seen and not hidden.success and hidden.failure in ("arm_not_seen", "arm_too_short")
    mirrored = runner.run(_spec(1.2, 247.5, "left"))
    assert not mirrored.seen


def test_trial_results_depend_on_the_trial_not_on_what_ran_before():
    spec = _spec(1.0, 22.5, "left", repeat=3)
    first = gt.TrialRunner(str(DEMO), 0)
    try:
        alone = first.run(spec)
    finally:
        first.close()
    second = gt.TrialRunner(str(DEMO), 0)
    try:
        second.run(_spec(0.9, 0.0, "right"))
        after_another = second.run(spec)
    finally:
        second.close()
    assert replace(alone, gesture_ms=0.0) == replace(after_another, gesture_ms=0.0)


def test_results_round_trip_through_csv_and_become_planning_trials(tmp_path, runner):
    results = [runner.run(_spec(1.3, 0.0, "left")), runner.run(_spec(0.2, 90.0, "right"))]
    gt.write_results(results, tmp_path / "trials.csv")
    again = gt.read_results(tmp_path / "trials.csv")
    for a, b in zip(results, again):
        assert (a.index, a.arm, a.success, a.seen, a.failure, a.target_in_view) == (
            b.index,
            b.arm,
            b.success,
            b.seen,
            b.failure,
            b.target_in_view,
        )
        assert b.distance_m == pytest.approx(a.distance_m)
    trials = gt.planning_trials(again)
    assert not trials.synthetic and len(trials) == 2
    assert trials.direction_rad[0] == pytest.approx(0.0)


def test_shipped_detection_model_has_the_mirrored_occlusion_sectors():
    from agents.planning.detection_gp import load_detection_model

    model = load_detection_model(MODELS / "detection_model.json")
    assert not model.synthetic and model.left is not None  # fitted per arm, not mirrored by construction
    left_of_ga, right_of_ga = math.radians(112.5), math.radians(-112.5)
    for d in (1.0, 1.2, 1.4):
        assert model.predict_success(np.array(d), np.array(left_of_ga), "right") < 0.3
        assert model.predict_success(np.array(d), np.array(right_of_ga), "left") < 0.3
        assert model.predict_success(np.array(d), np.array(right_of_ga), "right") > 0.7
        assert model.predict_success(np.array(d), np.array(left_of_ga), "left") > 0.7
