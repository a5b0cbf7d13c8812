"""A selection far off the ray while where the ray meets the floor is out of view is checked
by a look along the ray (occluders seeds 4 and 5: an object 6.6 and 10.4 deg off the ray was
selected while the target, farther along it, lay outside the view); of the two looks the
candidate nearer the ray is kept. Frames are ray-cast from the observer's camera mount
(test_view_backoff's renderer), so perception decides what is seen."""

from __future__ import annotations

import math

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Capture, Captured, MotionEnded, Move
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.pipeline import GestureObservation, ObservationOutcome, look_along_ray
from protocol.kinematics import base_to_world, frame_matrix
from tests.observer_node.test_view_backoff import (
    DESCRIPTION,
    GA,
    HAND_M,
    INTRINSICS,
    TARGET,
    _first_look,
    _observe,
    _situation,
)
from tests.observer_perception.synthetic import axis_box, render

OFF_RAY_RAD = math.radians(9.0)
_along = np.array([0.9, 0.7]) / math.hypot(0.9, 0.7)  # from the hand towards the target at the origin
_turned = np.array(
    [
        _along[0] * math.cos(OFF_RAY_RAD) - _along[1] * math.sin(OFF_RAY_RAD),
        _along[0] * math.sin(OFF_RAY_RAD) + _along[1] * math.cos(OFF_RAY_RAD),
    ]
)
DECOY_XY = HAND_M[:2] + 0.75 * _turned
DECOY = axis_box([float(DECOY_XY[0]), float(DECOY_XY[1]), 0.05], [0.1, 0.1, 0.1], [30, 30, 210])
ASIDE = (-1.5, 1.0, -1.15)  # the decoy in view, the target (and the ray's floor point) not


def _frame(pose, boxes):
    cam2world = base_to_world(*pose) @ frame_matrix(DESCRIPTION.camera.mount)
    return render(boxes, cam2world, INTRINSICS, np.random.default_rng(1))


def _look_from(pose, boxes) -> GestureObservation:
    """A look from ``pose`` selecting with the ray from the hand to the target's floor point."""
    return look_along_ray(
        _first_look((0.0, 0.0)), _frame(pose, boxes), GA, PerceptionParams(), np.random.default_rng(0)
    )


def _second_look(first: GestureObservation, boxes) -> io.GestureObserved:
    observe = _observe()
    acts = Acts(_situation(ASIDE))
    assert observe._doubtful(first, acts)
    turned = observe._turn_along_ray(first, acts, "doubtful")
    assert turned is not None
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    assert not move.waypoints_xy_m  # 1.8 m away: turning is enough
    pose = (ASIDE[0], ASIDE[1], move.final_yaw_rad)
    step = turned.step(MotionEnded("arrived"), _situation(pose))
    assert step.requests == (Capture(),)
    step = step.activity.step(Captured(_frame(pose, boxes), None), _situation(pose))
    assert isinstance(step.answer, io.GestureObserved)
    return step.answer


def test_a_candidate_far_off_the_ray_is_checked_by_looking_along_it():
    first = _look_from(ASIDE, [TARGET, DECOY])
    assert first.outcome is ObservationOutcome.SUCCESS and first.selection is not None
    assert first.selection.angle_rad > math.radians(5.0)
    assert first.target is not None and math.dist(first.target.centroid_m[:2], DECOY_XY) < 0.1
    answer = _second_look(first, [TARGET, DECOY])
    assert answer.success and answer.object_xy_m is not None
    assert math.dist(answer.object_xy_m, (0.0, 0.0)) < 0.1  # the target, on the ray


def test_the_first_choice_is_kept_when_the_look_along_the_ray_shows_nothing_nearer():
    first = _look_from(ASIDE, [DECOY])
    answer = _second_look(first, [DECOY])
    assert answer.success and answer.object_xy_m is not None
    assert math.dist(answer.object_xy_m, DECOY_XY) < 0.1


def test_no_doubt_when_the_ray_is_met_near_the_candidate_or_its_floor_point_is_in_view():
    facing = (-1.69, 0.45, -0.2)  # the target and the decoy in view
    near = _look_from(facing, [TARGET, DECOY])
    assert near.selection is not None and near.selection.angle_rad < math.radians(5.0)
    assert not _observe()._doubtful(near, Acts(_situation(facing)))
    off = _look_from(facing, [DECOY])  # far off the ray, but nothing farther along it is hidden
    assert off.outcome is ObservationOutcome.SUCCESS and off.selection is not None
    assert off.selection.angle_rad > math.radians(5.0)
    assert not _observe()._doubtful(off, Acts(_situation(facing)))


def _second_look_answer(first: GestureObservation, boxes) -> io.GestureObserved:
    """The answer after the look along the ray, turning back first when it failed."""
    observe = _observe()
    acts = Acts(_situation(ASIDE))
    turned = observe._turn_along_ray(
        first, acts, "doubtful", beyond_m=first.target.centroid_m if first.target else None
    )
    assert turned is not None
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    pose = (ASIDE[0], ASIDE[1], move.final_yaw_rad)
    step = turned.step(MotionEnded("arrived"), _situation(pose))
    step = step.activity.step(Captured(_frame(pose, boxes), None), _situation(pose))
    if step.answer is None:  # failed: back to the observation heading first
        step = step.activity.step(MotionEnded("arrived"), _situation(ASIDE))
    assert isinstance(step.answer, io.GestureObserved)
    return step.answer


def test_an_ambiguous_look_along_the_ray_nearer_it_than_the_first_choice_overrules_it():
    twin = axis_box([-0.2, -0.15, 0.1], [0.1, 0.1, 0.2], [30, 210, 30])  # on the ray, 0.25 m before the target
    first = _look_from(ASIDE, [DECOY])
    assert first.outcome is ObservationOutcome.SUCCESS
    answer = _second_look_answer(first, [TARGET, twin, DECOY])
    assert not answer.success and answer.failure_reason == "ambiguous"
