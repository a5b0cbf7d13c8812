"""Something too large to be an object (a low wall, furniture) is no candidate, and is still an
obstacle: occluders seed 46 drove into a 0.61 m wall it had in view, because perception kept
only clusters of object size and the obstacle memory heard of nothing else."""

from __future__ import annotations

import math

import numpy as np

from agents.observer.activities.base import Acts
from agents.observer.approach import cluster_discs, occupancy
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.pipeline import find_object_by_models, perceive
from agents.observer.perception.segmentation import Cluster
from protocol.kinematics import base_to_world, frame_matrix
from tests.observer_node.test_view_backoff import DESCRIPTION, DRIVE, INTRINSICS, _situation
from tests.observer_perception.synthetic import axis_box, render

ME = (-1.5, 0.0, 0.0)
WALL = axis_box([0.0, -0.45, 0.1], [0.8, 0.08, 0.2], [200, 200, 195])  # 0.8 m long, beside the way east
BALL = axis_box([0.0, 0.45, 0.05], [0.1, 0.1, 0.1], [30, 180, 40])


def _frame():
    cam2world = base_to_world(*ME) @ frame_matrix(DESCRIPTION.camera.mount)
    return render([WALL, BALL], cam2world, INTRINSICS, np.random.default_rng(2))


def _wall_face_xy(step_m: float = 0.02) -> np.ndarray:
    """Points along the wall's face towards the robot's side of the room (world xy, metres)."""
    xs = np.arange(-0.4, 0.4 + 1e-9, step_m)
    return np.stack([xs, np.full_like(xs, -0.45 + 0.04)], axis=1)


def test_a_wall_longer_than_any_object_is_large_not_a_candidate():
    segmentation = perceive(_frame(), None, PerceptionParams(), np.random.default_rng(0))
    assert len(segmentation.objects) == 1  # the ball
    assert np.linalg.norm(segmentation.objects[0].centroid_m[:2] - [0.0, 0.45]) < 0.06
    assert len(segmentation.large) == 1
    assert np.ptp(segmentation.large[0].points_m[:, 0]) > 0.6
    # a search by stored models hands the obstacle memory the wall too
    search = find_object_by_models(_frame(), [], None, PerceptionParams(), np.random.default_rng(0))
    assert len(search.objects) == 1 and len(search.large) == 1


def test_a_look_at_the_wall_remembers_it_and_the_route_keeps_the_footprint_off_it():
    acts = Acts(_situation(ME))
    acts.look(_frame(), None)
    known = acts.obstacles.known
    assert len(known) > 2  # the wall in several discs, and the ball
    assert len(acts.obstacles.objects) == 1 and len(acts.obstacles.large) == len(known) - 1
    assert all(disc.radius_m <= DRIVE.obstacle_cell_m * math.sqrt(2.0) for disc in known)
    grid = occupancy(known, None, DRIVE)
    # Every place where the base's centre would bring its turning disc onto the wall is closed.
    spec = grid.spec
    for x_m, y_m in _wall_face_xy():
        for dy_m in (0.1, 0.2, 0.3):
            iy, ix, inside = spec.cells_of(np.array(x_m), np.array(y_m + dy_m))
            assert inside and grid.occupied[int(iy), int(ix)], (x_m, y_m + dy_m)


def test_large_clusters_are_cut_into_discs_that_cover_every_point():
    rng = np.random.default_rng(5)
    for _ in range(20):
        length_m, yaw_rad = rng.uniform(0.3, 1.5), rng.uniform(-math.pi, math.pi)
        along = rng.uniform(-0.5, 0.5, 400) * length_m
        across = rng.uniform(-0.04, 0.04, 400)
        points = np.stack(
            [
                along * math.cos(yaw_rad) - across * math.sin(yaw_rad),
                along * math.sin(yaw_rad) + across * math.cos(yaw_rad),
                rng.uniform(0.0, 0.2, 400),
            ],
            axis=1,
        )
        discs = cluster_discs(Cluster(points, np.full_like(points, 0.5)), 0.05, 0.2)
        assert all(d.radius_m <= 0.2 * math.sqrt(2.0) + 1e-9 for d in discs)
        for x_m, y_m, _z in points:
            assert any(math.dist((x_m, y_m), (d.x_m, d.y_m)) <= d.radius_m + 1e-9 for d in discs)
        if length_m / 2.0 <= 0.2:
            assert len(discs) == 1  # as large as an object: one disc, as before
