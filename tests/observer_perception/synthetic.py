"""A tiny numpy ray caster for synthetic RGB-D frames of boxes on a floor, with a box-built
NAO-like gesturer. It exists so the perception tests see real occlusion (an arm behind the
torso is simply not in the image) without the simulator. Not a renderer for anything else.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame

FLOOR_RGB = np.array([150, 150, 150], dtype=np.float64)


@dataclass(frozen=True)
class Box:
    """An oriented box: centre (3,), rotation (3, 3) box-to-world, half sizes (3,), colour 0..255."""

    centre_m: np.ndarray
    rotation: np.ndarray
    half_m: np.ndarray
    rgb: np.ndarray


def axis_box(centre, size, rgb) -> Box:
    return Box(np.asarray(centre, float), np.eye(3), 0.5 * np.asarray(size, float), np.asarray(rgb, float))


def segment_box(start, end, thickness_m, rgb) -> Box:
    """A box of square cross-section from ``start`` to ``end`` (an arm)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    axis = end - start
    length = np.linalg.norm(axis)
    x = axis / length
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    rotation = np.stack([x, y, z], axis=1)
    half = np.array([0.5 * length, 0.5 * thickness_m, 0.5 * thickness_m])
    return Box(0.5 * (start + end), rotation, half, np.asarray(rgb, float))


def look_at(eye_m, target_m) -> np.ndarray:
    """cam2world of an optical frame (x right, y down, z forward) at eye looking at target."""
    eye, target = np.asarray(eye_m, float), np.asarray(target_m, float)
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    cam2world = np.eye(4)
    cam2world[:3, :3] = np.stack([right, down, forward], axis=1)
    cam2world[:3, 3] = eye
    return cam2world


def render(
    boxes: list[Box],
    cam2world: np.ndarray,
    intrinsics: PinholeIntrinsics,
    rng: np.random.Generator | None = None,
    brightness: float = 1.0,
    stamp_ns: int = 0,
) -> RgbdFrame:
    """Ray-cast the boxes and the floor z = 0; Kinect-like depth noise when ``rng`` is given."""
    h, w = intrinsics.height_px, intrinsics.width_px
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    rays_cam = np.stack(
        [(u - intrinsics.cx_px) / intrinsics.fx_px, (v - intrinsics.cy_px) / intrinsics.fy_px, np.ones_like(u)], -1
    ).reshape(-1, 3)
    directions = rays_cam @ cam2world[:3, :3].T  # t along these is depth along the optical axis
    origin = cam2world[:3, 3]
    depth = np.full(directions.shape[0], np.inf)
    colour = np.zeros((directions.shape[0], 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = -origin[2] / directions[:, 2]
    floor_hit = np.isfinite(t_floor) & (t_floor > 0)
    depth[floor_hit] = t_floor[floor_hit]
    colour[floor_hit] = FLOOR_RGB
    for box in boxes:
        o = (origin - box.centre_m) @ box.rotation
        d = directions @ box.rotation
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-box.half_m - o) / d
            t2 = (box.half_m - o) / d
        t_near = np.nanmax(np.minimum(t1, t2), axis=1)
        t_far = np.nanmin(np.maximum(t1, t2), axis=1)
        hit = (t_far >= t_near) & (t_near > 0) & (t_near < depth)
        depth[hit] = t_near[hit]
        colour[hit] = box.rgb
    depth = depth.reshape(h, w)
    if rng is not None:
        sigma = 0.0012 + 0.0019 * (np.clip(depth, 0.4, 10.0) - 0.4) ** 2
        depth = depth + rng.normal(0.0, 1.0, depth.shape) * np.where(np.isfinite(depth), sigma, 0.0)
    depth[~np.isfinite(depth)] = 0.0
    rgb = np.clip(colour.reshape(h, w, 3) * brightness, 0, 255).astype(np.uint8)
    return RgbdFrame.from_arrays(rgb, depth.astype(np.float32), intrinsics, cam2world, stamp_ns)


SHOULDER_HEIGHT_M = 0.45
SHOULDER_OFFSET_M = 0.15
ARM_LENGTH_M = 0.22


def shoulder_m(x_m: float, y_m: float, yaw_rad: float, arm: str) -> np.ndarray:
    side = -1.0 if arm == "right" else 1.0
    lateral = np.array([-np.sin(yaw_rad), np.cos(yaw_rad)]) * SHOULDER_OFFSET_M * side
    return np.array([x_m + lateral[0], y_m + lateral[1], SHOULDER_HEIGHT_M])


def gesturer_boxes(x_m: float, y_m: float, yaw_rad: float, arm: str | None, target_m=None) -> list[Box]:
    """A NAO-sized gesturer of boxes at (x, y) facing yaw; ``arm`` points at ``target_m``,
    the other arm (or both, when ``arm`` is None) hangs at the side."""
    rotation = np.array([[np.cos(yaw_rad), -np.sin(yaw_rad), 0], [np.sin(yaw_rad), np.cos(yaw_rad), 0], [0, 0, 1]])

    def body(centre, size, rgb):
        return Box(
            np.array([x_m, y_m, 0.0]) + rotation @ np.asarray(centre, float),
            rotation,
            0.5 * np.asarray(size, float),
            np.asarray(rgb, float),
        )

    boxes = [
        body([0, 0, 0.11], [0.10, 0.16, 0.22], [200, 200, 205]),
        body([0, 0, 0.36], [0.16, 0.24, 0.28], [230, 230, 235]),
        body([0, 0, 0.56], [0.12, 0.12, 0.12], [220, 220, 225]),
    ]
    for side in ("right", "left"):
        shoulder = shoulder_m(x_m, y_m, yaw_rad, side)
        if side == arm:
            direction = np.asarray(target_m, float) - shoulder
            hand = shoulder + ARM_LENGTH_M * direction / np.linalg.norm(direction)
        else:
            hand = shoulder - np.array([0.0, 0.0, ARM_LENGTH_M])
        boxes.append(segment_box(shoulder, hand, 0.045, [90, 90, 95]))
    return boxes
