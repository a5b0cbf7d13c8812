"""Pinhole cameras: intrinsics, OpenGL matrices for pybullet, depth decoding, noise, PNG.

Pure (numpy and OpenCV only). Conventions, used everywhere in the project:

- Pixel ``(u, v)``: column, row, integer indices at pixel centres; ``(0, 0)`` is the top-left
  pixel. A point ``(X, Y, Z)`` in the optical frame projects to ``u = fx X / Z + cx``,
  ``v = fy Y / Z + cy``.
- Optical frame (OpenCV): x right, y down, z forward. ``cam2world`` is the 4x4 transform
  from the optical frame to the world frame (z up).
- Depth is the z coordinate in the optical frame (what a Kinect reports, not the ray length),
  in metres as float32; 0 means "no reading" (outside the sensor's range). On the wire it is a
  16-bit PNG in millimetres (0 = no reading).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

# The renderer's clip planes; the sensor's own range limits are applied afterwards.
RENDER_NEAR_M = 0.02
RENDER_FAR_M = 30.0

# Where pybullet's TinyRenderer puts the frustum centre, in pixel indices, relative to
# (W / 2, H / 2): measured (see Intrinsics.from_hfov); sent to agents in RobotDescription.
RENDERER_CX_OFFSET_PX = 0.0
RENDERER_CY_OFFSET_PX = -1.0

# Kinect v1 axial noise (Nguyen, Izadi and Lovell, 3DIMPVT 2012): sigma(z) = a + b (z - c)^2.
KINECT_SIGMA_A_M = 0.0012
KINECT_SIGMA_B_PER_M = 0.0019
KINECT_SIGMA_C_M = 0.4


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels for an image of ``width_px`` x ``height_px``."""

    fx: float
    fy: float
    cx: float
    cy: float
    width_px: int
    height_px: int

    @classmethod
    def from_hfov(cls, width_px: int, height_px: int, hfov_deg: float) -> Intrinsics:
        """Square pixels and a symmetric frustum, as rendered by pybullet's TinyRenderer.

        The TinyRenderer samples column ``u`` at the frustum coordinate ``u`` (not ``u + 0.5``)
        and row ``v`` at ``v + 1`` (it renders bottom-up and flips), so the centre of the
        frustum is at ``(w / 2, h / 2 - 1)`` in pixel indices. Measured, and pinned by
        tests/world_sim/test_camera.py (floor points back-project to z = 0 within 0.1 mm).
        """
        if width_px < 1 or height_px < 1:
            raise ValueError(f"image size must be positive, got {width_px} x {height_px}")
        if not 0.0 < hfov_deg < 180.0:
            raise ValueError(f"hfov_deg must be in (0, 180), got {hfov_deg}")
        fx = 0.5 * width_px / math.tan(math.radians(hfov_deg) / 2.0)
        cx, cy = width_px / 2.0 + RENDERER_CX_OFFSET_PX, height_px / 2.0 + RENDERER_CY_OFFSET_PX
        return cls(fx, fx, cx, cy, width_px, height_px)

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan(0.5 * self.height_px / self.fy))

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan(0.5 * self.width_px / self.fx))


def gl_view_matrix(cam2world: np.ndarray) -> list[float]:
    """pybullet's view matrix (column-major 16 floats) for an OpenCV optical frame pose."""
    cv_to_gl = np.diag([1.0, -1.0, -1.0, 1.0])
    view = cv_to_gl @ np.linalg.inv(cam2world)
    return view.T.reshape(-1).tolist()


def gl_projection_matrix(
    intrinsics: Intrinsics, near_m: float = RENDER_NEAR_M, far_m: float = RENDER_FAR_M
) -> list[float]:
    """pybullet's projection matrix (column-major) matching ``intrinsics`` (symmetric frustum)."""
    w, h = intrinsics.width_px, intrinsics.height_px
    projection = np.zeros((4, 4))
    projection[0, 0] = 2.0 * intrinsics.fx / w
    projection[1, 1] = 2.0 * intrinsics.fy / h
    projection[2, 2] = (far_m + near_m) / (near_m - far_m)
    projection[2, 3] = 2.0 * far_m * near_m / (near_m - far_m)
    projection[3, 2] = -1.0
    return projection.T.reshape(-1).tolist()


def depth_from_zbuffer(zbuffer: np.ndarray, near_m: float = RENDER_NEAR_M, far_m: float = RENDER_FAR_M) -> np.ndarray:
    """Optical-frame depth in metres (float32, same shape) from OpenGL's [0, 1] depth buffer."""
    zbuffer = np.asarray(zbuffer, dtype=np.float64)
    depth = far_m * near_m / (far_m - (far_m - near_m) * zbuffer)
    return depth.astype(np.float32)


def kinect_sigma_m(depth_m: np.ndarray) -> np.ndarray:
    """Standard deviation of the axial depth noise at each depth (grows with range)."""
    return KINECT_SIGMA_A_M + KINECT_SIGMA_B_PER_M * (np.asarray(depth_m) - KINECT_SIGMA_C_M) ** 2


def apply_depth_sensor(
    depth_m: np.ndarray,
    min_range_m: float,
    max_range_m: float,
    rng: np.random.Generator | None,
) -> np.ndarray:
    """A Kinect-like reading of exact depth: seeded axial noise, then range limits (0 = none).

    ``rng`` None gives the exact depth within range. Returns float32 metres.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    if rng is not None:
        depth = depth + rng.standard_normal(depth.shape) * kinect_sigma_m(depth)
    valid = (depth >= min_range_m) & (depth <= max_range_m)
    return np.where(valid, depth, 0.0).astype(np.float32)


def pixel_to_optical(u: np.ndarray, v: np.ndarray, depth_m: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """Back-project pixels with depths to optical-frame points, shape (..., 3)."""
    u, v, z = (np.asarray(a, dtype=np.float64) for a in (u, v, depth_m))
    x = (u - intrinsics.cx) / intrinsics.fx * z
    y = (v - intrinsics.cy) / intrinsics.fy * z
    return np.stack([x, y, z], axis=-1)


def world_to_pixel(
    points_world: np.ndarray, cam2world: np.ndarray, intrinsics: Intrinsics
) -> tuple[np.ndarray, np.ndarray]:
    """Project world points (N, 3) to pixel coordinates (N, 2) and optical depths (N,)."""
    points = np.atleast_2d(np.asarray(points_world, dtype=np.float64))
    world2cam = np.linalg.inv(cam2world)
    optical = points @ world2cam[:3, :3].T + world2cam[:3, 3]
    z = optical[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intrinsics.fx * optical[:, 0] / z + intrinsics.cx
        v = intrinsics.fy * optical[:, 1] / z + intrinsics.cy
    return np.stack([u, v], axis=-1), z


def depth_to_points_world(depth_m: np.ndarray, intrinsics: Intrinsics, cam2world: np.ndarray) -> np.ndarray:
    """World points (N, 3) of every pixel with a reading (depth > 0)."""
    v, u = np.nonzero(depth_m > 0)
    optical = pixel_to_optical(u, v, depth_m[v, u], intrinsics)
    return optical @ cam2world[:3, :3].T + cam2world[:3, 3]


def encode_rgb_png(rgb: np.ndarray) -> bytes:
    """PNG bytes of an (H, W, 3) uint8 RGB image."""
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    ok, data = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return data.tobytes()


def encode_depth_png_mm(depth_m: np.ndarray) -> bytes:
    """16-bit PNG bytes of depth in millimetres (rounded; 0 = no reading; clipped at 65.535 m)."""
    depth_mm = np.clip(np.rint(np.asarray(depth_m, dtype=np.float64) * 1000.0), 0, 65535).astype(np.uint16)
    ok, data = cv2.imencode(".png", depth_mm)
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return data.tobytes()


def decode_rgb_png(data: bytes) -> np.ndarray:
    """(H, W, 3) uint8 RGB from PNG bytes."""
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError("not a decodable PNG image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def decode_depth_png_mm(data: bytes) -> np.ndarray:
    """Depth in metres (float32, 0 = no reading) from a 16-bit millimetre PNG."""
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None or image.dtype != np.uint16:
        raise ValueError("not a 16-bit PNG depth image")
    return image.astype(np.float32) / 1000.0
