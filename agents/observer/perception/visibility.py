"""Which world points a depth frame actually showed: in the image, in the depth range, and not
behind something nearer.

The view geometry (agents/observer/view.py) says what a pose could see; a frame says what it
did: a point behind a box that stood between is in the field of view and still unseen. The
look along the pointing ray uses this to know which stretch of the ray no look has shown yet
(occluders seed 6: the target stood behind a 0.3 m box, the look saw a duck 12 deg off the
ray and took it). Pure numpy; lengths in metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agents.observer.perception.frames import RgbdFrame

OCCLUSION_TOLERANCE_M = 0.12
"""A point counts as shown when the depth reading at its pixel is no more than this (m) nearer
than the point itself: what stands at the point (an object up to the largest the observer picks,
0.12 m across its half diagonal) is what the camera saw, not something in front of it."""


def _readings(frame: RgbdFrame, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For (N, 3) world points: depth along the optical axis (m), whether each projects
    inside the image in front of the camera, and the frame's depth reading at its pixel (0
    outside or where the frame has none)."""
    world2cam = np.linalg.inv(frame.cam2world)
    cam = points @ world2cam[:3, :3].T + world2cam[:3, 3]
    z = cam[:, 2]
    k = frame.intrinsics
    ahead = z > 1e-6
    safe_z = np.where(ahead, z, 1.0)
    u = np.rint(k.fx_px * cam[:, 0] / safe_z + k.cx_px).astype(np.int64)
    v = np.rint(k.fy_px * cam[:, 1] / safe_z + k.cy_px).astype(np.int64)
    inside = ahead & (u >= 0) & (u < k.width_px) & (v >= 0) & (v < k.height_px)
    reading = np.zeros(points.shape[0], dtype=np.float64)
    reading[inside] = frame.depth_m[v[inside], u[inside]]
    return z, inside, reading


def points_shown(
    frame: RgbdFrame,
    points_xyz_m: Sequence[tuple[float, float, float]],
    min_range_m: float,
    max_range_m: float,
    tolerance_m: float = OCCLUSION_TOLERANCE_M,
) -> np.ndarray:
    """(N,) bool: for each world point, whether ``frame`` showed it: it projects inside the
    image, in front of the camera, its depth along the optical axis is in [``min_range_m``,
    ``max_range_m``], and the reading at its pixel is valid and not more than ``tolerance_m``
    nearer than the point (farther is fine: the ray to the point met nothing before it)."""
    points = np.asarray(points_xyz_m, dtype=np.float64).reshape(-1, 3)
    if points.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    z, inside, reading = _readings(frame, points)
    inside &= (z >= min_range_m) & (z <= max_range_m)
    return inside & (reading > 0.0) & (reading >= z - tolerance_m)


def points_occluded(
    frame: RgbdFrame, points_xyz_m: Sequence[tuple[float, float, float]] | np.ndarray, tolerance_m: float
) -> np.ndarray:
    """(N,) bool: for each world point, whether ``frame`` saw something more than
    ``tolerance_m`` nearer than it at its pixel (in the image, in front of the camera, a valid
    reading): the point lies behind that thing. Out of the image is not occluded."""
    points = np.asarray(points_xyz_m, dtype=np.float64).reshape(-1, 3)
    if points.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    z, inside, reading = _readings(frame, points)
    return inside & (reading > 0.0) & (reading < z - tolerance_m)
