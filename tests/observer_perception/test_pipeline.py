"""The whole observation on synthetic frames: gesture, pointed object, its colour model."""

from __future__ import annotations

import numpy as np
import pytest

from agents.observer.perception.object_model import ObjectModel, histogram_distance, rg_histogram
from agents.observer.perception.pipeline import ObservationOutcome, match_objects, observe_gesture
from protocol.messages.geometry import PlanarPose
from tests.observer_perception.scenes import BLUE, GREEN, RED, YELLOW, default_objects, gesture_frames, observer_camera
from tests.observer_perception.synthetic import axis_box, look_at

GA_POSE = PlanarPose(x_m=0.02, y_m=-0.01, yaw_rad=0.03)  # as the positioning system reports it: a little off


def _observe(objects, target_m, arm, cam2world, intrinsics, params, seed=0):
    before, during = gesture_frames(objects, target_m, arm, cam2world, intrinsics, seed)
    return observe_gesture(before, during, GA_POSE, params, np.random.default_rng(seed))


def test_pointed_object_is_selected_and_modelled(intrinsics, params):
    objects = default_objects()
    result = _observe(objects, objects[0].centre_m, "right", observer_camera(1.2, -60.0), intrinsics, params)
    assert result.outcome is ObservationOutcome.SUCCESS
    assert np.linalg.norm(result.target.centroid_m[:2] - objects[0].centre_m[:2]) < 0.06
    assert result.selection.probability >= params.selection.min_probability
    assert result.histogram.shape == (params.object_model.bins,) * 2
    assert np.isclose(result.histogram.sum(), 1.0)
    assert result.frames_seen == result.frames_total == 2
    red = rg_histogram(np.tile(np.array(RED) / 255.0, (10, 1)), params.object_model.bins)
    assert histogram_distance(result.histogram, red) < params.object_model.theta


@pytest.mark.parametrize("camera_m", [(1.6, -1.2, 1.0), (-0.6, -1.5, 1.0)])
@pytest.mark.parametrize("seed", [0, 1])
def test_two_objects_on_nearly_the_same_ray_are_ambiguous(seed, camera_m, intrinsics, params):
    # Two small boxes side by side 1.2 m out, the arm aimed between them: each is ~2.5 deg
    # off the ray, closer together than the pointing accuracy (kappa = 65) resolves, as long
    # as the seen ray errs less than ~4.3 deg across them (then one box is P > 0.6, rightly).
    # Seen from straight to the gesturer's right, (0.2, -1.6, 1.1), the box arm's ray errs
    # 4-6 deg across them and resolves one; these views are from its front and back right.
    heading = -0.5
    along = np.array([np.cos(heading), np.sin(heading)])
    across = np.array([-np.sin(heading), np.cos(heading)])
    aim = np.array([0.0, -0.15]) + 1.2 * along
    objects = [
        axis_box(np.r_[aim + 0.05 * across, 0.03], [0.05, 0.05, 0.06], RED),
        axis_box(np.r_[aim - 0.05 * across, 0.03], [0.05, 0.05, 0.06], BLUE),
        axis_box([0.6, 0.3, 0.04], [0.08, 0.08, 0.08], GREEN),
    ]
    cam2world = look_at(list(camera_m), [0.8, -0.4, 0.1])
    result = _observe(objects, np.r_[aim, 0.03], "right", cam2world, intrinsics, params, seed)
    assert result.outcome is ObservationOutcome.AMBIGUOUS, result.outcome
    assert result.target is None and result.histogram is None
    assert result.selection.runner_up_probability > 0.3
    # Either box alone on that ray would be picked.
    alone = _observe(objects[::2], objects[0].centre_m, "right", cam2world, intrinsics, params, seed)
    assert alone.outcome is ObservationOutcome.SUCCESS


def test_an_object_set_aside_is_passed_over_and_its_neighbour_on_the_ray_taken(intrinsics, params):
    """Multi-task seed 86: the duck the observer had put down in the task shared the ray with
    the block (P 0.61 for the duck). Two boxes as above, but 0.26 m apart (an object put down
    keeps 0.24 m free), the arm aimed between them; one of them set aside."""
    heading = -0.5
    along = np.array([np.cos(heading), np.sin(heading)])
    across = np.array([-np.sin(heading), np.cos(heading)])
    aim = np.array([0.0, -0.15]) + 1.2 * along
    red, blue = aim + 0.13 * across, aim - 0.13 * across
    objects = [
        axis_box(np.r_[red, 0.03], [0.05, 0.05, 0.06], RED),
        axis_box(np.r_[blue, 0.03], [0.05, 0.05, 0.06], BLUE),
        axis_box([0.6, 0.3, 0.04], [0.08, 0.08, 0.08], GREEN),
    ]
    cam2world = look_at([1.6, -1.2, 1.0], [0.8, -0.4, 0.1])
    before, during = gesture_frames(objects, np.r_[aim, 0.03], "right", cam2world, intrinsics, 0)
    both = observe_gesture(before, during, GA_POSE, params, np.random.default_rng(0))
    assert both.outcome is ObservationOutcome.AMBIGUOUS
    aside = ((float(blue[0]) + 0.03, float(blue[1]) - 0.02),)  # where it was put down, not its exact centre
    result = observe_gesture(before, during, GA_POSE, params, np.random.default_rng(0), aside)
    assert result.outcome is ObservationOutcome.SUCCESS
    assert np.linalg.norm(result.target.centroid_m[:2] - red) < 0.05
    assert len(result.objects) == len(both.objects)  # still a candidate seen, only not selectable
    assert result.selection.probabilities[result.selection.runner_up_index or 0] < 0.05
    model = ObjectModel("red", result.histogram)
    assert match_objects(result.objects, [model], params).found
    assert not match_objects(result.objects, [model], params, (tuple(map(float, red)),)).found


def test_pointing_where_no_object_is_seen_is_target_not_in_view(intrinsics, params):
    objects = default_objects()
    result = _observe(objects, np.array([0.0, 1.6, 0.0]), "left", observer_camera(1.2, -30.0), intrinsics, params)
    assert result.outcome is ObservationOutcome.TARGET_NOT_IN_VIEW, result.outcome
    assert result.detection.seen


def test_stored_model_finds_its_object_among_others(intrinsics, params):
    objects = default_objects()
    first = _observe(objects, objects[0].centre_m, "right", observer_camera(1.2, -60.0), intrinsics, params)
    second = _observe(objects, objects[1].centre_m, "left", observer_camera(1.3, 40.0), intrinsics, params, seed=3)
    model = ObjectModel("car", first.histogram)
    search = match_objects(second.objects, [model], params)
    assert search.found
    assert np.linalg.norm(search.target.centroid_m[:2] - objects[0].centre_m[:2]) < 0.08
    other = ObjectModel("ball", rg_histogram(np.tile(np.array(YELLOW) / 255.0, (5, 1)), params.object_model.bins))
    assert not match_objects(second.objects, [other], params).found


def test_a_target_outside_the_first_view_is_found_by_a_second_look_along_the_ray(intrinsics, params):
    """The arm is seen but the pointed box lies outside the frame; after turning towards
    where the ray meets the floor, the same ray selects it among the new frame's candidates."""
    from agents.observer.perception.pipeline import look_along_ray, ray_floor_point
    from tests.observer_perception.synthetic import render

    objects = default_objects()
    far = axis_box([1.2, -1.3, 0.05], [0.1, 0.1, 0.1], YELLOW)  # off to the side of the first view
    first_view = observer_camera(1.2, -60.0)
    first = _observe(objects + [far], far.centre_m, "right", first_view, intrinsics, params)
    assert first.outcome is ObservationOutcome.TARGET_NOT_IN_VIEW
    floor = ray_floor_point(first.detection.ray)
    assert floor is not None and np.linalg.norm(floor[:2] - far.centre_m[:2]) < 0.4
    eye = first_view[:3, 3]
    second_view = look_at(eye, [floor[0], floor[1], 0.0])
    frame = render(objects + [far], second_view, intrinsics, np.random.default_rng(3))
    second = look_along_ray(first, frame, GA_POSE, params, np.random.default_rng(3))
    assert second.outcome is ObservationOutcome.SUCCESS
    assert np.linalg.norm(second.target.centroid_m[:2] - far.centre_m[:2]) < 0.06


def test_ray_floor_point_is_none_for_a_level_or_rising_ray():
    from agents.observer.perception.gesture import PointingRay
    from agents.observer.perception.pipeline import ray_floor_point

    def ray(direction):
        direction = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        return PointingRay(np.array([0.0, 0.0, 0.4]), direction, np.array([-0.2, 0.0, 0.5]))

    assert np.allclose(ray_floor_point(ray([0.8, 0.0, -0.6])), [0.4 / 0.6 * 0.8, 0.0, 0.0])
    assert ray_floor_point(ray([1.0, 0.0, 0.0])) is None  # level
    assert ray_floor_point(ray([1.0, 0.0, 0.2])) is None  # rising
    assert ray_floor_point(ray([1.0, 0.0, -0.05])) is None  # meets the floor 8 m away
