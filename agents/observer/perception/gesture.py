"""Pointing-gesture detection by temporal differencing on the GA's body (paper Sec. V-A).

The observer is told when the gesture starts (GestureStart), so it holds a reference cloud
from before the arm moved. During the gesture, the points of the GA's body that have no
reference point near them (a KD-tree query) are what appeared: the raised arm. The largest
connected group of them is fitted with a 3-D line by PCA (one round of trimming of points
far from the line, then a refit), oriented from the shoulder end to the hand end, and the
pointing ray starts at the hand.

It reports "no gesture seen" with a reason whenever the evidence is too thin (GA not in view,
too few arm points, arm too short or not straight); it never guesses a direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy.spatial import cKDTree

from agents.observer.perception.cloud import ColouredCloud
from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame
from agents.observer.perception.segmentation import Segmentation, cluster_labels
from protocol.messages.geometry import PlanarPose


@dataclass(frozen=True)
class GestureParams:
    """appear_distance_m: a point is new if no reference point is this close (above the depth
    noise at gesture distances). arm_tolerance_m / arm_min_points: Euclidean clustering of the new points.
    A gesture is seen when the arm has at least min_arm_points, its length along the line is
    at least min_arm_length_m and its linearity (1 - sqrt(l2 / l1) of the PCA eigenvalues)
    at least min_linearity. line_inlier_m: trimming distance before the refit.
    disocclusion_margin_m: a new point this far behind the reference depth was uncovered, not
    added. min_radial_step_m: ends closer than this in distance from the GA's axis are told
    apart by height instead.
    hand_trim_m: the last stretch of the arm before the hand left out of the direction's
    refit: a fingertip is rounded (a capsule's cap on the simulated gesturer, a hand on a real
    one) and its visible surface curves back onto the arm's axis, which tilts a line through
    all the seen points away from the camera; on 583 recorded gestures of four campaigns the
    median error against the true arm fell from 4.6-5.9 to 2.8-3.8 deg with 2 cm left out
    (docs/observer.md, "Pointing ray"). expected_arm_length_m and full_confidence_points scale
    the confidence."""

    appear_distance_m: float = 0.025
    arm_tolerance_m: float = 0.03
    arm_min_points: int = 4
    min_arm_points: int = 12
    min_arm_length_m: float = 0.08
    min_linearity: float = 0.6
    line_inlier_m: float = 0.02
    expected_arm_length_m: float = 0.2
    full_confidence_points: int = 40
    min_radial_step_m: float = 0.02
    disocclusion_margin_m: float = 0.02
    hand_trim_m: float = 0.02


class GestureFailure(str, Enum):
    """Why no gesture was seen."""

    GA_NOT_IN_VIEW = "ga_not_in_view"
    ARM_NOT_SEEN = "arm_not_seen"
    ARM_TOO_SHORT = "arm_too_short"
    ARM_NOT_STRAIGHT = "arm_not_straight"


@dataclass(frozen=True)
class PointingRay:
    """The pointing ray in the world frame: from the hand end of the arm along ``direction``
    (unit, shoulder to hand). ``shoulder_end_m`` is the other end of the seen arm segment."""

    origin_m: np.ndarray
    direction: np.ndarray
    shoulder_end_m: np.ndarray

    def angles_to_rad(self, points_m: np.ndarray) -> np.ndarray:
        """(M,) angle between the ray and the direction from its origin to each of (M, 3) points."""
        offsets = np.asarray(points_m, dtype=np.float64).reshape(-1, 3) - self.origin_m
        norms = np.linalg.norm(offsets, axis=1)
        cosines = (offsets @ self.direction) / np.maximum(norms, 1e-12)
        return np.arccos(np.clip(cosines, -1.0, 1.0))


@dataclass(frozen=True)
class GestureReference:
    """What the observer saw before the arm moved.

    points_m: (N, 3) above-floor points of the pre-gesture frames (world), with a KD-tree.
    depth_m: (H, W) nearest depth seen at each pixel before (0 = never), with the intrinsics
    and world2cam of those frames, to tell disocclusion from appearance: where the arm was
    hanging in front of the torso, the torso behind it is new to the KD-tree too, but it lies
    behind what that pixel showed before, so it cannot be the arm.
    """

    points_m: np.ndarray
    tree: cKDTree
    depth_m: np.ndarray
    intrinsics: PinholeIntrinsics
    world2cam: np.ndarray
    stamp_ns: int
    ga_in_view: bool

    @classmethod
    def from_frames(cls, frames: list[RgbdFrame], segmentations: list[Segmentation]) -> GestureReference:
        """The union of several pre-gesture frames (more frames, fewer noise 'appearances')."""
        if not frames or len(frames) != len(segmentations):
            raise ValueError("gesture reference: need one segmentation per pre-gesture frame, at least one")
        points = ColouredCloud.concatenate([s.above_floor for s in segmentations]).points_m
        ga_in_view = any(s.ga_body is not None for s in segmentations)
        # An empty reference still needs a tree; one point far away makes everything "new".
        tree = cKDTree(points if len(points) else np.full((1, 3), 1e9))
        depths = np.stack([f.depth_m for f in frames])
        nearest = np.where(depths > 0, depths, np.inf).min(axis=0)
        nearest[~np.isfinite(nearest)] = 0.0
        world2cam = np.linalg.inv(frames[0].cam2world)
        return cls(points, tree, nearest, frames[0].intrinsics, world2cam, frames[-1].stamp_ns, ga_in_view)

    def disoccluded(self, points_m: np.ndarray, margin_m: float) -> np.ndarray:
        """(N,) mask of points lying more than ``margin_m`` behind the reference depth."""
        camera = points_m @ self.world2cam[:3, :3].T + self.world2cam[:3, 3]
        z = camera[:, 2]
        k = self.intrinsics
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.rint(k.fx_px * camera[:, 0] / z + k.cx_px)
            v = np.rint(k.fy_px * camera[:, 1] / z + k.cy_px)
        inside = (z > 0) & (u >= 0) & (u < k.width_px) & (v >= 0) & (v < k.height_px)
        before = np.zeros(points_m.shape[0])
        before[inside] = self.depth_m[v[inside].astype(int), u[inside].astype(int)]
        return inside & (before > 0) & (z > before + margin_m)


@dataclass(frozen=True)
class GestureDetection:
    """Result on one frame. When ``seen`` is False, ``failure`` says why and ``ray`` is None.
    confidence in [0, 1] grows with arm points, arm length and straightness (a score, not a
    calibrated probability; the calibrated model of success is the observer's GP)."""

    seen: bool
    ray: PointingRay | None
    confidence: float
    failure: GestureFailure | None
    arm_points_m: np.ndarray
    arm_length_m: float
    linearity: float
    stamp_ns: int


def appeared_points(reference: GestureReference, points_m: np.ndarray, distance_m: float) -> np.ndarray:
    """(N,) mask of the points with no reference point within ``distance_m``."""
    if points_m.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    nearest, _ = reference.tree.query(points_m, k=1, distance_upper_bound=distance_m)
    return ~np.isfinite(nearest)


def fit_line(points_m: np.ndarray, inlier_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """PCA line through (K, 3) points, refitted once on the points within ``inlier_m`` of it.

    Returns (centre (3,), unit direction (3,), eigenvalues (3,) descending, inlier mask (K,)).
    """
    keep = np.ones(points_m.shape[0], dtype=bool)
    for _ in range(2):
        chosen = points_m[keep]
        centre = chosen.mean(axis=0)
        _, singular, vt = np.linalg.svd(chosen - centre, full_matrices=False)
        direction = vt[0]
        offsets = points_m - centre
        residual = np.linalg.norm(offsets - np.outer(offsets @ direction, direction), axis=1)
        refined = residual <= inlier_m
        if refined.sum() < 3:
            break
        keep = refined
    eigen = np.zeros(3)
    eigen[: singular.shape[0]] = singular**2 / max(chosen.shape[0], 1)
    return centre, direction, eigen, keep


def detect_pointing(
    reference: GestureReference,
    segmentation: Segmentation,
    ga_pose: PlanarPose,
    params: GestureParams,
    stamp_ns: int,
) -> GestureDetection:
    """Find the pointing arm on one frame taken during the gesture."""

    def failed(failure: GestureFailure, arm: np.ndarray, length: float = 0.0, linearity: float = 0.0):
        return GestureDetection(False, None, 0.0, failure, arm, length, linearity, stamp_ns)

    empty = np.zeros((0, 3))
    body = segmentation.ga_body
    if body is None or not reference.ga_in_view:
        return failed(GestureFailure.GA_NOT_IN_VIEW, empty)
    appeared = appeared_points(reference, body.points_m, params.appear_distance_m)
    appeared &= ~reference.disoccluded(body.points_m, params.disocclusion_margin_m)
    new = body.points_m[appeared]
    if new.shape[0] < params.min_arm_points:
        return failed(GestureFailure.ARM_NOT_SEEN, new)
    labels = cluster_labels(new, params.arm_tolerance_m, params.arm_min_points)
    if labels.max(initial=-1) < 0:
        return failed(GestureFailure.ARM_NOT_SEEN, empty)
    arm = new[labels == 0]
    if arm.shape[0] < params.min_arm_points:
        return failed(GestureFailure.ARM_NOT_SEEN, arm)
    centre, direction, eigen, inliers = fit_line(arm, params.line_inlier_m)
    along = (arm[inliers] - centre) @ direction
    length = float(np.ptp(along))
    linearity = float(1.0 - np.sqrt(eigen[1] / eigen[0])) if eigen[0] > 0 else 0.0
    if length < params.min_arm_length_m:
        return failed(GestureFailure.ARM_TOO_SHORT, arm, length, linearity)
    if linearity < params.min_linearity:
        return failed(GestureFailure.ARM_NOT_STRAIGHT, arm, length, linearity)
    end_a = centre + along.min() * direction
    end_b = centre + along.max() * direction
    ga_xy_m = np.array([ga_pose.x_m, ga_pose.y_m])
    radial_a = np.linalg.norm(end_a[:2] - ga_xy_m)
    radial_b = np.linalg.norm(end_b[:2] - ga_xy_m)
    # The hand is the end farther out from the GA's vertical axis; when the arm points almost
    # straight down both ends are equally far out, and the hand is the lower end (the GA
    # points at objects on the floor).
    if abs(radial_b - radial_a) >= params.min_radial_step_m:
        hand_is_b = radial_b > radial_a
    else:
        hand_is_b = end_b[2] < end_a[2]
    hand, shoulder = (end_b, end_a) if hand_is_b else (end_a, end_b)
    pointing = _direction_without_the_hand(arm[inliers], hand, shoulder, params)
    confidence = (
        linearity
        * min(1.0, length / params.expected_arm_length_m)
        * min(1.0, arm.shape[0] / params.full_confidence_points)
    )
    ray = PointingRay(origin_m=hand, direction=pointing, shoulder_end_m=shoulder)
    return GestureDetection(True, ray, float(confidence), None, arm, length, linearity, stamp_ns)


def _direction_without_the_hand(
    arm_m: np.ndarray, hand_m: np.ndarray, shoulder_m: np.ndarray, params: GestureParams
) -> np.ndarray:
    """Unit direction shoulder to hand of the line refitted on the (K, 3) arm inliers farther
    than ``params.hand_trim_m`` from the hand along the arm; the whole arm's when fewer than
    ``params.min_arm_points`` remain."""
    axis = (hand_m - shoulder_m) / np.linalg.norm(hand_m - shoulder_m)
    if params.hand_trim_m <= 0.0:
        return axis
    kept = arm_m[(hand_m - arm_m) @ axis >= params.hand_trim_m]
    if kept.shape[0] < params.min_arm_points:
        return axis
    _, _, vt = np.linalg.svd(kept - kept.mean(axis=0), full_matrices=False)
    return vt[0] if vt[0] @ axis >= 0.0 else -vt[0]
