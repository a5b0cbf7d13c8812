"""View geometry (issue 15, item 3): the camera's band of view from its RobotDescription, and
a target inside the near blind zone seen after backing off. The look along the ray is stepped
by hand on frames ray-cast from the observer's real camera mount (tests/observer_perception's
renderer), so perception decides whether the target is seen."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Capture, Captured, MotionEnded, Move, Resources, Situation
from agents.observer.activities.drive import DriveFailed
from agents.observer.activities.observe import Observe
from agents.observer.obstacles import ObstacleMemory
from agents.observer.perception.frames import PinholeIntrinsics
from agents.observer.perception.gesture import GestureDetection, PointingRay
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.pipeline import GestureObservation, ObservationOutcome, perceive
from agents.observer.view import ViewGeometry, view_problem, viewing_move
from agents.planning.grid import Disc
from protocol.kinematics import base_to_world, frame_matrix
from protocol.messages.geometry import PlanarPose
from tests.described import observer_description, observer_drive
from tests.observer_perception.synthetic import axis_box, render

DESCRIPTION = observer_description()
DRIVE = observer_drive()
RESOURCES = Resources(PerceptionParams(), detection_model=None, fov_table=None, drive=DRIVE)
INTRINSICS = PinholeIntrinsics.from_hfov(
    DESCRIPTION.camera.width_px, DESCRIPTION.camera.height_px, DESCRIPTION.camera.hfov_rad
)
TARGET = axis_box([0.0, 0.0, 0.05], [0.1, 0.1, 0.1], [210, 30, 30])
GA = PlanarPose(x_m=-1.1, y_m=-0.9, yaw_rad=0.7)
HAND_M = np.array([-0.9, -0.7, 0.45])


def _frame(pose):
    cam2world = base_to_world(*pose) @ frame_matrix(DESCRIPTION.camera.mount)
    return render([TARGET], cam2world, INTRINSICS, np.random.default_rng(1))


def _seen_near(pose, xy, radius_m=0.12) -> bool:
    objects = perceive(_frame(pose), GA, PerceptionParams(), np.random.default_rng(0)).objects
    return any(math.dist(o.centroid_m[:2], xy) < radius_m for o in objects)


def _situation(me) -> Situation:
    return Situation(
        now_ns=1_000_000_000,
        agent_id="observer",
        tracked_ids=("observer", "gesturer"),
        poses={"observer": PlanarPose(x_m=me[0], y_m=me[1], yaw_rad=me[2]), "gesturer": GA},
        obstacles=ObstacleMemory(),
        resources=RESOURCES,
        linear_speed_m_s=0.5,
        angular_speed_rad_s=1.0,
        rng=lambda purpose: np.random.default_rng(0),
        models_of=lambda symbol: [],
        wall_s=lambda: 0.0,
    )


def _first_look(towards_xy) -> GestureObservation:
    """A first look that saw the arm pointing at ``towards_xy`` on the floor and no candidate."""
    direction = np.array([towards_xy[0], towards_xy[1], 0.0]) - HAND_M
    direction /= np.linalg.norm(direction)
    ray = PointingRay(HAND_M, direction, HAND_M - 0.4 * direction)
    detection = GestureDetection(True, ray, 0.8, None, np.zeros((0, 3)), 0.5, 1.0, 0)
    return GestureObservation(ObservationOutcome.TARGET_NOT_IN_VIEW, detection, None, (), None, None, 1, 1)


def _observe() -> Observe:
    intent = io.ObserveGesture(1, "gesturer", "car", "right", 1, 1, 2.0)
    return Observe(1, intent)


def test_the_view_band_comes_from_the_camera_description():
    view = ViewGeometry.of(DESCRIPTION.camera)
    near_floor, far_floor = view.band_from_base_m(0.0)
    # 0.58 m high, 15 deg down, 57 x 44 deg: no floor within 0.77 m of the camera (docs/observer.md)
    assert near_floor == pytest.approx(0.22 + 0.58 / math.tan(math.radians(15.0) + view.half_vfov_rad), abs=1e-6)
    assert 0.95 < near_floor < 1.02 and far_floor > 4.0
    assert view.band_from_base_m(0.3)[0] < view.band_from_base_m(0.05)[0] < near_floor  # taller: seen closer
    assert DRIVE.blind_radius_m == pytest.approx(view.band_from_base_m(0.05)[0])
    assert view_problem(view, (0.6, 0.0, math.pi), (0.0, 0.0, 0.05)) == "too_close"
    assert view_problem(view, (1.5, 0.0, math.pi), (0.0, 0.0, 0.05)) is None
    assert view_problem(view, (1.5, 0.0, math.pi / 2), (0.0, 0.0, 0.05)) == "outside_fov"
    assert view_problem(view, (6.0, 0.0, math.pi), (0.0, 0.0, 0.05)) == "too_far"
    move = viewing_move(view, (0.6, 0.0, 2.0), (0.0, 0.0, 0.05))
    assert move.yaw_rad == pytest.approx(math.pi) and move.back_m > 0.3 and move.forward_m == 0.0
    assert view_problem(view, (*move.goal_xy((0.6, 0.0, 2.0)), move.yaw_rad), (0.0, 0.0, 0.05)) is None


def test_a_target_in_the_near_blind_zone_is_seen_after_backing_off():
    me = (0.6, 0.1, math.pi - 0.3)
    assert not _seen_near(me, (0.0, 0.0))  # 0.6 m ahead: below the image
    observe = _observe()
    acts = Acts(_situation(me))
    turned = observe._turn_along_ray(_first_look((0.0, 0.0)), acts)
    assert turned is not None
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    assert isinstance(move, Move) and move.reverse and len(move.waypoints_xy_m) == 1
    behind, yaw = move.waypoints_xy_m[0], move.final_yaw_rad
    assert math.dist(behind, (0.0, 0.0)) > math.dist(me[:2], (0.0, 0.0)) + 0.25
    back_pose = (*behind, yaw)

    step = turned.step(MotionEnded("arrived"), _situation(back_pose))
    assert step.requests == (Capture(),)
    step = step.activity.step(Captured(_frame(back_pose), None), _situation(back_pose))
    answer = step.answer
    assert isinstance(answer, io.GestureObserved) and answer.success, answer
    assert math.dist(answer.object_xy_m, (0.0, 0.0)) < 0.1


def test_a_failed_look_after_backing_off_drives_back_to_the_observation_pose():
    me = (0.6, 0.1, math.pi - 0.3)
    observe = _observe()
    acts = Acts(_situation(me))
    turned = observe._turn_along_ray(_first_look((0.1, 0.9)), acts)  # the ray meets empty floor
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    back_pose = (*move.waypoints_xy_m[0], move.final_yaw_rad)
    step = turned.step(MotionEnded("arrived"), _situation(back_pose))
    step = step.activity.step(Captured(_frame(back_pose), None), _situation(back_pose))
    assert step.answer is None  # not yet: first back to where the plan put it
    (move,) = [r for r in step.requests if isinstance(r, Move)]
    assert move.waypoints_xy_m == (me[:2],) and move.final_yaw_rad == pytest.approx(me[2]) and not move.reverse
    done = step.activity.step(MotionEnded("arrived"), _situation(me))
    assert isinstance(done.answer, io.GestureObserved) and not done.answer.success


def _situation_with(me, known) -> Situation:
    return replace(_situation(me), obstacles=ObstacleMemory(known=tuple(known)))


def _run_until_answer(activity, me, known, max_steps=12):
    """Step the activity as the world would: each Move ends where it leads, each Capture is a
    frame rendered from the pose reached. Returns the answer and the poses moved through."""
    acts = Acts(_situation_with(me, known))
    poses = [me]
    step = activity._turn_along_ray(_first_look((0.0, 0.0)), acts)
    requests, state = acts.requests, step
    for _ in range(max_steps):
        assert state is not None
        move = next((r for r in requests if isinstance(r, Move)), None)
        if move is not None:
            xy = move.waypoints_xy_m[-1] if move.waypoints_xy_m else poses[-1][:2]
            yaw = poses[-1][2] if move.final_yaw_rad is None else move.final_yaw_rad
            poses.append((*xy, yaw))
            result = state.step(MotionEnded("arrived"), _situation_with(poses[-1], known))
        else:
            assert Capture() in requests
            result = state.step(Captured(_frame(poses[-1]), None), _situation_with(poses[-1], known))
        if result.answer is not None:
            return result.answer, poses
        requests, state = result.requests, result.activity
    raise AssertionError("no answer")


def test_backing_off_that_a_wall_stops_short_becomes_a_drive_to_a_pose_that_sees_the_target():
    # multi-task seed 4: a wall 0.75 m behind the base left 0.05-0.15 m to back off, and the
    # floor point stayed in the near blind zone round after round
    me = (0.6, 0.1, math.pi - 0.3)
    wall_behind = Disc(1.35, 0.1, 0.1)  # 0.75 m behind the base centre
    answer, poses = _run_until_answer(_observe(), me, [wall_behind])
    assert isinstance(answer, io.GestureObserved) and answer.success, answer
    assert math.dist(answer.object_xy_m, (0.0, 0.0)) < 0.1
    for pose in poses:  # never into the wall nor onto the target
        assert math.dist(pose[:2], (wall_behind.x_m, wall_behind.y_m)) > DRIVE.footprint_radius_m + 0.1
        assert math.dist(pose[:2], (0.0, 0.0)) > DRIVE.footprint_radius_m
    assert view_problem(DRIVE.view, poses[-1], (0.0, 0.0, 0.05)) is None


def test_a_failed_look_after_the_drive_retraces_it_to_the_observation_pose():
    me = (0.6, 0.1, math.pi - 0.3)
    wall_behind = Disc(1.35, 0.1, 0.1)
    acts = Acts(_situation_with(me, [wall_behind]))
    state = _observe()._turn_along_ray(_first_look((0.0, 0.0)), acts)
    assert state is not None and state.drive is not None  # driving, not backing
    away = Acts(_situation_with((0.3, 0.6, 1.0), [wall_behind]))
    ended = state._driven_state(DriveFailed("blocked"), away)
    assert ended.answer is not None and not ended.answer.success
    (move,) = [r for r in away.requests if isinstance(r, Move)]
    assert move.waypoints_xy_m[-1] == me[:2] and move.final_yaw_rad == pytest.approx(me[2])
    done = ended.step(MotionEnded("arrived"), _situation(me))
    assert done.answer == ended.answer


def _ray_through(hand_m, floor_xy) -> GestureObservation:
    """A first look that saw the arm at ``hand_m`` pointing at ``floor_xy`` and no candidate."""
    hand = np.asarray(hand_m, dtype=np.float64)
    direction = np.array([floor_xy[0], floor_xy[1], 0.0]) - hand
    direction /= np.linalg.norm(direction)
    ray = PointingRay(hand, direction, hand - 0.4 * direction)
    detection = GestureDetection(True, ray, 0.8, None, np.zeros((0, 3)), 0.5, 1.0, 0)
    return GestureObservation(ObservationOutcome.TARGET_NOT_IN_VIEW, detection, None, (), None, None, 1, 1)


# the ray's low stretch passes 0.42 m from the base centre, over floor nobody saw; its floor point
# lies 90 deg to the left: turning in place there sweeps the base's corners over that stretch,
# where the pointed-at object may stand below the image (demo-like seed 2's second task)
NEAR_HAND_M = (0.9, -0.5, 0.45)
NEAR_FLOOR_XY = (0.0, 0.7)


def _line_distance_m(xy, a, b) -> float:
    (ax, ay), (bx, by) = a, b
    return abs((bx - ax) * (ay - xy[1]) - (ax - xy[0]) * (by - ay)) / math.dist(a, b)


def test_the_look_still_turns_in_place_when_it_cannot_back_away_from_the_rays_low_stretch():
    behind = Disc(-0.5, 0.0, 0.15)  # 0.06 m behind the base's rear edge
    situation = replace(_situation((0.0, 0.0, 0.0)), obstacles=ObstacleMemory(known=(behind,)))
    acts = Acts(situation)
    turned = _observe()._turn_along_ray(_ray_through(NEAR_HAND_M, NEAR_FLOOR_XY), acts)
    assert turned is not None  # a look that may touch beats no look (multi-task seed 9)
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    # turned where it stands: whatever it backs off then goes along the new heading, not the old
    yaw = move.final_yaw_rad
    assert yaw is not None and abs(math.remainder(yaw, math.tau)) > math.radians(45.0)
    assert all(abs(-x * math.sin(yaw) + y * math.cos(yaw)) < 0.06 for x, y in move.waypoints_xy_m)


def test_the_look_backs_straight_before_turning_near_the_rays_low_stretch():
    situation = _situation((0.0, 0.0, 0.0))
    acts = Acts(situation)
    turned = _observe()._turn_along_ray(_ray_through(NEAR_HAND_M, NEAR_FLOOR_XY), acts)
    assert turned is not None
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    assert move.reverse
    first = move.waypoints_xy_m[0]
    assert first[0] < -0.05 and first[1] == pytest.approx(0.0, abs=1e-9)  # straight back, not yet turned
    low_start = (0.6, -0.1)  # where the ray comes down to 0.3 m
    assert _line_distance_m(first, low_start, NEAR_FLOOR_XY) >= DRIVE.footprint_radius_m + 0.1
    # the way back to the observation pose passes the same straight stretch
    back = turned._turn_back(io.GestureObserved(1, False, "target_not_in_view"), Acts(situation))
    (way,) = [r for r in back.requests if isinstance(r, Move)]
    assert way.waypoints_xy_m[-1] == (0.0, 0.0)
