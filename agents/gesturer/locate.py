"""What the GA saw and where it stood: camera frame -> Sighting, positioning readings -> pose.

Pure (numpy, OpenCV, scipy, the detector library): the node hands in the decoded wire
messages and gets back the policy's ``Sighting`` and ``PlanarPose``. Never ground truth: the
objects come from the detector, the GA's own pose from the noisy positioning system.

Frames: world (z up, floor z = 0); the camera optical frame is OpenCV's (x right, y down,
z forward) and ``cam2world`` maps it into the world (what the CameraFrame carries, P-2.6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agents.gesturer.perception.detector import detect
from agents.gesturer.perception.localization import LocalizationError, localize_box
from agents.gesturer.perception.model import ClassModel
from agents.gesturer.policy_types import Sighting
from protocol.frames import FrameError, decode_camera_frame
from protocol.messages import CameraFrame, PositioningPose
from protocol.messages.geometry import PlanarPose

__all__ = ["DecodedFrame", "FrameError", "SeenObject", "average_pose", "decode_frame", "seen_objects", "sighting_of"]


@dataclass(frozen=True)
class DecodedFrame:
    """``rgb`` (H, W, 3) uint8; ``camera_matrix`` (3, 3) pixels; ``cam2world`` (4, 4); ``stamp_ns``."""

    rgb: np.ndarray
    camera_matrix: np.ndarray
    cam2world: np.ndarray
    stamp_ns: int


@dataclass(frozen=True)
class SeenObject:
    """One detected object: its symbol, world centroid (3,) in metres and detector score."""

    symbol: str
    centroid_m: np.ndarray
    score: float


def decode_frame(frame: CameraFrame) -> DecodedFrame:
    """The RGB image, intrinsics and camera pose of a wire CameraFrame, by the protocol's one
    decoder (protocol/frames.py: the frame's own K, P-2.6); FrameError if unusable."""
    decoded = decode_camera_frame(frame)
    return DecodedFrame(decoded.rgb, decoded.camera_matrix, decoded.cam2world, decoded.stamp_ns)


def seen_objects(frame: DecodedFrame, models: dict[str, ClassModel]) -> list[SeenObject]:
    """Every known object the detector finds in the frame, localized on the floor (Sec. IV-A).

    A detection whose box does not meet the floor in front of the camera is dropped.
    """
    result = detect(frame.rgb, models)
    found: list[SeenObject] = []
    for symbol, detection in sorted(result.best.items()):
        try:
            estimate = localize_box(detection.box_px, models[symbol].height_m, frame.camera_matrix, frame.cam2world)
        except LocalizationError:
            continue
        found.append(SeenObject(symbol, estimate.centroid_m, detection.score))
    return found


def sighting_of(objects: Sequence[SeenObject], symbol: str) -> Sighting | None:
    """The policy's Sighting of ``symbol`` among ``objects`` (all of them obstacles and
    distractors), or None when the target was not detected."""
    symbols = [o.symbol for o in objects]
    if symbol not in symbols:
        return None
    return Sighting(np.array([o.centroid_m for o in objects], dtype=np.float64).reshape(-1, 3), symbols.index(symbol))


def average_pose(readings: Sequence[PositioningPose]) -> PlanarPose:
    """Mean of positioning readings taken while standing still: arithmetic in x and y,
    circular in yaw. Averaging n independent readings divides the noise sigma by sqrt(n),
    and the yaw error goes straight into the pointing direction."""
    if not readings:
        raise ValueError("average_pose: no positioning readings")
    xs = [r.pose.x_m for r in readings]
    ys = [r.pose.y_m for r in readings]
    yaw = math.atan2(sum(math.sin(r.pose.yaw_rad) for r in readings), sum(math.cos(r.pose.yaw_rad) for r in readings))
    return PlanarPose(x_m=float(np.mean(xs)), y_m=float(np.mean(ys)), yaw_rad=yaw)
