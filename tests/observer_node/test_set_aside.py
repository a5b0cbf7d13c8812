"""What the task put down is not its target (multi-task seed 86, protocol 1.4): the look
along the ray and the detection by model pass over the candidate at a set-aside place, and
the DecisionInput they show carries the places, for `anchoring evaluate`. Stepped by hand on
frames ray-cast from the observer's camera mount, so perception decides what is seen."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities import activity_for
from agents.observer.activities.base import Begin, Captured, Say, Show, Situation
from agents.observer.activities.observe import Observe, Wait
from agents.observer.perception.gesture import GestureDetection, PointingRay
from agents.observer.perception.object_model import ObjectModel, rg_histogram
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.pipeline import GestureObservation, ObservationOutcome
from agents.observer.telemetry import DecisionInput
from protocol.kinematics import base_to_world, frame_matrix
from tests.observer_node.test_view_backoff import DESCRIPTION, INTRINSICS, _situation
from tests.observer_perception.synthetic import axis_box, render

HAND_M = np.array([0.0, -1.8, 0.45])
PUT_DOWN = axis_box([0.0, 0.0, 0.05], [0.1, 0.1, 0.1], [210, 30, 30])  # on the ray, put down in this task
TARGET = axis_box([0.28, 0.05, 0.05], [0.1, 0.1, 0.1], [200, 40, 36])  # 8 deg off the ray, another red
ME = (1.6, 0.0, math.pi)  # both in view, 1.3-1.6 m ahead
ASIDE = ((0.03, -0.02),)  # where the put-down landed, as the world reported it


def _frame(pose):
    cam2world = base_to_world(*pose) @ frame_matrix(DESCRIPTION.camera.mount)
    return render([PUT_DOWN, TARGET], cam2world, INTRINSICS, np.random.default_rng(1))


def _shown_inputs(requests) -> list[DecisionInput]:
    return [r.record for r in requests if isinstance(r, Show) and isinstance(r.record, DecisionInput)]


def _look_along_the_ray(set_aside) -> tuple[io.GestureObserved, list[str], list[DecisionInput]]:
    direction = PUT_DOWN.centre_m - HAND_M
    direction /= np.linalg.norm(direction)
    ray = PointingRay(HAND_M, direction, HAND_M - 0.4 * direction)
    detection = GestureDetection(True, ray, 0.8, None, np.zeros((0, 3)), 0.5, 1.0, 0)
    first = GestureObservation(ObservationOutcome.TARGET_NOT_IN_VIEW, detection, None, (), None, None, 1, 1)
    state = Observe(
        1,
        io.ObserveGesture(1, "gesturer", "car", "right", 1, 1, 2.0, set_aside),
        wait=Wait.RAY_FRAME,
        first=first,
        heading_rad=ME[2],
    )
    step = state.step(Captured(_frame(ME), None), _situation(ME))
    said = [r.text for r in step.requests if isinstance(r, Say)]
    assert isinstance(step.answer, io.GestureObserved), said
    return step.answer, said, _shown_inputs(step.requests)


def test_the_look_along_the_ray_passes_over_what_the_task_put_down():
    plain, _, _ = _look_along_the_ray(())
    assert plain.success and math.dist(plain.object_xy_m, PUT_DOWN.centre_m[:2]) < 0.08
    answer, said, _ = _look_along_the_ray(ASIDE)
    assert answer.success, said
    assert math.dist(answer.object_xy_m, TARGET.centre_m[:2]) < 0.08
    assert any("(1 set aside: put down in this task)" in line for line in said), said


def _situation_with_model(me) -> Situation:
    """A stored model both reds match, the put-down one better."""
    bins = PerceptionParams().object_model.bins
    put_down, target = (rg_histogram(np.tile(np.array(c) / 255.0, (50, 1)), bins) for c in (PUT_DOWN.rgb, TARGET.rgb))
    model = ObjectModel("car", 0.6 * put_down + 0.4 * target)
    return replace(_situation(me), models_of=lambda symbol: [model])


def _detect(set_aside):
    detect = activity_for(io.DetectByModel(5, "car", set_aside))
    situation = _situation_with_model(ME)
    step = detect.step(Begin(), situation)
    assert step.activity is not None
    return step.activity.step(Captured(_frame(ME), None), situation)


def test_a_detection_by_model_passes_over_what_the_task_put_down_and_records_the_places():
    plain = _detect(())
    assert isinstance(plain.answer, io.DetectionDone) and plain.answer.found
    assert math.dist(plain.answer.object_xy_m, PUT_DOWN.centre_m[:2]) < 0.08
    step = _detect(ASIDE)
    assert isinstance(step.answer, io.DetectionDone) and step.answer.found
    assert math.dist(step.answer.object_xy_m, TARGET.centre_m[:2]) < 0.08
    [shown] = _shown_inputs(step.requests)
    assert shown.set_aside_xy_m == ASIDE and shown.step == "detection"
