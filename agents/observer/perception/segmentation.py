"""Scene segmentation: floor removed, the rest clustered into object candidates and the
gesturing agent's body.

Clustering is Euclidean cluster extraction (as PCL's): points closer than a tolerance are
connected, and connected components are the clusters, small ones dropped as noise. It is
built from scipy (a KD-tree's radius pairs, then `csgraph.connected_components`), which on
the observer's clouds is about twice as fast as open3d's DBSCAN and gives the same clusters
for this purpose.

Which cluster is the GA is decided from the GA's pose as the positioning system reports it
(never from ground truth): every cluster reaching into a vertical cylinder around that pose
belongs to the GA's body, the arm included as long as it is attached.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from agents.observer.perception.cloud import ColouredCloud
from agents.observer.perception.floor import FloorParams, FloorPlane, refine_floor, remove_floor
from agents.observer.perception.frames import RgbdFrame
from agents.observer.perception.visibility import OCCLUSION_TOLERANCE_M, points_occluded
from protocol.messages.geometry import PlanarPose


@dataclass(frozen=True)
class Cluster:
    """One connected group of above-floor points. points_m, rgb: (K, 3)."""

    points_m: np.ndarray
    rgb: np.ndarray

    @property
    def point_count(self) -> int:
        return int(self.points_m.shape[0])

    @property
    def centroid_m(self) -> np.ndarray:
        return self.points_m.mean(axis=0)

    @property
    def min_corner_m(self) -> np.ndarray:
        return self.points_m.min(axis=0)

    @property
    def max_corner_m(self) -> np.ndarray:
        return self.points_m.max(axis=0)

    @property
    def extent_m(self) -> np.ndarray:
        """(3,) axis-aligned size of the cluster."""
        return self.max_corner_m - self.min_corner_m


@dataclass(frozen=True)
class SegmentationParams:
    """voxel_m: grid the above-floor points are averaged on before clustering.
    cluster_tolerance_m: points closer than this are in one cluster; clusters of fewer than
    cluster_min_points are noise. Object candidates have at least min_object_points, no side
    longer than max_object_extent_m, and their lowest point within max_object_base_m of the
    floor (objects stand on the floor; a floating cluster is a fragment of something else,
    such as a hand cut off from its arm, unless the image border cuts the object off, or
    something nearer hides the floor under it: at least hidden_foot_share of its points'
    feet lie more than foot_occlusion_m behind the depth reading at their pixels, and no
    point of it lies within ga_reach_m (horizontally) of the GA's reported position (there it
    may be the GA's hand cut off from its arm, above the GA's body that hides the floor).
    Occluders seed 64: the duck's top showed above a low wall, its foot behind the wall; it
    was no candidate, and a ray 5.2 deg from it and 5.7 deg from the ball picked the ball).
    The GA's body is every cluster with a point within
    ga_core_radius_m (horizontally) of the GA's reported position; the radius covers the
    torso plus the positioning error. A candidate of at most fragment_max_points within
    fragment_gap_m of a larger one is a piece of it (a dark or shadowed part the depth
    split off; measured: 19 points 8 cm from the toy car, which made every gesture at the car
    ambiguous) and is merged into it; real objects in view have hundreds of points."""

    voxel_m: float = 0.01
    cluster_tolerance_m: float = 0.025
    cluster_min_points: int = 6
    min_object_points: int = 12
    max_object_extent_m: float = 0.6
    max_object_base_m: float = 0.06
    ga_core_radius_m: float = 0.2
    fragment_max_points: int = 30
    fragment_gap_m: float = 0.1
    hidden_foot_share: float = 0.5
    foot_occlusion_m: float = OCCLUSION_TOLERANCE_M
    ga_reach_m: float = 0.6
    floor: FloorParams = field(default_factory=FloorParams)


def merge_fragments(clusters: list[Cluster], max_points: int, gap_m: float) -> list[Cluster]:
    """Clusters of at most ``max_points`` merged into the nearest larger cluster whose nearest
    point is within ``gap_m`` (m); the rest as they are. Largest first."""
    ordered = sorted(clusters, key=lambda c: -c.point_count)
    large = [c for c in ordered if c.point_count > max_points]
    if not large:
        return ordered
    trees = [cKDTree(c.points_m) for c in large]
    pieces: list[list[Cluster]] = [[c] for c in large]
    kept_small: list[Cluster] = []
    for small in (c for c in ordered if c.point_count <= max_points):
        gaps = [float(np.min(tree.query(small.points_m, k=1)[0])) for tree in trees]
        nearest = int(np.argmin(gaps))
        (pieces[nearest] if gaps[nearest] <= gap_m else kept_small).append(small)
    merged = [Cluster(np.vstack([c.points_m for c in group]), np.vstack([c.rgb for c in group])) for group in pieces]
    return sorted(merged + kept_small, key=lambda c: -c.point_count)


@dataclass(frozen=True)
class Segmentation:
    """What one frame shows: the floor as seen, the downsampled above-floor points, object
    candidates (largest first), the GA's body (None when it is not in view), and ``large``:
    clusters standing on the floor as objects do but with a side longer than any object (low
    walls, furniture), never candidates but obstacles all the same (occluders seed 46 drove
    into a 0.61 m wall that was in view)."""

    floor: FloorPlane
    above_floor: ColouredCloud
    objects: tuple[Cluster, ...]
    ga_body: Cluster | None
    large: tuple[Cluster, ...] = ()


def cluster_labels(points_m: np.ndarray, tolerance_m: float, min_points: int) -> np.ndarray:
    """(N,) cluster index per point of (N, 3) points, -1 for clusters under ``min_points``.

    Clusters are numbered by decreasing size.
    """
    count = points_m.shape[0]
    if count == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(points_m).query_pairs(tolerance_m, output_type="ndarray")
    graph = coo_matrix((np.ones(pairs.shape[0], dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(count, count))
    _, components = connected_components(graph, directed=False)
    sizes = np.bincount(components)
    order = np.argsort(-sizes, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.shape[0])
    labels = rank[components]
    labels[sizes[components] < min_points] = -1
    return labels.astype(np.int64)


def _behind(
    frame: RgbdFrame, floor: FloorPlane, points_m: np.ndarray, ga_pose: PlanarPose | None, params: SegmentationParams
) -> bool:
    """Whether a floating cluster is the top of an object standing behind something nearer:
    that thing hid the floor under it in ``frame``, and it is beyond the GA's reach."""
    if ga_pose is not None:
        radial = np.hypot(points_m[:, 0] - ga_pose.x_m, points_m[:, 1] - ga_pose.y_m)
        if radial.min() <= params.ga_reach_m:
            return False
    feet = points_m - floor.height_m(points_m)[:, None] * floor.normal
    return float(points_occluded(frame, feet, params.foot_occlusion_m).mean()) >= params.hidden_foot_share


def segment_scene(
    cloud: ColouredCloud,
    ga_pose: PlanarPose | None,
    params: SegmentationParams,
    rng: np.random.Generator,
    floor_prior: FloorPlane | None = None,
    frame: RgbdFrame | None = None,
) -> Segmentation:
    """Floor removal, clustering, and the split into GA body and object candidates.

    ``ga_pose`` None means the observer does not know where the GA is: nothing is the GA.
    ``frame``, when given, is the frame the cloud came from: an object cut off by the image
    border may show no point near the floor and is kept all the same.
    """
    prior = floor_prior if floor_prior is not None else FloorPlane.world_floor()
    floor = refine_floor(cloud, prior, params.floor, rng)
    above = remove_floor(cloud, floor, params.floor.clearance_m).voxel_down(params.voxel_m)
    labels = cluster_labels(above.points_m, params.cluster_tolerance_m, params.cluster_min_points)
    body_parts: list[np.ndarray] = []
    objects: list[Cluster] = []
    large: list[Cluster] = []
    for label in range(int(labels.max(initial=-1)) + 1):
        member = labels == label
        points = above.points_m[member]
        if ga_pose is not None:
            radial = np.linalg.norm(points[:, :2] - np.array([ga_pose.x_m, ga_pose.y_m]), axis=1)
            if radial.min() <= params.ga_core_radius_m:
                body_parts.append(member)
                continue
        if points.shape[0] < params.min_object_points:
            continue
        floating = float(floor.height_m(points).min()) > params.max_object_base_m
        if floating and (
            frame is None or not (frame.touches_border(points) or _behind(frame, floor, points, ga_pose, params))
        ):
            continue
        too_large = np.ptp(points, axis=0).max() > params.max_object_extent_m
        (large if too_large else objects).append(Cluster(points, above.rgb[member]))
    objects = merge_fragments(objects, params.fragment_max_points, params.fragment_gap_m)
    ga_body = None
    if body_parts:
        member = np.logical_or.reduce(body_parts)
        ga_body = Cluster(above.points_m[member], above.rgb[member])
    return Segmentation(floor, above, tuple(objects), ga_body, tuple(large))
