"""Object models in the demo scenario, rendered by the simulator: each object's model,
built from one view, finds that object from a new viewpoint and matches no other object.

Truth (which cluster is which object) is used by the test only, to score."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agents.observer.perception.object_model import ObjectModel, histogram_distance, rg_histogram
from agents.observer.perception.params import shipped_params
from agents.observer.perception.pipeline import match_objects, perceive
from lab.observer_calibration.sim_access import positioning_pose, to_rgbd_frame

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"


def _look(world, x_m, y_m, at_xy):
    heading = math.atan2(at_xy[1] - y_m, at_xy[0] - x_m)
    world.set_robot_pose(world.observer_id, x_m, y_m, heading, check=False)
    world.step()
    return to_rgbd_frame(world.render(world.observer_id))


def _named(world, segmentation):
    """Cluster index -> true symbol, for clusters within 12 cm of an object's centre."""
    names = {}
    for i, cluster in enumerate(segmentation.objects):
        for symbol in world.object_symbols:
            if np.linalg.norm(world.object_centroid_world(symbol)[:2] - cluster.centroid_m[:2]) < 0.12:
                names[i] = symbol
    return names


@pytest.fixture(scope="module")
def two_views():
    from world_sim.scenario import load_scenario
    from world_sim.sim import World

    params = shipped_params()
    rng = np.random.default_rng(0)
    with World.from_scenario(load_scenario(DEMO)) as world:
        views = []
        for x_m, y_m, light in ((1.6, -1.5, None), (-1.1, 1.3, {"ambient": 0.45, "color_rgb": (1.0, 0.93, 0.86)})):
            if light:
                world.set_lighting(**light)
            frame = _look(world, x_m, y_m, (0.35, -0.05))
            segmentation = perceive(frame, positioning_pose(world, world.gesturer_id), params, rng)
            views.append((segmentation, _named(world, segmentation)))
    return params, views


def test_each_model_finds_its_object_from_a_new_viewpoint(two_views):
    params, ((first, first_names), (second, second_names)) = two_views
    both = sorted(set(first_names.values()) & set(second_names.values()))
    assert len(both) >= 4, (first_names, second_names)
    bins, min_intensity = params.object_model.bins, params.object_model.min_intensity
    for symbol in both:
        index = next(i for i, s in first_names.items() if s == symbol)
        model = ObjectModel(symbol, rg_histogram(first.objects[index].rgb, bins, min_intensity))
        search = match_objects(second.objects, [model], params)
        assert search.found, symbol
        assert second_names.get(search.index) == symbol


def test_each_model_rejects_the_other_objects(two_views):
    params, ((first, first_names), (second, second_names)) = two_views
    bins, min_intensity = params.object_model.bins, params.object_model.min_intensity
    for index, symbol in first_names.items():
        model = rg_histogram(first.objects[index].rgb, bins, min_intensity)
        for other_index, other in second_names.items():
            if other != symbol:
                distance = histogram_distance(model, rg_histogram(second.objects[other_index].rgb, bins, min_intensity))
                assert distance > params.object_model.theta, (symbol, other, distance)
