"""The look along the ray shows the ray's target stretch, not only its floor point (issue 15,
item 3: target_not_in_view). A shallow measured ray meets the floor 0.5 m beyond what it
points at; from the observation pose that floor point is in view after a turn, the object is
not (below the image). Stepped by hand on frames ray-cast from the observer's camera mount, so
perception decides whether the target is seen (multi-task seeds 1 and 5)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Capture, Captured, MotionEnded, Move
from agents.observer.activities.observe import Observe, target_stretch_xyz_m
from agents.observer.perception.gesture import GestureDetection, PointingRay
from agents.observer.perception.pipeline import GestureObservation, ObservationOutcome, ray_floor_point
from agents.observer.view import stretch_viewing_move, view_problem, viewing_move
from protocol.messages.geometry import PlanarPose
from tests.observer_node.test_view_backoff import DRIVE, _frame, _situation

GA = PlanarPose(x_m=0.0, y_m=-2.0, yaw_rad=math.pi / 2)
HAND_M = np.array([0.0, -1.8, 0.45])
AIM_M = np.array([0.0, 0.0, 0.10])  # through the target's upper half: its floor point is 0.5 m beyond
ME = (0.75, -0.25, math.atan2(-1.75, -0.75))  # facing the gesturer, the target 0.79 m away


def _shallow_look() -> GestureObservation:
    direction = AIM_M - HAND_M
    direction /= np.linalg.norm(direction)
    ray = PointingRay(HAND_M, direction, HAND_M - 0.4 * direction)
    detection = GestureDetection(True, ray, 0.8, None, np.zeros((0, 3)), 0.5, 1.0, 0)
    return GestureObservation(ObservationOutcome.TARGET_NOT_IN_VIEW, detection, None, (), None, None, 1, 1)


def _here(pose):
    return replace(_situation(pose), poses={**_situation(pose).poses, "gesturer": GA})


def _answer(me):
    acts = Acts(_here(me))
    state = Observe(1, io.ObserveGesture(1, "gesturer", "car", "right", 1, 1, 2.0))._turn_along_ray(
        _shallow_look(), acts
    )
    assert state is not None
    poses, requests = [me], acts.requests
    for _ in range(8):
        move = next((r for r in requests if isinstance(r, Move)), None)
        if move is not None:
            xy = move.waypoints_xy_m[-1] if move.waypoints_xy_m else poses[-1][:2]
            poses.append((*xy, poses[-1][2] if move.final_yaw_rad is None else move.final_yaw_rad))
            step = state.step(MotionEnded("arrived"), _here(poses[-1]))
        else:
            assert Capture() in requests
            step = state.step(Captured(_frame(poses[-1]), None), _here(poses[-1]))
        if step.answer is not None:
            return step.answer, poses
        state, requests = step.activity, step.requests
    raise AssertionError("no answer")


def test_the_floor_point_alone_is_in_view_while_the_target_is_below_the_image():
    ray = _shallow_look().detection.ray
    assert ray is not None
    floor = ray_floor_point(ray)
    assert floor is not None and 0.4 < math.dist(floor[:2], (0.0, 0.0)) < 0.6
    point = viewing_move(DRIVE.view, ME, (float(floor[0]), float(floor[1]), 0.05))
    facing = (ME[0], ME[1], point.yaw_rad)
    assert point.back_m == 0.0 and view_problem(DRIVE.view, facing, (float(floor[0]), float(floor[1]), 0.05)) is None
    assert view_problem(DRIVE.view, facing, (0.0, 0.0, 0.05)) is not None  # the old look's blind spot


def test_the_stretch_move_puts_every_point_of_it_in_view():
    ray = _shallow_look().detection.ray
    assert ray is not None
    floor = ray_floor_point(ray)
    assert floor is not None
    stretch = target_stretch_xyz_m(ray, floor)
    assert stretch[0][1] < -0.1 and len(stretch) > 5  # from where the ray is at 0.15 m, not the floor point only
    move = stretch_viewing_move(DRIVE.view, ME, stretch)
    end = (*move.goal_xy(ME), move.yaw_rad)
    assert move.back_m > 0.1
    assert all(view_problem(DRIVE.view, end, p) is None for p in stretch)


def test_a_target_short_of_the_floor_point_is_seen_by_the_look_along_the_ray():
    answer, poses = _answer(ME)
    assert isinstance(answer, io.GestureObserved) and answer.success, answer
    assert answer.object_xy_m is not None and math.dist(answer.object_xy_m, (0.0, 0.0)) < 0.1
    assert all(math.dist(p[:2], (0.0, 0.0)) > DRIVE.footprint_radius_m for p in poses)
