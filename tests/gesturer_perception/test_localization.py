"""Floor localization: exact without noise, uncertainty that grows with distance."""

import math

import numpy as np
import pytest

from agents.gesturer.perception.localization import LocalizationError, intersect_plane_z, localize_box, pixel_ray

K = np.array([[271.6, 0.0, 159.5], [0.0, 271.6, 119.5], [0.0, 0.0, 1.0]])


def camera(x_m, y_m, height_m, yaw_rad, pitch_down_rad):
    """cam2world of a camera at (x, y, height) looking along yaw, tilted down (OpenCV optical axes)."""
    optical = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    c, s = math.cos(pitch_down_rad), math.sin(pitch_down_rad)
    tilt = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    yaw = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    out = np.eye(4)
    out[:3, :3] = yaw @ tilt @ optical
    out[:3, 3] = [x_m, y_m, height_m]
    return out


def project(point, cam2world):
    world2cam = np.linalg.inv(cam2world)
    p = world2cam[:3, :3] @ point + world2cam[:3, 3]
    return K[0, 0] * p[0] / p[2] + K[0, 2], K[1, 1] * p[1] / p[2] + K[1, 2]


@pytest.mark.parametrize("seed", range(10))
def test_known_floor_point_is_recovered_exactly(seed):
    rng = np.random.default_rng(seed)
    cam = camera(rng.uniform(-1, 1), rng.uniform(-1, 1), 0.54, rng.uniform(-math.pi, math.pi), math.radians(20))
    forward = cam[:3, 2]
    target = cam[:3, 3] + forward / abs(forward[2]) * cam[2, 3]
    target = target + np.cross([0, 0, 1.0], forward) * rng.uniform(-0.3, 0.3)
    target[2] = 0.0
    u, v = project(target, cam)
    # A flat object (height 0) whose box's bottom-centre pixel edge is the point's image.
    box = (u - 4.5, v - 5.5, u + 5.5, v + 0.5)
    estimate = localize_box(box, 0.0, K, cam)
    np.testing.assert_allclose(estimate.centroid_m[:2], target[:2], atol=1e-9)


def test_box_object_seen_head_on_gives_its_centre():
    cam = camera(0.0, 0.0, 0.54, 0.0, math.radians(20))
    centre_x, depth, height = 2.0, 0.12, 0.15
    bottom_front = project(np.array([centre_x - depth / 2, 0.0, 0.0]), cam)
    top_back = project(np.array([centre_x + depth / 2, 0.0, height]), cam)
    box = (159.5 - 10 + 0.5, top_back[1] + 0.5, 159.5 + 10 + 0.5, bottom_front[1] + 0.5)
    estimate = localize_box(box, height, K, cam)
    np.testing.assert_allclose(estimate.centroid_m, [centre_x, 0.0, height / 2], atol=1e-9)


def test_uncertainty_grows_with_distance():
    cam = camera(0.0, 0.0, 0.54, 0.0, math.radians(20))
    sigmas = []
    for distance in (0.8, 1.5, 2.5):
        _, v = project(np.array([distance, 0.0, 0.0]), cam)
        sigmas.append(localize_box((150.0, v - 10.0, 170.0, v + 0.5), 0.0, K, cam, sigma_px=1.0).sigma_xy_m)
    assert sigmas[0] < sigmas[1] < sigmas[2]


def test_ray_above_the_horizon_is_an_error():
    cam = camera(0.0, 0.0, 0.54, 0.0, 0.0)
    origin, direction = pixel_ray(159.5, 10.0, K, cam)
    with pytest.raises(LocalizationError):
        intersect_plane_z(origin, direction, 0.0)
    with pytest.raises(LocalizationError):
        localize_box((150.0, 5.0, 170.0, 20.0), 0.0, K, cam)
    with pytest.raises(LocalizationError, match="valid box"):
        localize_box((170.0, 5.0, 150.0, 20.0), 0.0, K, cam)
