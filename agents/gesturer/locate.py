"""What the GA saw and where it stood: camera frame -> Sighting, positioning readings -> pose.

Pure (numpy, OpenCV, scipy, the detector library): the node hands in the decoded wire
messages and gets back the policy's ``Sighting`` and ``BasePose``. Never ground truth: the
objects come from the detector, the GA's own pose from the noisy positioning system.

Frames: world (z up, floor z = 0); the camera optical frame is OpenCV's (x right, y down,
z forward) and ``cam2world`` maps it into the world (what the CameraFrame carries, P-2.6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from agents.gesturer.ik import BasePose
from agents.gesturer.perception.detector import detect
from agents.gesturer.perception.localization import LocalizationError, localize_box
from agents.gesturer.perception.model import ClassModel
from agents.gesturer.policy_types import Sighting
from protocol.messages import CameraFrame, PositioningPose


class FrameError(ValueError):
    """A camera frame the GA cannot use (undecodable image, bad calibration)."""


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
    """The RGB image, intrinsics and camera pose of a wire CameraFrame; FrameError if unusable."""
    buffer = np.frombuffer(frame.rgb.data, dtype=np.uint8)
    bgr = cv2.imdecode(buffer, cv2.IMREAD_COLOR) if buffer.size else None
    if bgr is None:
        raise FrameError(f"camera frame: rgb is not a decodable image (format {frame.rgb.format!r})")
    k = np.asarray(frame.calibration.K, dtype=np.float64)
    if k.shape != (9,) or not np.all(np.isfinite(k)) or k[0] <= 0 or k[4] <= 0:
        raise FrameError("camera frame: calibration.K must be 9 finite numbers with positive focal lengths")
    pose = frame.cam2world
    quaternion = np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w])
    if not np.linalg.norm(quaternion) > 0:
        raise FrameError("camera frame: cam2world orientation is a zero quaternion")
    cam2world = np.eye(4)
    cam2world[:3, :3] = Rotation.from_quat(quaternion).as_matrix()
    cam2world[:3, 3] = (pose.position.x, pose.position.y, pose.position.z)
    return DecodedFrame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), k.reshape(3, 3), cam2world, frame.header.stamp_ns)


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


def average_pose(readings: Sequence[PositioningPose]) -> BasePose:
    """Mean of positioning readings taken while standing still: arithmetic in x and y,
    circular in yaw. Averaging n independent readings divides the noise sigma by sqrt(n),
    and the yaw error goes straight into the pointing direction."""
    if not readings:
        raise ValueError("average_pose: no positioning readings")
    xs = [r.pose.x_m for r in readings]
    ys = [r.pose.y_m for r in readings]
    yaw = math.atan2(sum(math.sin(r.pose.yaw_rad) for r in readings), sum(math.cos(r.pose.yaw_rad) for r in readings))
    return BasePose(float(np.mean(xs)), float(np.mean(ys)), yaw)
