"""The one decoder of ``anchoring.CameraFrame`` (docs/protocol.md, P-2.6), and the pinhole
convention every part of the project uses.

Pixels ``(u, v)`` are (column, row) indices, ``(0, 0)`` the centre of the top-left pixel. A
point ``(X, Y, Z)`` of the optical frame (x right, y down, z forward) projects to
``u = fx X / Z + cx``, ``v = fy Y / Z + cy``. The intrinsics of a frame are its
``calibration.K``; for a camera described by its field of view (RobotDescription, P-6.7) they
are ``fx = fy = (W / 2) / tan(hfov / 2)``, ``cx = W / 2 + cx_offset_px``,
``cy = H / 2 + cy_offset_px``. The world's renderer (pybullet's TinyRenderer) has the offsets
(0, -1): tests/protocol/test_frames.py renders the floor and checks that only they put it at
z = 0.

Pure: numpy, scipy and OpenCV (PNG). Used by both agents and by ``anchoring evaluate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from protocol.messages import CameraFrame
from protocol.messages.description import CameraDescription


class FrameError(ValueError):
    """A CameraFrame that cannot be used: undecodable image, bad calibration or pose."""


@dataclass(frozen=True)
class Pinhole:
    """Pinhole intrinsics in pixels for a ``width_px`` x ``height_px`` image (square pixels
    need not hold: fx and fy are separate)."""

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int
    height_px: int

    def __post_init__(self) -> None:
        if self.width_px < 1 or self.height_px < 1:
            raise ValueError(f"image size must be positive, got {self.width_px} x {self.height_px}")
        if not (self.fx_px > 0 and self.fy_px > 0):
            raise ValueError(f"focal lengths must be positive, got fx={self.fx_px} fy={self.fy_px}")

    @classmethod
    def from_hfov(
        cls, width_px: int, height_px: int, hfov_rad: float, cx_offset_px: float = 0.0, cy_offset_px: float = 0.0
    ) -> Pinhole:
        """Square pixels, the principal point at (W / 2 + cx_offset_px, H / 2 + cy_offset_px)."""
        if not 0.0 < hfov_rad < math.pi:
            raise ValueError(f"hfov_rad must be in (0, pi), got {hfov_rad}")
        fx = 0.5 * width_px / math.tan(0.5 * hfov_rad)
        return cls(fx, fx, width_px / 2.0 + cx_offset_px, height_px / 2.0 + cy_offset_px, width_px, height_px)

    @classmethod
    def from_description(cls, camera: CameraDescription, width_px: int | None = None, height_px: int | None = None):
        """The intrinsics a described camera has at ``width_px`` x ``height_px`` (default its own size)."""
        return cls.from_hfov(
            width_px or camera.width_px,
            height_px or camera.height_px,
            camera.hfov_rad,
            camera.cx_offset_px,
            camera.cy_offset_px,
        )

    @classmethod
    def from_matrix(cls, k: np.ndarray, width_px: int, height_px: int) -> Pinhole:
        k = np.asarray(k, dtype=np.float64).reshape(3, 3)
        return cls(float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]), int(width_px), int(height_px))

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class DecodedFrame:
    """A CameraFrame as arrays: ``rgb`` (H, W, 3) uint8; ``depth_m`` (H, W) float32 metres along
    the optical axis with 0 for no return (None for an RGB camera); ``intrinsics`` from
    ``calibration.K``; ``cam2world`` (4, 4) the optical frame in the world; ``stamp_ns`` the
    frame's header stamp (simulation time); the depth range readings are valid within."""

    rgb: np.ndarray
    depth_m: np.ndarray | None
    intrinsics: Pinhole
    cam2world: np.ndarray
    stamp_ns: int
    min_range_m: float
    max_range_m: float

    @property
    def camera_matrix(self) -> np.ndarray:
        return self.intrinsics.matrix


def decode_rgb_png(data: bytes) -> np.ndarray:
    """(H, W, 3) uint8 RGB from PNG (or JPEG, WebP) bytes; FrameError if undecodable."""
    buffer = np.frombuffer(data, dtype=np.uint8)
    image = cv2.imdecode(buffer, cv2.IMREAD_COLOR) if buffer.size else None
    if image is None:
        raise FrameError("rgb is not a decodable image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def decode_depth_png(data: bytes, depth_unit_m: float = 0.001) -> np.ndarray:
    """Depth in metres (float32, 0 = no return) from a single-channel 16-bit PNG in units of
    ``depth_unit_m``; FrameError if it is not one."""
    buffer = np.frombuffer(data, dtype=np.uint8)
    image = cv2.imdecode(buffer, cv2.IMREAD_UNCHANGED) if buffer.size else None
    if image is None or image.dtype != np.uint16 or image.ndim != 2:
        raise FrameError("depth is not a single-channel 16-bit PNG")
    depth_m = image.astype(np.float32) / 1000.0  # millimetres, the default unit, exactly as before 1.1
    if depth_unit_m != 0.001:
        depth_m = depth_m * np.float32(depth_unit_m / 0.001)
    return depth_m


def pose_matrix(position_xyz: tuple[float, float, float], quaternion_xyzw: tuple[float, float, float, float]):
    """4x4 transform from a position and a unit quaternion (x, y, z, w); FrameError if not finite or zero."""
    q = np.asarray(quaternion_xyzw, dtype=np.float64)
    p = np.asarray(position_xyz, dtype=np.float64)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(p)) and np.linalg.norm(q) > 0):
        raise FrameError("pose: a finite position and a non-zero quaternion are needed")
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_quat(q).as_matrix()
    transform[:3, 3] = p
    return transform


def decode_camera_frame(frame: CameraFrame, require_depth: bool = False) -> DecodedFrame:
    """Every array of a wire CameraFrame; FrameError when it cannot be used (or has no depth
    and ``require_depth``)."""
    rgb = decode_rgb_png(frame.rgb.data)
    calibration = frame.calibration
    k = np.asarray(calibration.K, dtype=np.float64)
    if k.shape != (9,) or not np.all(np.isfinite(k)) or k[0] <= 0 or k[4] <= 0:
        raise FrameError("calibration.K must be 9 finite numbers with positive focal lengths")
    if rgb.shape[:2] != (calibration.height, calibration.width):
        raise FrameError(
            f"rgb is {rgb.shape[1]} x {rgb.shape[0]} px, calibration says {calibration.width} x {calibration.height}"
        )
    depth_m = None
    if frame.depth is not None:
        depth_m = decode_depth_png(frame.depth.data, frame.depth_unit_m)
        if depth_m.shape != rgb.shape[:2]:
            raise FrameError(
                f"depth is {depth_m.shape[1]} x {depth_m.shape[0]} px, rgb {rgb.shape[1]} x {rgb.shape[0]}"
            )
    elif require_depth:
        raise FrameError("camera frame without depth: an RGB-D camera is needed")
    pose = frame.cam2world
    cam2world = pose_matrix(
        (pose.position.x, pose.position.y, pose.position.z),
        (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w),
    )
    return DecodedFrame(
        rgb=rgb,
        depth_m=depth_m,
        intrinsics=Pinhole.from_matrix(k, calibration.width, calibration.height),
        cam2world=cam2world,
        stamp_ns=frame.header.stamp_ns,
        min_range_m=frame.min_range_m,
        max_range_m=frame.max_range_m,
    )
