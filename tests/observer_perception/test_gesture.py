"""Pointing-gesture detection on synthetic RGB-D frames of the box gesturer."""

from __future__ import annotations

import numpy as np
import pytest

from agents.observer.perception.gesture import GestureFailure
from agents.observer.perception.pipeline import gesture_reference, observe_frame
from protocol.messages.geometry import PlanarPose
from tests.observer_perception.scenes import default_objects, gesture_frames, observer_camera, true_direction

GA_POSE = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)


def _detect(objects, target, arm, cam2world, intrinsics, params, seed=0):
    before, during = gesture_frames(objects, target, arm, cam2world, intrinsics, seed)
    rng = np.random.default_rng(seed)
    reference = gesture_reference(before, GA_POSE, params, rng)
    return observe_frame(reference, during[-1], GA_POSE, params, rng)[1]


@pytest.mark.parametrize(
    ("arm", "distance_m", "direction_deg", "target"),
    [
        ("right", 1.2, -45.0, 0),
        ("right", 1.0, -90.0, 2),
        ("right", 1.4, 180.0, 0),
        ("right", 1.2, -135.0, 0),
        ("left", 1.2, 45.0, 1),
        ("left", 0.9, 90.0, 1),
        ("left", 1.3, 0.0, 1),
    ],
)
def test_visible_arm_gives_the_ray_within_a_small_angle(arm, distance_m, direction_deg, target, intrinsics, params):
    objects = default_objects()
    target_m = objects[target].centre_m
    detection = _detect(objects, target_m, arm, observer_camera(distance_m, direction_deg), intrinsics, params)
    assert detection.seen, detection.failure
    error_deg = np.degrees(np.arccos(np.clip(detection.ray.direction @ true_direction(target_m, arm), -1, 1)))
    assert error_deg < 8.0  # from behind (180 deg) the box arm foreshortens: 4.5-7.5 deg over seeds
    assert 0.0 < detection.confidence <= 1.0
    # The ray starts at the hand, out from the body, not at the shoulder.
    assert np.linalg.norm(detection.ray.origin_m[:2]) > np.linalg.norm(detection.ray.shoulder_end_m[:2])


def test_arm_hidden_behind_the_torso_is_no_gesture_seen(intrinsics, params):
    # Seen from the gesturer's left, its right arm pointing down to its right stays inside
    # the torso's silhouette.
    target_m = np.array([0.05, -0.45, 0.0])
    detection = _detect(default_objects(), target_m, "right", observer_camera(1.1, 90.0, 0.5), intrinsics, params)
    assert not detection.seen
    assert detection.failure is GestureFailure.ARM_NOT_SEEN
    assert detection.ray is None and detection.confidence == 0.0
    # The same camera does see the near arm make the mirrored gesture.
    mirrored = _detect(
        default_objects(), target_m * [1, -1, 1], "left", observer_camera(1.1, 90.0, 0.5), intrinsics, params
    )
    assert mirrored.seen


def test_gesturer_out_of_view_is_no_gesture_seen(intrinsics, params):
    objects = default_objects()
    away = observer_camera(1.2, -45.0)
    away[:3, :3] = away[:3, :3] @ np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # turned 90 deg away
    detection = _detect(objects, objects[0].centre_m, "right", away, intrinsics, params)
    assert not detection.seen and detection.failure is GestureFailure.GA_NOT_IN_VIEW


def test_no_motion_is_no_gesture_seen(intrinsics, params):
    objects = default_objects()
    cam2world = observer_camera(1.2, -45.0)
    before, _ = gesture_frames(objects, objects[0].centre_m, "right", cam2world, intrinsics, seed=5, frames_each=3)
    rng = np.random.default_rng(0)
    reference = gesture_reference(before[:2], GA_POSE, params, rng)
    detection = observe_frame(reference, before[2], GA_POSE, params, rng)[1]
    assert not detection.seen and detection.failure is GestureFailure.ARM_NOT_SEEN


def test_detection_is_reproducible(intrinsics, params):
    objects = default_objects()
    cam2world = observer_camera(1.2, -60.0)
    a = _detect(objects, objects[0].centre_m, "right", cam2world, intrinsics, params, seed=9)
    b = _detect(objects, objects[0].centre_m, "right", cam2world, intrinsics, params, seed=9)
    assert np.array_equal(a.ray.direction, b.ray.direction) and a.confidence == b.confidence


def test_a_frame_without_depth_is_no_gesture_seen_not_an_error(intrinsics, params):
    from agents.observer.perception.frames import RgbdFrame
    from agents.observer.perception.pipeline import ObservationOutcome, observe_gesture

    blank = RgbdFrame.from_arrays(
        np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320), np.uint16), intrinsics, np.eye(4), 0
    )
    result = observe_gesture([blank], [blank], GA_POSE, params, np.random.default_rng(0))
    assert result.outcome is ObservationOutcome.NO_GESTURE_SEEN
    assert result.detection.failure is GestureFailure.GA_NOT_IN_VIEW and result.objects == ()
