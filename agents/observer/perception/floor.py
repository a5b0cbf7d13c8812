"""Floor removal: the known floor plane, refined by RANSAC on the points near it.

The world frame has the floor at z = 0, but a camera pose from the positioning system is a
few centimetres and degrees off, so the floor in the cloud is tilted and offset a little.
RANSAC on the points within a band of the known plane finds the floor as this cloud sees it;
a refinement that strays too far from the prior is rejected and the prior is used, so a large
flat object can never be mistaken for the floor.

The RANSAC is written here (vectorized numpy, all hypotheses scored in one matrix product)
rather than taken from open3d: open3d's `segment_plane` runs its iterations on parallel
threads and gives different planes from the same seed, and both the tests and the
calibration experiment must be reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.observer.perception.cloud import ColouredCloud


@dataclass(frozen=True)
class FloorPlane:
    """Plane n . p + offset_m = 0 with unit normal n pointing up (into the free space)."""

    normal: np.ndarray
    offset_m: float
    inlier_count: int = 0
    refined: bool = False

    @classmethod
    def world_floor(cls) -> FloorPlane:
        """The known floor z = 0 of the world frame."""
        return cls(np.array([0.0, 0.0, 1.0]), 0.0)

    def height_m(self, points_m: np.ndarray) -> np.ndarray:
        """(N,) signed height of (N, 3) points above the plane."""
        return points_m @ self.normal + self.offset_m


@dataclass(frozen=True)
class FloorParams:
    """band_m: how far from the prior plane floor points may lie; inlier_m: RANSAC distance;
    clearance_m: points lower than this above the floor are removed; max_tilt_rad and
    max_shift_m: how far a refinement may move from the prior before it is rejected."""

    band_m: float = 0.05
    inlier_m: float = 0.008
    clearance_m: float = 0.015
    max_tilt_rad: float = np.deg2rad(8.0)
    max_shift_m: float = 0.04
    ransac_iterations: int = 40
    max_ransac_points: int = 1500
    min_inliers: int = 50


def refine_floor(cloud: ColouredCloud, prior: FloorPlane, params: FloorParams, rng: np.random.Generator) -> FloorPlane:
    """RANSAC plane on the points near ``prior``, refitted by least squares on its inliers;
    the prior itself when there are too few points or the result strays from it."""
    near = np.abs(prior.height_m(cloud.points_m)) < params.band_m
    candidates = cloud.points_m[near]
    if candidates.shape[0] < params.min_inliers:
        return prior
    if candidates.shape[0] > params.max_ransac_points:
        candidates = candidates[rng.choice(candidates.shape[0], params.max_ransac_points, replace=False)]
    model = _ransac_plane(candidates, params.inlier_m, params.ransac_iterations, rng)
    if model is None:
        return prior
    normal, offset, inliers = model
    if inliers.sum() < params.min_inliers:
        return prior
    if normal @ prior.normal < 0.0:
        normal, offset = -normal, -offset
    tilt = float(np.arccos(np.clip(normal @ prior.normal, -1.0, 1.0)))
    # The inliers' centre lies on the refined plane; its height above the prior is the shift.
    centre = candidates[inliers].mean(axis=0)
    shift = abs(float(prior.height_m(centre[None, :])[0]))
    if tilt > params.max_tilt_rad or shift > params.max_shift_m:
        return prior
    return FloorPlane(normal, offset, inlier_count=int(inliers.sum()), refined=True)


def _ransac_plane(
    points_m: np.ndarray, inlier_m: float, iterations: int, rng: np.random.Generator
) -> tuple[np.ndarray, float, np.ndarray] | None:
    """Best of ``iterations`` three-point planes by inlier count, then a least-squares refit
    (smallest singular vector) on its inliers. Returns (unit normal, offset, inlier mask)."""
    triples = points_m[rng.integers(0, points_m.shape[0], size=(iterations, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    usable = lengths > 1e-9
    if not usable.any():
        return None
    normals = normals[usable] / lengths[usable, None]
    offsets = -np.einsum("ij,ij->i", normals, triples[usable, 0])
    counts = (np.abs(points_m @ normals.T + offsets) < inlier_m).sum(axis=0)
    best = int(np.argmax(counts))
    inliers = np.abs(points_m @ normals[best] + offsets[best]) < inlier_m
    centre = points_m[inliers].mean(axis=0)
    _, _, vt = np.linalg.svd(points_m[inliers] - centre, full_matrices=False)
    normal = vt[-1]
    offset = -float(normal @ centre)
    return normal, offset, np.abs(points_m @ normal + offset) < inlier_m


def remove_floor(cloud: ColouredCloud, plane: FloorPlane, clearance_m: float) -> ColouredCloud:
    """Keep only the points higher than ``clearance_m`` above the plane."""
    return cloud.subset(plane.height_m(cloud.points_m) > clearance_m)
