"""Coloured point clouds in the world frame, from RGB-D frames (open3d does the projection).

A `ColouredCloud` holds plain numpy arrays so results are easy to test, slice and publish;
`to_open3d` hands it to open3d where a library algorithm (projection, voxel grid) is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame


@dataclass(frozen=True)
class ColouredCloud:
    """points_m: (N, 3) float64 world coordinates. rgb: (N, 3) float64 colours in [0, 1]."""

    points_m: np.ndarray
    rgb: np.ndarray

    def __post_init__(self) -> None:
        if self.points_m.ndim != 2 or self.points_m.shape[1] != 3:
            raise ValueError(f"points_m: expected (N, 3), got {self.points_m.shape}")
        if self.rgb.shape != self.points_m.shape:
            raise ValueError(f"rgb: expected {self.points_m.shape} like points_m, got {self.rgb.shape}")

    def __len__(self) -> int:
        return int(self.points_m.shape[0])

    @classmethod
    def empty(cls) -> ColouredCloud:
        return cls(np.zeros((0, 3)), np.zeros((0, 3)))

    def subset(self, selector: np.ndarray) -> ColouredCloud:
        """The points picked by a boolean mask or an index array."""
        return ColouredCloud(self.points_m[selector], self.rgb[selector])

    def to_open3d(self) -> o3d.geometry.PointCloud:
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(self.points_m))
        cloud.colors = o3d.utility.Vector3dVector(self.rgb)
        return cloud

    @classmethod
    def from_open3d(cls, cloud: o3d.geometry.PointCloud) -> ColouredCloud:
        points = np.asarray(cloud.points, dtype=np.float64).reshape(-1, 3)
        colours = np.asarray(cloud.colors, dtype=np.float64).reshape(-1, 3)
        if colours.shape != points.shape:
            colours = np.zeros_like(points)
        return cls(points, colours)

    def voxel_down(self, voxel_m: float) -> ColouredCloud:
        """Average the points (and colours) in each voxel of edge ``voxel_m``; 0 keeps all."""
        if voxel_m <= 0.0 or len(self) == 0:
            return self
        return ColouredCloud.from_open3d(self.to_open3d().voxel_down_sample(voxel_m))

    @staticmethod
    def concatenate(clouds: list[ColouredCloud]) -> ColouredCloud:
        if not clouds:
            return ColouredCloud.empty()
        return ColouredCloud(np.concatenate([c.points_m for c in clouds]), np.concatenate([c.rgb for c in clouds]))


def frame_to_cloud(frame: RgbdFrame, min_range_m: float, max_range_m: float, stride_px: int = 1) -> ColouredCloud:
    """Back-project every ``stride_px``-th pixel (in both directions) with depth in
    [min_range_m, max_range_m] into the world.

    Range is depth along the optical axis, as a structured-light sensor reports it. A stride
    of 2 keeps pixel (2i, 2j) and back-projects it exactly (the intrinsics are scaled).
    """
    if not 0.0 <= min_range_m < max_range_m:
        raise ValueError(f"range: need 0 <= min_range_m < max_range_m, got {min_range_m}, {max_range_m}")
    if stride_px < 1:
        raise ValueError(f"stride_px must be at least 1, got {stride_px}")
    depth = np.ascontiguousarray(frame.depth_m[::stride_px, ::stride_px])
    rgb = np.ascontiguousarray(frame.rgb[::stride_px, ::stride_px])
    depth[depth < min_range_m] = 0.0
    k = frame.intrinsics
    scale = 1.0 / stride_px
    height_px, width_px = depth.shape
    intrinsics = PinholeIntrinsics(
        width_px, height_px, k.fx_px * scale, k.fy_px * scale, k.cx_px * scale, k.cy_px * scale
    )
    rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
        # numpy arrays are buffers; numpy's stubs declare __buffer__ only from Python 3.12 on.
        o3d.geometry.Image(rgb),  # pyright: ignore[reportCallIssue, reportArgumentType]
        o3d.geometry.Image(depth),  # pyright: ignore[reportCallIssue, reportArgumentType]
        depth_scale=1.0,
        depth_trunc=max_range_m,
        convert_rgb_to_intensity=False,
    )
    pinhole = o3d.camera.PinholeCameraIntrinsic(
        intrinsics.width_px,
        intrinsics.height_px,
        intrinsics.fx_px,
        intrinsics.fy_px,
        intrinsics.cx_px,
        intrinsics.cy_px,
    )
    world2cam = np.linalg.inv(frame.cam2world)
    cloud = o3d.geometry.PointCloud.create_from_rgbd_image(rgbd, pinhole, world2cam)
    return ColouredCloud.from_open3d(cloud)
