"""Decoded RGB-D camera frames as the observer receives them.

Camera convention: the optical frame of OpenCV and open3d (x right, y down, z forward).
``cam2world`` maps points from that optical frame into the world frame (z up, floor at z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.frames import Pinhole


@dataclass(frozen=True)
class PinholeIntrinsics:
    """Pinhole intrinsics in pixels, for an image of ``width_px`` x ``height_px``."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float

    def __post_init__(self) -> None:
        if self.width_px <= 0 or self.height_px <= 0:
            raise ValueError(f"intrinsics: image size must be positive, got {self.width_px}x{self.height_px}")
        if not (self.fx_px > 0 and self.fy_px > 0):
            raise ValueError(f"intrinsics: focal lengths must be positive, got fx={self.fx_px} fy={self.fy_px}")

    @classmethod
    def from_hfov(
        cls, width_px: int, height_px: int, hfov_rad: float, cx_offset_px: float = 0.0, cy_offset_px: float = 0.0
    ) -> PinholeIntrinsics:
        """Square pixels and the protocol's one principal-point convention (protocol/frames.py):
        (W / 2 + cx_offset_px, H / 2 + cy_offset_px) in pixel indices; a RobotDescription gives
        the offsets of a real camera (the simulator's: 0, -1)."""
        k = Pinhole.from_hfov(width_px, height_px, hfov_rad, cx_offset_px, cy_offset_px)
        return cls(width_px, height_px, k.fx_px, k.fy_px, k.cx_px, k.cy_px)


def depth_to_metres(depth: np.ndarray) -> np.ndarray:
    """Depth image to float32 metres, invalid pixels as 0.

    Accepts uint16 millimetres (the wire format, 0 = no return) or float metres (NaN, inf and
    non-positive values count as no return).
    """
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise ValueError(f"depth: expected an HxW image, got shape {depth.shape}")
    if depth.dtype == np.uint16:
        return depth.astype(np.float32) * np.float32(0.001)
    if not np.issubdtype(depth.dtype, np.floating):
        raise ValueError(f"depth: expected uint16 millimetres or float metres, got dtype {depth.dtype}")
    metres = depth.astype(np.float32, copy=True)
    metres[~np.isfinite(metres) | (metres < 0.0)] = 0.0
    return metres


@dataclass(frozen=True)
class RgbdFrame:
    """One registered RGB-D frame.

    rgb: (H, W, 3) uint8. depth_m: (H, W) float32 metres along the optical axis, 0 = invalid.
    cam2world: (4, 4) rigid transform, optical frame to world. stamp_ns: simulation time.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    intrinsics: PinholeIntrinsics
    cam2world: np.ndarray
    stamp_ns: int

    def __post_init__(self) -> None:
        height, width = self.intrinsics.height_px, self.intrinsics.width_px
        if self.rgb.shape != (height, width, 3) or self.rgb.dtype != np.uint8:
            raise ValueError(f"rgb: expected ({height}, {width}, 3) uint8, got {self.rgb.shape} {self.rgb.dtype}")
        if self.depth_m.shape != (height, width) or self.depth_m.dtype != np.float32:
            raise ValueError(
                f"depth_m: expected ({height}, {width}) float32 metres, got {self.depth_m.shape} {self.depth_m.dtype}"
            )
        if self.cam2world.shape != (4, 4) or not np.all(np.isfinite(self.cam2world)):
            raise ValueError("cam2world: expected a finite 4x4 transform")

    @classmethod
    def from_arrays(
        cls,
        rgb: np.ndarray,
        depth: np.ndarray,
        intrinsics: PinholeIntrinsics,
        cam2world: np.ndarray,
        stamp_ns: int,
    ) -> RgbdFrame:
        """Build a frame from a decoded RGB image and a depth image in uint16 mm or float m."""
        return cls(
            rgb=np.ascontiguousarray(rgb, dtype=np.uint8),
            depth_m=np.ascontiguousarray(depth_to_metres(depth)),
            intrinsics=intrinsics,
            cam2world=np.asarray(cam2world, dtype=np.float64),
            stamp_ns=int(stamp_ns),
        )

    @property
    def camera_position_m(self) -> np.ndarray:
        """(3,) camera centre in the world frame."""
        return self.cam2world[:3, 3].copy()

    def touches_border(self, points_m: np.ndarray, margin_px: float = 2.0) -> bool:
        """True when any of (N, 3) world points projects within ``margin_px`` of the image
        border: the thing they belong to is probably cut off by the image edge."""
        world2cam = np.linalg.inv(self.cam2world)
        camera = np.asarray(points_m, dtype=np.float64) @ world2cam[:3, :3].T + world2cam[:3, 3]
        z = np.maximum(camera[:, 2], 1e-9)
        k = self.intrinsics
        u = k.fx_px * camera[:, 0] / z + k.cx_px
        v = k.fy_px * camera[:, 1] / z + k.cy_px
        near_edge = (
            (u < margin_px) | (u > k.width_px - 1 - margin_px) | (v < margin_px) | (v > k.height_px - 1 - margin_px)
        )
        return bool(near_edge.any())
