"""Camera geometry: projection and depth round trips, the depth sensor model, PNG on the wire."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world_sim.camera import (
    Intrinsics,
    apply_depth_sensor,
    decode_depth_png_mm,
    decode_rgb_png,
    depth_to_points_world,
    kinect_sigma_m,
    pixel_to_optical,
    world_to_pixel,
)


def test_intrinsics_match_the_field_of_view():
    intrinsics = Intrinsics.from_hfov(320, 240, 57.0)
    assert intrinsics.hfov_deg == pytest.approx(57.0)
    assert intrinsics.fx == intrinsics.fy
    assert (intrinsics.cx, intrinsics.cy) == (160.0, 119.0)  # TinyRenderer sampling, see camera.py
    with pytest.raises(ValueError):
        Intrinsics.from_hfov(0, 240, 57.0)


def test_pixel_to_world_to_pixel_round_trip(world):
    intrinsics = world.camera_intrinsics(world.observer_id)
    cam2world = world.camera_pose(world.observer_id)
    rng = np.random.default_rng(3)
    u = rng.uniform(0, intrinsics.width_px - 1, 200)
    v = rng.uniform(0, intrinsics.height_px - 1, 200)
    depth = rng.uniform(0.5, 4.0, 200)
    optical = pixel_to_optical(u, v, depth, intrinsics)
    points = optical @ cam2world[:3, :3].T + cam2world[:3, 3]
    pixels, z = world_to_pixel(points, cam2world, intrinsics)
    np.testing.assert_allclose(pixels, np.stack([u, v], axis=1), atol=1e-9)
    np.testing.assert_allclose(z, depth, atol=1e-9)


def test_rendered_object_lands_where_projection_says(world):
    """A known object's centre projects onto its rendered pixels; their depth re-projects onto it."""
    frame = world.render(world.observer_id, noise=False, segmentation=True)
    for symbol in ("car", "mug"):
        mask = frame.segmentation == world.object_uid(symbol)
        assert mask.sum() > 30, f"{symbol} must be visible to the observer at its start"
        centre = world.object_centroid_world(symbol)
        ((u, v),) = world_to_pixel(centre[None], frame.cam2world, frame.intrinsics)[0]
        rows, cols = np.nonzero(mask)
        assert abs(cols.mean() - u) < 4.0 and abs(rows.mean() - v) < 4.0
        depth = np.where(mask, frame.depth_m, 0.0)
        points = depth_to_points_world(depth, frame.intrinsics, frame.cam2world)
        size = np.asarray(world.object_size_m(symbol))
        # Every back-projected point of the object lies within its bounding sphere.
        assert np.all(np.linalg.norm(points - centre, axis=1) <= np.linalg.norm(size) / 2 + 0.01)


@pytest.mark.parametrize("roll_rad", [0.0, math.pi / 2])
@pytest.mark.parametrize("size", [(320, 240), (640, 480), (120, 300)])
def test_floor_depth_back_projects_onto_the_floor(world, roll_rad, size):
    """Exact depth of floor pixels gives z = 0: pins the principal point in both axes
    (a half-pixel error shows as millimetres at 4 m on the grazing floor)."""
    cam2world = world.camera_pose(world.observer_id)
    roll = np.array(
        [[math.cos(roll_rad), -math.sin(roll_rad), 0], [math.sin(roll_rad), math.cos(roll_rad), 0], [0, 0, 1]]
    )
    cam2world[:3, :3] = cam2world[:3, :3] @ roll
    frame = world.render_view(cam2world, Intrinsics.from_hfov(*size, 57.0), segmentation=True)
    floor = (frame.segmentation == world.floor_uid) & (frame.depth_m < 10.0)
    points = depth_to_points_world(np.where(floor, frame.depth_m, 0.0), frame.intrinsics, frame.cam2world)
    assert len(points) > 1000
    assert np.max(np.abs(points[:, 2])) < 2e-4


def test_depth_sensor_range_limits_and_noise_growth():
    depth = np.full((200, 200), 1.0, dtype=np.float32)
    depth[:, 100:] = 3.5
    depth[:5, :5] = 0.2  # too near
    depth[-5:, -5:] = 9.0  # too far
    reading = apply_depth_sensor(depth, 0.4, 4.5, np.random.default_rng(0))
    assert np.all(reading[:5, :5] == 0) and np.all(reading[-5:, -5:] == 0)
    near_error = (reading[10:, :100] - 1.0).std()
    far_error = (reading[:-10, 100:] - 3.5).std()
    assert near_error == pytest.approx(kinect_sigma_m(1.0), rel=0.1)
    assert far_error == pytest.approx(kinect_sigma_m(3.5), rel=0.1)
    assert far_error > 5 * near_error


def test_depth_png_round_trip_in_millimetres(world):
    frame = world.render(world.observer_id)
    decoded = decode_depth_png_mm(frame.depth_png_mm())
    assert decoded.shape == frame.depth_m.shape
    assert np.max(np.abs(decoded - frame.depth_m)) <= 0.0005 + 1e-6
    assert np.array_equal(decoded == 0, frame.depth_m < 0.0005)
    rgb = decode_rgb_png(frame.rgb_png())
    assert np.array_equal(rgb, frame.rgb)


def test_render_sizes_and_bad_sizes(world):
    frame = world.render(world.gesturer_id, 640, 480)
    assert frame.rgb.shape == (480, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth_m is None
    with pytest.raises(Exception, match="image size"):
        world.render(world.gesturer_id, 8, 8)


def test_camera_looks_where_the_robot_faces(world):
    cam2world = world.camera_pose(world.gesturer_id)
    forward = cam2world[:3, 2]
    yaw = world.robot_pose(world.gesturer_id).yaw_rad
    assert math.atan2(forward[1], forward[0]) == pytest.approx(yaw, abs=1e-9)
    pitch = math.degrees(-math.asin(forward[2]))
    assert pitch == pytest.approx(world.scenario.gesturer.camera.pitch_deg)
