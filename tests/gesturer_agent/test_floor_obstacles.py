"""Obstacles the GA has no model of, from its RGB camera (issue 14, item 4): where the floor
stops in each image column is where something stands; the floor below it was seen free; the
policy plans round what it saw and forgets it when a later look shows the floor there."""

from __future__ import annotations

import math

import numpy as np

from agents.gesturer.perception.floor_obstacles import FloorObstacleParams, FloorView, floor_obstacles
from agents.gesturer.policy_types import CaptureAndLocate, Sighting
from agents.gesturer.unknown_obstacles import SeenObstacleParams, obstacles_after_look
from agents.observer.perception.frames import PinholeIntrinsics
from agents.planning.grid import Disc
from protocol.messages import ShowRequest
from tests.gesturer_agent.harness import OBJECTS_XYZ_M, Harness
from tests.observer_perception.synthetic import axis_box, look_at, render

INTRINSICS = PinholeIntrinsics.from_hfov(320, 240, math.radians(61.0))
K = np.array([[INTRINSICS.fx_px, 0.0, INTRINSICS.cx_px], [0.0, INTRINSICS.fy_px, INTRINSICS.cy_px], [0.0, 0.0, 1.0]])
CAM2WORLD = look_at([0.0, 0.0, 0.45], [1.5, 0.0, 0.0])  # the GA's head at the origin, facing +x
WALL = axis_box([1.5, 0.0, 0.1], [0.08, 0.8, 0.2], [110, 110, 104])  # across the view, 1.46 m to its face
SMALL = axis_box([1.0, -0.55, 0.05], [0.1, 0.1, 0.1], [30, 60, 200])  # a known object, detected


def _view(boxes, known=(), rgb_floor=None, floor_lab=None) -> FloorView:
    frame = render(list(boxes), CAM2WORLD, INTRINSICS)
    rgb = frame.rgb if rgb_floor is None else rgb_floor(frame.rgb)
    return floor_obstacles(rgb, K, CAM2WORLD, list(known), FloorObstacleParams(), floor_lab)


def test_the_bottom_of_a_wall_is_found_where_it_stands():
    view = _view([WALL])
    points = view.points_xy_m
    assert len(points) > 20
    assert np.all(np.abs(points[:, 0] - 1.46) < 0.02), points[:, 0]  # the lowest pixel's ray
    assert np.all(np.abs(points[:, 1]) < 0.42)
    assert np.ptp(points[:, 1]) > 0.6  # the whole width of the wall in view


def test_a_plain_floor_shows_nothing_and_a_detected_object_is_left_out():
    assert len(_view([]).points_xy_m) == 0
    view = _view([SMALL], known=[(1.0, -0.55)])
    assert len(view.points_xy_m) == 0
    unknown = _view([SMALL])  # not detected: an unknown thing, at its near face
    assert len(unknown.points_xy_m) > 0
    assert np.all(np.hypot(unknown.points_xy_m[:, 0] - 1.0, unknown.points_xy_m[:, 1] + 0.55) < 0.1)


def test_the_floor_before_the_wall_is_seen_free_and_behind_it_is_not():
    view = _view([WALL])
    assert view.shows_free(1.0, 0.0) and view.shows_free(1.2, 0.3)
    assert not view.shows_free(1.7, 0.0)  # behind the wall
    assert not view.shows_free(1.0, 2.0)  # outside the field of view
    assert not view.shows_free(-1.0, 0.0)  # behind the camera
    assert _view([]).shows_free(1.7, 0.0)  # no wall: the same place is seen free


def test_specks_shorter_than_a_run_are_not_obstacles():
    def specks(height_px):
        def draw(rgb):
            marked = rgb.copy()
            for u in range(40, 280, 12):
                marked[150 : 150 + height_px, u : u + 4] = (20, 20, 20)  # each over one scanned column
            return marked

        return draw

    assert len(_view([], rgb_floor=specks(2)).points_xy_m) == 0
    assert len(_view([], rgb_floor=specks(3)).points_xy_m) > 10


def test_no_plain_floor_in_the_bottom_rows_gives_nothing():
    """Something nearer than the camera sees the floor, across 60 % of the bottom rows (its
    colour is then their median), or all of them (then it is not the earlier frames' floor)."""

    def covered(share):
        def draw(rgb):
            marked = rgb.copy()
            marked[-40:, : int(share * rgb.shape[1])] = (90, 60, 40)
            return marked

        return draw

    plain = _view([WALL])
    assert plain.floor_lab is not None
    for share, earlier in ((0.6, None), (0.6, plain.floor_lab), (1.0, plain.floor_lab)):
        view = _view([WALL], rgb_floor=covered(share), floor_lab=earlier)
        assert len(view.points_xy_m) == 0 and not view.shows_free(1.0, 0.0) and view.floor_lab is None
    assert len(_view([WALL], rgb_floor=covered(0.05), floor_lab=plain.floor_lab).points_xy_m) > 20


def test_a_thing_nearer_than_the_floor_in_view_gets_its_disc_on_the_nearest_floor_seen():
    near = axis_box([0.45, 0.0, 0.2], [0.04, 0.04, 0.4], [90, 60, 40])  # a pole under the view, a few columns
    view = _view([near])
    assert len(view.points_xy_m) > 0 and view.under_view.all()
    obstacles, *_ = obstacles_after_look((), view, lambda x, y: True, (), SeenObstacleParams())
    nearest_floor_m = float(np.min(np.hypot(*view.points_xy_m.T)))
    assert all(math.hypot(d.x_m, d.y_m) <= nearest_floor_m + 0.01 for d in obstacles)  # not pushed behind


def test_seen_obstacles_are_added_spaced_kept_behind_and_dropped_where_shown_free():
    view = _view([WALL])
    params = SeenObstacleParams()
    stale = Disc(1.0, 0.2, 0.08)  # where the floor is now seen free
    hidden = Disc(2.2, 0.0, 0.08)  # behind the wall: not shown
    obstacles, added, dropped = obstacles_after_look((stale, hidden), view, lambda x, y: True, (), params)
    assert stale not in obstacles and hidden in obstacles and dropped == 1
    fresh = [d for d in obstacles if d != hidden]
    assert added == len(fresh) >= 6
    assert all(abs(d.x_m - 1.51) < 0.07 for d in fresh)  # behind the face, by depth_m
    assert min(math.dist((a.x_m, a.y_m), (b.x_m, b.y_m)) for a in fresh for b in fresh if a != b) >= params.spacing_m
    off_map, *_ = obstacles_after_look((), view, lambda x, y: y > 0.0, (), params)
    assert off_map and all(d.y_m > -0.05 for d in off_map)
    robot = Disc(1.5, 0.0, 0.6)
    beside, *_ = obstacles_after_look((), view, lambda x, y: True, (robot,), params)
    assert all(math.dist((d.x_m, d.y_m), (1.5, 0.0)) > 0.55 for d in beside)
    few, *_ = obstacles_after_look((hidden,), view, lambda x, y: True, (), SeenObstacleParams(max_discs=3))
    assert len(few) == 3 and hidden not in few  # the newest kept


def test_the_policy_plans_round_what_its_camera_saw():
    h = Harness(locate=lambda intent, n: Sighting(OBJECTS_XYZ_M, 0))
    views: list[CaptureAndLocate] = []

    def floor_of(intent: CaptureAndLocate) -> FloorView:
        views.append(intent)
        return _view([WALL])

    h.floor_of = floor_of
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert views and h.plan_calls
    obstacles = h.plan_calls[0].obstacles
    assert len(obstacles) >= 6 and all(abs(d.x_m - 1.51) < 0.07 for d in obstacles)
    assert h.state.seen_obstacles == obstacles
