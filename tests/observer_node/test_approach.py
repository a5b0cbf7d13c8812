"""The observer's driving geometry (agents/observer/approach.py): pure, no bus."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.observer.approach import (
    Approach,
    blind_zones,
    box_clear,
    cluster_disc,
    leavable_occupancy,
    observation_yaw,
    occupancy,
    pick_approach,
    seen_empty,
    turn_clear,
    way_back,
)
from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame
from agents.observer.perception.segmentation import Cluster
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams, path_waypoints
from tests.described import observer_drive

PARAMS = observer_drive()  # the demo room and the observer's body, as the world describes them
MOTION = MotionParams(linear_speed_m_s=0.5, angular_speed_rad_s=1.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-math.pi, math.pi))
def test_observation_yaw_keeps_the_gesturer_within_the_offset(ox, oy, beta):
    ga = (0.3, -0.2)
    if math.dist((ox, oy), ga) < 1e-3:
        return
    yaw = observation_yaw((ox, oy), ga, beta, PARAMS.max_gesturer_offset_rad)
    towards = math.atan2(ga[1] - oy, ga[0] - ox)
    offset = abs(math.remainder(yaw - towards, math.tau))
    assert offset <= PARAMS.max_gesturer_offset_rad + 1e-9
    if abs(math.remainder(beta - towards, math.tau)) <= PARAMS.max_gesturer_offset_rad:
        assert abs(math.remainder(yaw - beta, math.tau)) < 1e-9  # beta is kept when the GA stays in view


def test_cluster_disc_covers_every_point():
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.normal(0.5, 0.04, 200), rng.normal(-0.2, 0.03, 200), rng.uniform(0, 0.1, 200)])
    disc = cluster_disc(Cluster(points, np.full_like(points, 0.5)), 0.05)
    assert np.all(np.hypot(points[:, 0] - disc.x_m, points[:, 1] - disc.y_m) <= disc.radius_m + 1e-12)


def test_one_blind_zone_around_every_known_object_wherever_the_gesturer_stands():
    objects = [Disc(0.5, 0.0, 0.1), Disc(1.9, 1.9, 0.1), Disc(-0.5, 0.2, 0.1)]  # in front, far, behind
    zones = blind_zones(objects, PARAMS)
    assert [(z.x_m, z.y_m) for z in zones] == [(0.5, 0.0), (1.9, 1.9), (-0.5, 0.2)]
    assert {z.radius_m for z in zones} == {PARAMS.blind_radius_m}
    assert PARAMS.blind_radius_m == pytest.approx(PARAMS.view.band_from_base_m(0.05)[0])  # from the camera


def test_leaving_a_zone_frees_the_zone_not_the_objects_near_the_start():
    start = (0.1, -0.7, 1.7)
    mug = Disc(0.6, -0.52, 0.08)  # 0.53 m from the start: its grown disc reaches 0.30 m from it
    zone = Disc(0.0, -0.6, PARAMS.blind_radius_m)  # the robot stands inside it
    grid = leavable_occupancy([mug], (-1.5, 1.5), PARAMS, [zone], start, PARAMS.blind_radius_m)
    x_m, y_m = grid.spec.cell_centers_m()
    from_start = np.hypot(x_m - start[0], y_m - start[1])
    in_zone = np.hypot(x_m - zone.x_m, y_m - zone.y_m) <= zone.radius_m
    grown_mug = (
        np.hypot(x_m - mug.x_m, y_m - mug.y_m) <= mug.radius_m + PARAMS.footprint_radius_m + PARAMS.safety_margin_m
    )
    assert not grid.occupied[in_zone & (from_start <= PARAMS.blind_radius_m) & ~grown_mug].any()
    assert grid.occupied[grown_mug & (from_start > 0.25)].all()  # a drive there would hit the mug
    assert grid.occupied[in_zone & (from_start > PARAMS.blind_radius_m + 0.05)].all()


def test_waypoints_drop_the_start_cell_and_repeats():
    path = [(0.05, 0.05, 0.0), (0.05, 0.05, 1.0), (0.5, 0.5, 1.0), (0.5, 0.5, 2.0), (0.5, 1.0, 2.0)]
    assert path_waypoints(path) == [(0.5, 0.5), (0.5, 1.0)]


@settings(max_examples=8, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_pick_approach_ends_in_reach_facing_the_target_and_off_obstacles(tx, ty):
    start = (1.2, -1.2, 2.0)
    obstacles = [Disc(0.0, 0.6, 0.08), Disc(-0.6, -0.4, 0.08)]
    obstacles = [d for d in obstacles if math.dist((d.x_m, d.y_m), (tx, ty)) > 0.5]
    grid = occupancy(obstacles, None, PARAMS, [Disc(tx, ty, PARAMS.pick_distance_m[0] - 0.1)])
    approach = pick_approach(grid, start, (tx, ty), PARAMS, MOTION)
    assert isinstance(approach, Approach)
    gx, gy, gyaw = approach.goal
    distance = math.dist((gx, gy), (tx, ty))
    assert PARAMS.pick_distance_m[0] <= distance <= PARAMS.pick_distance_m[1]  # inside the world's 0.2-0.75 m reach
    bearing = math.atan2(ty - gy, tx - gx)
    assert abs(math.remainder(bearing - gyaw, math.tau)) < math.radians(1.0)  # well inside +-35 deg
    for x, y, _ in approach.path[1:]:
        for d in obstacles:
            assert math.dist((x, y), (d.x_m, d.y_m)) > d.radius_m + PARAMS.footprint_radius_m


def test_pick_approach_none_when_boxed_in():
    wall = [Disc(x, y, 0.1) for x in np.arange(-1.6, 1.7, 0.2) for y in (0.0,)]
    grid = occupancy(wall, None, PARAMS)
    assert pick_approach(grid, (0.0, -1.0, 0.0), (0.0, 1.0), PARAMS, MOTION).constraint == "route"


def test_pick_approach_never_stands_where_a_neighbour_would_be_picked_instead():
    target, neighbour = (0.0, 0.0), Disc(0.1, 0.24, 0.08)  # the demo's car and duck
    grid = occupancy([neighbour], None, PARAMS, [Disc(*target, PARAMS.pick_distance_m[0] - 0.1)])
    approach = pick_approach(grid, (1.2, -1.2, 2.0), target, PARAMS, MOTION, [neighbour])
    assert isinstance(approach, Approach)
    gx, gy, gyaw = approach.goal
    d_target = math.dist((gx, gy), target)
    d_other = math.dist((gx, gy), (neighbour.x_m, neighbour.y_m))
    off = abs(math.remainder(math.atan2(neighbour.y_m - gy, neighbour.x_m - gx) - gyaw, math.tau))
    assert d_other > d_target or off > PARAMS.pick_half_angle_rad or d_other > PARAMS.pick_reach_m[1]


def test_box_clear_uses_the_base_box_not_its_disc():
    x, y = np.zeros(1), np.zeros(1)
    beside = [Disc(0.0, 0.32, 0.05)]  # 0.13 m outside the long side, inside the half diagonal
    assert box_clear(x, y, np.zeros(1), beside, PARAMS)[0]
    assert not box_clear(x, y, np.full(1, math.pi / 2), beside, PARAMS)[0]  # now it is ahead, 0.03 m off


def _floor_frame(box: tuple[float, float, float] | None = None) -> RgbdFrame:
    """A camera 0.5 m up looking along +x, 25 deg down, seeing a flat floor (depth computed
    exactly), and optionally a box (x, y, half size) drawn as a flat wall at its front."""
    k = PinholeIntrinsics.from_hfov(160, 120, math.radians(57.0), -0.5, -0.5)
    tilt = math.radians(25.0)
    forward = np.array([math.cos(tilt), 0.0, -math.sin(tilt)])
    right = np.array([0.0, -1.0, 0.0])
    down = np.cross(forward, right)
    cam2world = np.eye(4)
    cam2world[:3, :3] = np.column_stack([right, down, forward])
    cam2world[:3, 3] = [0.0, 0.0, 0.5]
    u, v = np.meshgrid(np.arange(k.width_px), np.arange(k.height_px))
    rays = np.stack([(u - k.cx_px) / k.fx_px, (v - k.cy_px) / k.fy_px, np.ones_like(u, dtype=float)], axis=-1)
    world_rays = rays @ cam2world[:3, :3].T
    depth = np.where(world_rays[..., 2] < 0, -0.5 / np.minimum(world_rays[..., 2], -1e-9), 0.0)
    if box is not None:
        bx, by, half = box
        t_wall = (bx - half) / world_rays[..., 0]  # where each ray meets the box's front plane
        hit = world_rays[..., 0] > 0
        hy, hz = t_wall * world_rays[..., 1], 0.5 + t_wall * world_rays[..., 2]
        hit &= (np.abs(hy - by) <= half) & (hz >= 0.0) & (hz <= 2 * half) & (t_wall < depth)
        depth = np.where(hit, t_wall, depth)
    rgb = np.zeros((k.height_px, k.width_px, 3), dtype=np.uint8)
    return RgbdFrame(rgb, depth.astype(np.float32), k, cam2world, 0)


def test_seen_empty_only_where_the_view_shows_floor_behind_the_whole_disc():
    disc = Disc(1.6, 0.0, 0.07)
    assert seen_empty(_floor_frame(), disc, 0.4, 4.0)
    assert not seen_empty(_floor_frame(box=(1.6, 0.0, 0.07)), disc, 0.4, 4.0)  # it is still there
    assert not seen_empty(_floor_frame(box=(1.2, 0.0, 0.15)), disc, 0.4, 4.0)  # hidden behind another
    assert not seen_empty(_floor_frame(), Disc(0.3, 0.0, 0.07), 0.4, 4.0)  # below the view: unknown
    assert not seen_empty(_floor_frame(), Disc(1.6, 2.0, 0.07), 0.4, 4.0)  # beside the view: unknown


def test_way_back_undoes_what_the_base_was_doing():
    start = (0.0, 0.0, 0.0)
    route = [(1.0, 0.0), (1.0, 1.0)]
    assert way_back(start, route, (0.5, 0.0, 0.0))[0] == "back"  # driving the first leg
    how, yaw = way_back(start, route, (1.0, 0.0, 0.8))  # turning at the first waypoint towards +y
    assert how == "turn" and yaw == pytest.approx(0.0)
    how, yaw = way_back((0.0, 0.0, 1.0), route, (0.0, 0.0, 0.5))  # turning from 1.0 rad towards the first leg
    assert how == "turn" and yaw == pytest.approx(1.0)
    how, yaw = way_back(start, [], (0.0, 0.0, 0.5))  # a turn in place only
    assert how == "turn" and yaw == pytest.approx(0.0)


def test_a_turn_in_place_is_clear_only_if_the_box_sweeps_past_everything():
    beside = [Disc(0.0, 0.34, 0.05)]  # 0.1 m off the long side, inside the half diagonal's circle
    assert turn_clear((0.0, 0.0, 0.0), 0.3, beside, PARAMS)  # a small turn keeps the side to it
    assert not turn_clear((0.0, 0.0, 0.0), 1.2, beside, PARAMS)  # a large one sweeps the front corner into it
    assert not turn_clear((0.0, 0.0, 1.2), 0.0, beside, PARAMS)  # either way
    assert turn_clear((0.0, -0.2, 0.0), math.pi, beside, PARAMS)  # 0.54 m away: any turn
