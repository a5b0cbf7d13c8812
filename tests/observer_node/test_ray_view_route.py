"""The drive to a pose that looks along the ray relaxes its zones as the observation pose's
planner does (issue 15, item 3: target_not_in_view). The ray's low stretch often passes beside
the observer, and the zones kept round it (what may stand there, unseen) together with the
objects next to the base left no cell it could reach (multi-task seed 4, the mug task: "no free
cell to look at the pick region from", nine looks in a row). The layout is that session's
truth at the look: the gesturer, three known objects, the room's wall 0.6 m beyond the target."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from agents.observer.activities.base import Acts
from agents.observer.activities.drive import Route
from agents.observer.activities.observe import RayViewRoute, low_track_xy_m, target_stretch_xyz_m
from agents.observer.obstacles import ObstacleMemory
from agents.observer.perception.gesture import PointingRay
from agents.observer.perception.pipeline import ray_floor_point
from agents.observer.view import view_problem
from agents.planning.grid import Disc
from protocol.messages.geometry import PlanarPose
from tests.observer_node.test_view_backoff import DRIVE, _situation

HAND_M = np.array([0.22, 0.96, 0.42])
TOWARDS = np.array([-0.90, -0.39, -0.21])
GA = PlanarPose(x_m=0.45, y_m=0.95, yaw_rad=-2.8)
KNOWN = (Disc(-0.22, 0.18, 0.08), Disc(-0.14, 0.75, 0.07), Disc(-1.12, -0.36, 0.08))


def _ray() -> PointingRay:
    direction = TOWARDS / np.linalg.norm(TOWARDS)
    return PointingRay(HAND_M, direction, HAND_M - 0.4 * direction)


def _plan(me, known=KNOWN):
    ray = _ray()
    floor = ray_floor_point(ray)
    assert floor is not None
    track = tuple((float(x), float(y)) for x, y in low_track_xy_m(ray, floor))
    look = tuple((x, y) for x, y, _ in target_stretch_xyz_m(ray, floor))
    situation = replace(
        _situation(me),
        poses={"observer": PlanarPose(x_m=me[0], y_m=me[1], yaw_rad=me[2]), "gesturer": GA},
        obstacles=ObstacleMemory(known=known),
    )
    return RayViewRoute(track, "gesturer", look)(Acts(situation), situation.obstacles, False), ray


def _point_at_height(ray: PointingRay, z_m: float) -> tuple[float, float, float]:
    t = (z_m - ray.origin_m[2]) / ray.direction[2]
    x, y, _ = ray.origin_m + t * ray.direction
    return float(x), float(y), 0.05


@pytest.mark.parametrize("me", [(-0.8, 0.2, math.radians(47.0)), (-0.75, 0.25, math.radians(40.0))])
def test_a_start_inside_the_rays_zones_still_finds_a_pose_that_sees_the_target(me):
    route, ray = _plan(me)
    assert isinstance(route, Route), route
    goal = (*route.points[-1], route.final_yaw_rad)
    centre = _point_at_height(ray, 0.06)  # where the ray meets the target's centre
    assert view_problem(DRIVE.view, goal, centre) is None
    for x, y in route.points:  # off the known objects and the gesturer's zone
        assert all(math.dist((x, y), (d.x_m, d.y_m)) > DRIVE.approach_radius_m + d.radius_m for d in KNOWN)
        assert math.dist((x, y), (GA.x_m, GA.y_m)) > DRIVE.min_observation_distance_m
    assert math.dist(goal[:2], centre[:2]) > DRIVE.footprint_radius_m + 0.2
