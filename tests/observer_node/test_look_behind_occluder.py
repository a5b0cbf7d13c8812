"""A target hidden behind a box from where the observer watched (issue 15: wrong objects when
the target was never a candidate). The look along the ray took another object 12 deg off the
ray (occluders seed 6); now the stretch of the ray no frame showed (perception.visibility)
sends it on a planned drive to a pose that shows that stretch, and the object found there,
on the ray, is the one anchored. Stepped by hand on frames ray-cast from the observer's camera
mount, so perception decides what is seen."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Captured, MotionEnded, Move, Situation
from agents.observer.activities.observe import (
    BEYOND_FLOOR_MAX_M,
    TRACK_STEP_M,
    Observe,
    Wait,
    beyond_floor_xyz_m,
    target_stretch_xyz_m,
)
from agents.observer.obstacles import ObstacleMemory
from agents.observer.perception.gesture import GestureDetection, PointingRay
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.pipeline import GestureObservation, ObservationOutcome, perceive, ray_floor_point
from agents.observer.perception.visibility import points_shown
from agents.planning.grid import Disc
from protocol.kinematics import base_to_world, frame_matrix
from protocol.messages.geometry import PlanarPose
from tests.observer_node.test_view_backoff import DESCRIPTION, DRIVE, INTRINSICS, _situation
from tests.observer_perception.synthetic import axis_box, render

GA = PlanarPose(x_m=0.0, y_m=-2.0, yaw_rad=math.pi / 2)
HAND_M = np.array([0.0, -1.8, 0.45])
TARGET = axis_box([0.0, 0.0, 0.05], [0.1, 0.1, 0.1], [210, 30, 30])
BOX = axis_box([0.35, 0.0, 0.15], [0.3, 0.3, 0.3], [90, 90, 96])  # between the watcher and the target
DISTRACTOR = axis_box([0.35, -0.55, 0.05], [0.1, 0.1, 0.1], [230, 200, 30])  # in view, off the ray
ME = (1.5, 0.0, math.pi)  # the target straight ahead, behind the box
KNOWN = (Disc(0.35, 0.0, 0.22),)  # the box, as the obstacle memory holds it


def _frame(pose, boxes=(TARGET, BOX, DISTRACTOR)):
    cam2world = base_to_world(*pose) @ frame_matrix(DESCRIPTION.camera.mount)
    return render(list(boxes), cam2world, INTRINSICS, np.random.default_rng(1))


def _here(pose) -> Situation:
    base = _situation(pose)
    return replace(base, poses={**base.poses, "gesturer": GA}, obstacles=ObstacleMemory(known=KNOWN))


def _first_look() -> GestureObservation:
    """The arm seen pointing at the target's centre, no candidate in the first view."""
    direction = TARGET.centre_m - HAND_M
    direction /= np.linalg.norm(direction)
    ray = PointingRay(HAND_M, direction, HAND_M - 0.4 * direction)
    detection = GestureDetection(True, ray, 0.8, None, np.zeros((0, 3)), 0.5, 1.0, 0)
    return GestureObservation(ObservationOutcome.TARGET_NOT_IN_VIEW, detection, None, (), None, None, 1, 1)


def _second_look_state() -> Observe:
    first = _first_look()
    ray = first.detection.ray
    assert ray is not None
    floor = ray_floor_point(ray)
    assert floor is not None
    return Observe(
        1,
        io.ObserveGesture(1, "gesturer", "car", "right", 1, 1, 2.0),
        wait=Wait.RAY_FRAME,
        first=first,
        heading_rad=ME[2],
        hidden_xyz_m=tuple(target_stretch_xyz_m(ray, floor)),
    )


def _run(state: Observe, boxes=(TARGET, BOX, DISTRACTOR)):
    """From the second look's frame at ME: each Move ends where it leads, each Capture is a
    frame rendered there. Returns the answer and the poses moved through."""
    poses = [ME]
    step = state.step(Captured(_frame(ME, boxes), None), _here(ME))
    for _ in range(12):
        if step.answer is not None:
            return step.answer, poses
        assert step.activity is not None
        move = next((r for r in step.requests if isinstance(r, Move)), None)
        if move is not None:
            xy = move.waypoints_xy_m[-1] if move.waypoints_xy_m else poses[-1][:2]
            poses.append((*xy, poses[-1][2] if move.final_yaw_rad is None else move.final_yaw_rad))
            step = step.activity.step(MotionEnded("arrived"), _here(poses[-1]))
        else:
            step = step.activity.step(Captured(_frame(poses[-1], boxes), None), _here(poses[-1]))
    raise AssertionError("no answer")


def test_from_where_it_watched_the_box_hides_the_target_and_its_stretch_of_the_ray():
    frame = _frame(ME)
    objects = perceive(frame, GA, PerceptionParams(), np.random.default_rng(0)).objects
    assert not any(math.dist(o.centroid_m[:2], (0.0, 0.0)) < 0.1 for o in objects)
    assert any(math.dist(o.centroid_m[:2], (0.35, -0.55)) < 0.1 for o in objects)  # the other one is in view
    stretch = _second_look_state().hidden_xyz_m
    shown = points_shown(frame, stretch, PerceptionParams().min_range_m, PerceptionParams().max_range_m)
    near_target = [s for s, p in zip(shown, stretch) if math.dist(p[:2], (0.0, 0.0)) < 0.1]
    assert near_target and not any(near_target)


def test_the_hidden_stretch_is_looked_at_from_elsewhere_and_the_target_anchored():
    answer, poses = _run(_second_look_state())
    assert isinstance(answer, io.GestureObserved) and answer.success, answer
    assert math.dist(answer.object_xy_m, (0.0, 0.0)) < 0.1
    assert len(poses) > 1 and math.dist(poses[-1][:2], ME[:2]) > 0.3
    for pose in poses:  # never onto the box nor the target
        assert math.dist(pose[:2], (0.35, 0.0)) > DRIVE.footprint_radius_m + 0.15
        assert math.dist(pose[:2], (0.0, 0.0)) > DRIVE.footprint_radius_m


def test_without_the_box_the_second_look_anchors_at_once():
    answer, poses = _run(_second_look_state(), boxes=(TARGET, DISTRACTOR))
    assert isinstance(answer, io.GestureObserved) and answer.success
    assert math.dist(answer.object_xy_m, (0.0, 0.0)) < 0.1 and poses == [ME]


def test_the_stretch_past_the_floor_point_covers_a_ray_measured_too_steep():
    """far-facing-away seed 2: the measured ray 5.6 deg steeper than the arm's; the car stood
    0.43 m past where it met the floor. One vMF deviation shallower reaches the car, and the
    track stays on the ray's heading and within BEYOND_FLOOR_MAX_M."""
    hand = np.array([0.95, 0.27, 0.41])
    car = np.array([-0.70, -0.28, 0.045])
    true_direction = (car - hand) / np.linalg.norm(car - hand)
    level = np.hypot(*true_direction[:2])
    depression = math.atan2(-true_direction[2], level) + math.radians(5.6)
    measured = np.array([*(true_direction[:2] / level * math.cos(depression)), -math.sin(depression)])
    ray = PointingRay(hand, measured, hand - 0.4 * measured)
    floor = ray_floor_point(ray)
    assert floor is not None and math.dist(floor[:2], car[:2]) > 0.35
    beyond = beyond_floor_xyz_m(ray, floor, 1.0 / math.sqrt(65.0))
    assert min(math.dist(p[:2], car[:2]) for p in beyond) < TRACK_STEP_M
    reach = math.dist(hand[:2], floor[:2])
    assert all(reach < math.dist(hand[:2], p[:2]) <= reach + BEYOND_FLOOR_MAX_M + 1e-9 for p in beyond)
    level_ray = PointingRay(hand, np.array([1.0, 0.0, -0.01]) / math.hypot(1.0, 0.01), hand)
    level_floor = hand + (hand[2] / 0.01) * np.array([1.0, 0.0, -0.01])
    assert len(beyond_floor_xyz_m(level_ray, level_floor, 0.12)) <= BEYOND_FLOOR_MAX_M / TRACK_STEP_M + 1


def test_a_stretch_point_whose_floor_is_below_the_image_stays_hidden():
    """0.95 m ahead: a point 0.05 m up is in the image, the floor under it is not, and an
    object standing there would not be segmented (its foot cut off): the point is not shown."""
    me = (0.95, 0.0, math.pi)
    point = (0.0, 0.0, 0.05)
    frame = _frame(me, boxes=())
    params = PerceptionParams()
    assert points_shown(frame, [point], params.min_range_m, params.max_range_m).all()
    hidden = Observe._still_hidden([point], frame, Acts(_here(me)))
    assert hidden == (point,)
    farther = (1.2, 0.0, math.pi)
    assert Observe._still_hidden([point], _frame(farther, boxes=()), Acts(_here(farther))) == ()
