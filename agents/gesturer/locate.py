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

from agents.gesturer.perception.detector import Detection as ProposalDetection
from agents.gesturer.perception.detector import detect
from agents.gesturer.perception.localization import LocalizationError, localize_box
from agents.gesturer.perception.model import ClassModel
from agents.gesturer.policy_types import Sighting
from protocol.frames import FrameError, decode_camera_frame
from protocol.messages import CameraFrame, PositioningPose
from protocol.messages.geometry import PlanarPose

__all__ = [
    "DecodedFrame",
    "FrameError",
    "SeenObject",
    "average_pose",
    "decode_frame",
    "floor_centroid",
    "seen_objects",
    "shape_choice",
    "sighting_of",
]


@dataclass(frozen=True)
class DecodedFrame:
    """``rgb`` (H, W, 3) uint8; ``camera_matrix`` (3, 3) pixels; ``cam2world`` (4, 4); ``stamp_ns``."""

    rgb: np.ndarray
    camera_matrix: np.ndarray
    cam2world: np.ndarray
    stamp_ns: int


@dataclass(frozen=True)
class SeenObject:
    """One detected object: its symbol, world centroid (3,) in metres, detector score and
    ``shape``, the score that ranked it by shape (``Detection.ranking_shape``).
    ``alternative``: not the class's detection but a further proposal of the class above its
    threshold at another place (a look-alike, or the object itself when the detection fell
    on a look-alike)."""

    symbol: str
    centroid_m: np.ndarray
    score: float
    shape: float = 0.0
    alternative: bool = False
    look_alike: bool = False
    """The class's shape stage judged it more likely a look-alike than the class's object
    (log-odds below 0); False for a class without a shape stage."""


SEPARATION_M = 0.15
"""A further proposal localized within this of an object already kept is that object."""


def decode_frame(frame: CameraFrame) -> DecodedFrame:
    """The RGB image, intrinsics and camera pose of a wire CameraFrame, by the protocol's one
    decoder (protocol/frames.py: the frame's own K, P-2.6); FrameError if unusable."""
    decoded = decode_camera_frame(frame)
    return DecodedFrame(decoded.rgb, decoded.camera_matrix, decoded.cam2world, decoded.stamp_ns)


def seen_objects(frame: DecodedFrame, models: dict[str, ClassModel]) -> list[SeenObject]:
    """Every known object the detector finds in the frame, localized on the floor (Sec. IV-A).

    Per class, the detection is ``shape_choice`` among the class's proposals: the final
    (colour-stage) score says which proposals are the class's objects, their shape score
    (``Detection.ranking_shape``) which of them is the class's shape. The class's further
    proposals above threshold follow as ``alternative`` objects, each at a place
    (``SEPARATION_M``) where nothing else was found: the objects that look like it, for the
    memory to weigh (agents/gesturer/memory.py); ``look_alike`` says which ones the shape
    stage took for look-alikes. A
    proposal whose box does not meet the floor in front of the camera is dropped.
    """
    result = detect(frame.rgb, models)
    found: list[SeenObject] = []
    for symbol in sorted(result.best):
        detection = shape_choice(result.proposals[symbol])
        centroid = floor_centroid(frame, models[symbol], detection.box_px)
        if centroid is not None:
            found.append(
                SeenObject(symbol, centroid, detection.score, detection.ranking_shape, look_alike=_doubted(detection))
            )
    extra: list[SeenObject] = []
    for symbol in sorted(result.best):
        for proposal in result.proposals[symbol]:
            if not proposal.above_threshold:
                continue
            centroid = floor_centroid(frame, models[symbol], proposal.box_px)
            if centroid is None or any(
                float(np.hypot(*(o.centroid_m[:2] - centroid[:2]))) <= SEPARATION_M for o in found + extra
            ):
                continue
            extra.append(
                SeenObject(
                    symbol,
                    centroid,
                    proposal.score,
                    proposal.ranking_shape,
                    alternative=True,
                    look_alike=_doubted(proposal),
                )
            )
    return found + extra


def _doubted(detection: ProposalDetection) -> bool:
    """The class's shape stage found the proposal more likely a look-alike than the object."""
    return detection.shape_log_odds is not None and detection.shape_log_odds < 0.0


def floor_centroid(frame: DecodedFrame, model: ClassModel, box_px: tuple[float, float, float, float]):
    """The object's centroid (3,) on the floor from its box; None when the box does not meet
    the floor in front of the camera."""
    try:
        return localize_box(box_px, model.height_m, frame.camera_matrix, frame.cam2world).centroid_m
    except LocalizationError:
        return None


def shape_choice(proposals: Sequence[ProposalDetection]) -> ProposalDetection:
    """The proposal above its class's threshold with the best shape score (the shape stage's
    when the class has one, agents/gesturer/perception/shape_stage.py; else the HOG (DPM) score).

    Why: the colour stage clears objects coloured like the class (look-alikes: a blue box next
    to the blue mug) as surely as the object itself, and then ranks them by colour, which is a
    coin toss between them; the HOG score ranks the class's shape first far more often. Measured
    offline on similar-colour seeds 0 to 11 (190 views at 0.8 to 2.3 m from the target, the
    shipped models, truth only to label the boxes): the best final score lay on the target in
    111 views, the best HOG score among the proposals above threshold in 156. The HOG score
    still put a look-alike first in 31 % of the mug's views on the bench's similar-colour
    layouts; the shape stage, in 12.5 % (docs/perception.md). Raises ValueError when no
    proposal is above threshold.
    """
    above = [p for p in proposals if p.above_threshold]
    if not above:
        raise ValueError("shape_choice: no proposal above the threshold")
    return max(above, key=lambda p: p.ranking_shape)


def sighting_of(objects: Sequence[SeenObject], symbol: str) -> Sighting | None:
    """The policy's Sighting of ``symbol`` among ``objects`` (all of them obstacles and
    distractors, look-alikes included), its target the class's detection, or None when the
    target was not detected."""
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
