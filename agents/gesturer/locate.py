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


ALTERNATIVE_MARGIN = 6.0
"""A further proposal of a class counts as a hypothesis when it clears the class threshold and
scores within this of the class's best (log-odds): look-alikes score within about 5 of the
target (measured on similar-colour scenes), far weaker proposals are not objects."""
SEPARATION_M = 0.15
"""A further proposal localized within this of an object already kept is that object."""


@dataclass(frozen=True)
class SeenObject:
    """One detected object: its symbol, world centroid (3,) in metres, detector score,
    ``margin`` above the class threshold (log-odds) and ``shape``, its HOG (DPM) score.
    ``alternative``: not the class's best proposal but a further one above threshold at
    another place (a look-alike or the target)."""

    symbol: str
    centroid_m: np.ndarray
    score: float
    margin: float = 0.0
    alternative: bool = False
    shape: float = 0.0


def decode_frame(frame: CameraFrame) -> DecodedFrame:
    """The RGB image, intrinsics and camera pose of a wire CameraFrame, by the protocol's one
    decoder (protocol/frames.py: the frame's own K, P-2.6); FrameError if unusable."""
    decoded = decode_camera_frame(frame)
    return DecodedFrame(decoded.rgb, decoded.camera_matrix, decoded.cam2world, decoded.stamp_ns)


def seen_objects(frame: DecodedFrame, models: dict[str, ClassModel], alternatives: bool = True) -> list[SeenObject]:
    """Every known object the detector finds in the frame, localized on the floor (Sec. IV-A):
    each class's best detection and, with ``alternatives``, its further proposals above the
    threshold within ``ALTERNATIVE_MARGIN`` of the best, at places (``SEPARATION_M``) where no
    other object was found: the objects that look like it (agents/gesturer/memory.py).

    A detection whose box does not meet the floor in front of the camera is dropped.
    """
    result = detect(frame.rgb, models)
    found: list[SeenObject] = []
    for symbol, detection in sorted(result.best.items()):
        centroid = _floor_centroid(frame, models[symbol], detection.box_px)
        if centroid is not None:
            found.append(
                SeenObject(
                    symbol,
                    centroid,
                    detection.score,
                    detection.score - models[symbol].threshold,
                    False,
                    detection.dpm_score,
                )
            )
    if not alternatives:
        return found
    extra: list[SeenObject] = []
    for symbol, detection in sorted(result.best.items()):
        model = models[symbol]
        for proposal in result.proposals[symbol][1:]:
            if not proposal.above_threshold or proposal.score < detection.score - ALTERNATIVE_MARGIN:
                continue
            centroid = _floor_centroid(frame, model, proposal.box_px)
            if centroid is None or any(
                float(np.hypot(*(o.centroid_m[:2] - centroid[:2]))) <= SEPARATION_M for o in found + extra
            ):
                continue
            extra.append(
                SeenObject(symbol, centroid, proposal.score, proposal.score - model.threshold, True, proposal.dpm_score)
            )
    return found + extra


def _floor_centroid(frame: DecodedFrame, model: ClassModel, box_px: tuple[float, float, float, float]):
    """The object's centroid (3,) on the floor from its box, None when the box does not meet
    the floor in front of the camera."""
    try:
        return localize_box(box_px, model.height_m, frame.camera_matrix, frame.cam2world).centroid_m
    except LocalizationError:
        return None


def sighting_of(objects: Sequence[SeenObject], symbol: str) -> Sighting | None:
    """The policy's Sighting of ``symbol`` among ``objects`` (all of them obstacles and
    distractors, look-alikes included), its target the class's best detection, or None when
    the target was not detected."""
    best = [i for i, o in enumerate(objects) if o.symbol == symbol and not o.alternative]
    if not best:
        return None
    return Sighting(np.array([o.centroid_m for o in objects], dtype=np.float64).reshape(-1, 3), best[0])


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
