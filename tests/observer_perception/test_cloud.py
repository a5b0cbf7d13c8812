"""Frames to world-frame clouds: projection round trip, range limits, depth encodings."""

from __future__ import annotations

import numpy as np
import pytest

from agents.observer.perception.cloud import ColouredCloud, frame_to_cloud
from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame, depth_to_metres
from tests.observer_perception.synthetic import axis_box, look_at, render


def test_floor_only_frame_back_projects_onto_the_floor(intrinsics):
    frame = render([], look_at([1.0, 0.5, 0.8], [0.0, 0.0, 0.0]), intrinsics)
    cloud = frame_to_cloud(frame, 0.1, 6.0)
    assert len(cloud) > 0.5 * 320 * 240
    assert np.abs(cloud.points_m[:, 2]).max() < 1e-4


def test_pixel_to_world_to_pixel_round_trip(intrinsics):
    cam2world = look_at([1.2, -0.4, 0.7], [0.0, 0.0, 0.2])
    frame = render([axis_box([0.2, 0.0, 0.1], [0.3, 0.3, 0.2], [200, 40, 40])], cam2world, intrinsics)
    cloud = frame_to_cloud(frame, 0.1, 6.0)
    camera = cloud.points_m @ np.linalg.inv(cam2world)[:3, :3].T + np.linalg.inv(cam2world)[:3, 3]
    u = intrinsics.fx_px * camera[:, 0] / camera[:, 2] + intrinsics.cx_px
    v = intrinsics.fy_px * camera[:, 1] / camera[:, 2] + intrinsics.cy_px
    assert np.abs(u - np.rint(u)).max() < 1e-3 and np.abs(v - np.rint(v)).max() < 1e-3
    depth_again = frame.depth_m[np.rint(v).astype(int), np.rint(u).astype(int)]
    assert np.allclose(depth_again, camera[:, 2], atol=1e-5)


def test_range_limits_drop_near_and_far_points(intrinsics):
    frame = render([], look_at([0.0, 0.0, 1.0], [2.0, 0.0, 0.0]), intrinsics)
    cloud = frame_to_cloud(frame, 1.2, 2.0)
    depth = (cloud.points_m - frame.camera_position_m) @ frame.cam2world[:3, 2]
    assert len(cloud) > 0
    assert depth.min() >= 1.2 - 1e-6 and depth.max() <= 2.0 + 1e-6


def test_uint16_millimetres_equal_float_metres(intrinsics):
    frame = render([], look_at([1.0, 0.0, 0.8], [0.0, 0.0, 0.0]), intrinsics)
    millimetres = np.rint(frame.depth_m * 1000.0).astype(np.uint16)
    again = RgbdFrame.from_arrays(frame.rgb, millimetres, intrinsics, frame.cam2world, 0)
    assert np.abs(again.depth_m - frame.depth_m).max() <= 0.0005 + 1e-6


def test_bad_inputs_are_refused_with_a_message(intrinsics):
    with pytest.raises(ValueError, match="depth"):
        depth_to_metres(np.zeros((4, 4, 2)))
    with pytest.raises(ValueError, match="uint16 millimetres or float metres"):
        depth_to_metres(np.zeros((4, 4), dtype=np.int32))
    with pytest.raises(ValueError, match="rgb"):
        RgbdFrame.from_arrays(np.zeros((10, 10, 3)), np.zeros((240, 320), np.float32), intrinsics, np.eye(4), 0)
    with pytest.raises(ValueError, match="focal"):
        PinholeIntrinsics(320, 240, 0.0, 1.0, 160, 120)
    with pytest.raises(ValueError, match="range"):
        frame_to_cloud(render([], look_at([1, 0, 1], [0, 0, 0]), intrinsics), 2.0, 1.0)


def test_nan_depth_counts_as_no_return():
    depth = np.array([[np.nan, 1.0], [np.inf, -2.0]])
    assert depth_to_metres(depth).tolist() == [[0.0, 1.0], [0.0, 0.0]]


def test_voxel_down_averages_within_voxels():
    points = np.array([[0.001, 0.001, 0.001], [0.002, 0.002, 0.002], [0.5, 0.5, 0.5]])
    cloud = ColouredCloud(points, np.ones_like(points)).voxel_down(0.01)
    assert len(cloud) == 2


def test_pixel_stride_samples_the_same_surfaces(intrinsics):
    big = PinholeIntrinsics.from_hfov(640, 480, np.deg2rad(57.0), -0.5, -0.5)
    frame = render([axis_box([0.3, 0.0, 0.1], [0.2, 0.2, 0.2], [0, 0, 200])], look_at([1.2, 0.3, 0.8], [0, 0, 0]), big)
    full = frame_to_cloud(frame, 0.1, 6.0)
    sampled = frame_to_cloud(frame, 0.1, 6.0, stride_px=2)
    assert 0.2 < len(sampled) / len(full) < 0.3
    # Every sampled point is one of the full-resolution points.
    from scipy.spatial import cKDTree

    gap, _ = cKDTree(full.points_m).query(sampled.points_m)
    assert gap.max() < 1e-6
