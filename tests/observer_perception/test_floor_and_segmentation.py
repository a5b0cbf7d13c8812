"""Floor refinement and the split into object candidates and the gesturer's body."""

from __future__ import annotations

import numpy as np
import pytest

from agents.observer.perception.cloud import ColouredCloud, frame_to_cloud
from agents.observer.perception.floor import FloorParams, FloorPlane, refine_floor, remove_floor
from agents.observer.perception.segmentation import (
    Cluster,
    SegmentationParams,
    merge_fragments,
    segment_scene,
)
from protocol.messages.geometry import PlanarPose
from tests.observer_perception.synthetic import axis_box, gesturer_boxes, look_at, render


def _tilted_floor(tilt_rad: float, offset_m: float, rng: np.random.Generator) -> ColouredCloud:
    xy = rng.uniform(-1.5, 1.5, (5000, 2))
    z = np.tan(tilt_rad) * xy[:, 0] + offset_m + rng.normal(0, 0.002, 5000)
    points = np.column_stack([xy, z])
    return ColouredCloud(points, np.full_like(points, 0.5))


def test_ransac_recovers_a_slightly_tilted_floor():
    rng = np.random.default_rng(3)
    cloud = _tilted_floor(np.deg2rad(2.0), 0.01, rng)
    plane = refine_floor(cloud, FloorPlane.world_floor(), FloorParams(), np.random.default_rng(0))
    assert plane.refined
    assert np.degrees(np.arccos(plane.normal[2])) == pytest.approx(2.0, abs=0.3)
    assert np.abs(plane.height_m(cloud.points_m)).mean() < 0.004


def test_refinement_that_strays_from_the_prior_is_rejected():
    rng = np.random.default_rng(4)
    steep = _tilted_floor(np.deg2rad(25.0), 0.0, rng)
    plane = refine_floor(steep, FloorPlane.world_floor(), FloorParams(band_m=1.0), np.random.default_rng(0))
    assert not plane.refined and np.allclose(plane.normal, [0, 0, 1])


def test_refinement_is_a_function_of_the_generator():
    cloud = _tilted_floor(np.deg2rad(1.0), 0.005, np.random.default_rng(5))
    a = refine_floor(cloud, FloorPlane.world_floor(), FloorParams(), np.random.default_rng(11))
    b = refine_floor(cloud, FloorPlane.world_floor(), FloorParams(), np.random.default_rng(11))
    assert np.array_equal(a.normal, b.normal) and a.offset_m == b.offset_m


def test_floor_removal_keeps_what_stands_on_it(intrinsics):
    frame = render(
        [axis_box([0.0, 0.0, 0.05], [0.1, 0.1, 0.1], [255, 0, 0])], look_at([1, 0, 0.8], [0, 0, 0]), intrinsics
    )
    cloud = frame_to_cloud(frame, 0.1, 5.0)
    kept = remove_floor(cloud, FloorPlane.world_floor(), 0.015)
    assert len(kept) > 50
    assert kept.points_m[:, 2].min() > 0.015
    assert np.all(kept.rgb[:, 0] > 0.9)


def test_gesturer_is_told_from_objects_by_its_reported_pose(intrinsics):
    rng = np.random.default_rng(0)
    objects = [
        axis_box([0.5, -0.35, 0.05], [0.1, 0.1, 0.1], [200, 30, 30]),
        axis_box([0.45, 0.35, 0.04], [0.08, 0.08, 0.08], [30, 200, 30]),
    ]
    frame = render(
        objects + gesturer_boxes(0.0, 0.0, 0.0, None), look_at([1.4, 0.0, 0.7], [0.2, 0, 0.1]), intrinsics, rng
    )
    cloud = frame_to_cloud(frame, 0.4, 3.5)
    # The reported pose is off by a few centimetres, as the positioning system's is.
    seg = segment_scene(
        cloud, PlanarPose(x_m=0.03, y_m=-0.02, yaw_rad=0.05), SegmentationParams(), np.random.default_rng(0)
    )
    assert seg.ga_body is not None
    assert seg.ga_body.max_corner_m[2] > 0.55
    assert len(seg.objects) == 2
    # Only the faces towards the camera are seen, so centroids sit a little towards it.
    centroids = np.array(sorted((c.centroid_m for c in seg.objects), key=lambda c: c[1]))
    assert np.allclose(centroids[:, 1], [-0.35, 0.35], atol=0.04)
    assert np.allclose(centroids[:, 0], [0.5, 0.45], atol=0.06)
    unknown = segment_scene(cloud, None, SegmentationParams(), np.random.default_rng(0))
    assert unknown.ga_body is None


def test_floating_fragment_is_no_object_but_an_object_cut_by_the_image_edge_is(intrinsics):
    floating = axis_box([0.6, 0.0, 0.3], [0.06, 0.06, 0.06], [200, 30, 30])
    standing = axis_box([0.6, 0.4, 0.05], [0.1, 0.1, 0.1], [30, 200, 30])
    cam2world = look_at([1.6, 0.2, 0.7], [0.5, 0.2, 0.2])
    frame = render([floating, standing], cam2world, intrinsics)
    cloud = frame_to_cloud(frame, 0.4, 3.5)
    seg = segment_scene(cloud, None, SegmentationParams(), np.random.default_rng(0), frame=frame)
    assert len(seg.objects) == 1 and seg.objects[0].centroid_m[1] > 0.3
    # Tilted up so the image's lower edge cuts a tall standing box: only its top is seen.
    tall = axis_box([0.6, 0.4, 0.15], [0.1, 0.1, 0.3], [30, 200, 30])
    frame = render([tall], look_at([1.3, 0.4, 0.5], [0.6, 0.4, 0.45]), intrinsics)
    cloud = frame_to_cloud(frame, 0.4, 3.5)
    kept = segment_scene(cloud, None, SegmentationParams(), np.random.default_rng(0), frame=frame)
    assert len(kept.objects) == 1 and kept.objects[0].min_corner_m[2] > 0.06
    assert not segment_scene(cloud, None, SegmentationParams(), np.random.default_rng(0)).objects


def test_an_object_whose_foot_a_nearer_wall_hides_is_a_candidate(intrinsics):
    """Occluders seed 64: the duck's top showed above a low wall and its foot was behind the
    wall; as a floating cluster it was no candidate, and the ray picked the ball beside it.
    A floating cluster whose floor something nearer hides is the top of an object."""
    wall = axis_box([1.0, 0.2, 0.09], [0.05, 0.7, 0.18], [120, 120, 120])
    behind = axis_box([0.6, 0.2, 0.1], [0.1, 0.1, 0.2], [30, 200, 30])
    frame = render([wall, behind], look_at([1.8, 0.2, 0.35], [0.5, 0.2, 0.1]), intrinsics)
    cloud = frame_to_cloud(frame, 0.4, 3.5)
    seg = segment_scene(cloud, None, SegmentationParams(), np.random.default_rng(0), frame=frame)
    assert len(seg.large) == 1
    assert len(seg.objects) == 1
    top = seg.objects[0]
    assert top.min_corner_m[2] > SegmentationParams().max_object_base_m  # its foot was not seen
    assert np.allclose(top.centroid_m[:2], [0.6, 0.2], atol=0.06)
    strict = SegmentationParams(hidden_foot_share=1.01)
    assert not segment_scene(cloud, None, strict, np.random.default_rng(0), frame=frame).objects
    # Within the GA's reach it may be the GA's hand cut off from its arm: no candidate.
    ga = PlanarPose(x_m=0.6, y_m=0.75, yaw_rad=0.0)
    near_ga = segment_scene(cloud, ga, SegmentationParams(), np.random.default_rng(0), frame=frame)
    assert near_ga.ga_body is None and not near_ga.objects


def _blob(centre, count, rng, spread_m=0.03):
    points = np.asarray(centre, dtype=float) + rng.normal(0.0, spread_m, (count, 3))
    return Cluster(points, np.full((count, 3), 0.5))


def test_a_small_fragment_next_to_an_object_is_part_of_it_not_a_candidate():
    rng = np.random.default_rng(0)
    car = _blob((0.0, 0.0, 0.05), 300, rng)
    fragment = _blob((0.15, 0.0, 0.05), 19, rng, 0.01)  # a few cm beyond the car's points
    merged = merge_fragments([fragment, car], max_points=30, gap_m=0.1)
    assert len(merged) == 1 and merged[0].point_count == 319


def test_objects_close_together_and_a_lone_small_one_stay_apart():
    rng = np.random.default_rng(1)
    car, duck = _blob((0.0, 0.0, 0.05), 300, rng), _blob((0.2, 0.0, 0.05), 200, rng)
    far_small = _blob((1.0, 1.0, 0.05), 20, rng, 0.01)
    merged = merge_fragments([car, duck, far_small], max_points=30, gap_m=0.1)
    assert [c.point_count for c in merged] == [300, 200, 20]
