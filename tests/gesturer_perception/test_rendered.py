"""The shipped models on world_sim renders of the demo scenario (the GA's own camera)."""

import math

import numpy as np
import pytest

from agents.gesturer.perception.detector import detect
from agents.gesturer.perception.localization import localize_box
from agents.gesturer.perception.model import load_models, shipped_models_dir
from lab.gesturer_training.training import iou
from world_sim.scenario import load_scenario
from world_sim.sim import World

SCENARIO = "scenarios/demo.yaml"


@pytest.fixture(scope="module")
def world():
    with World.from_scenario(load_scenario(SCENARIO)) as w:
        yield w


@pytest.fixture(scope="module")
def models():
    return load_models(shipped_models_dir(), list(load_scenario(SCENARIO).gesturer.known_symbols))


def truth_box(frame, world, symbol):
    ys, xs = np.nonzero(frame.segmentation == world.object_uid(symbol))
    return (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)


def test_car_in_front_of_the_ga_is_found_and_placed(world, models):
    scenario = load_scenario(SCENARIO)
    car = scenario.object_by_symbol("car")
    # The GA 1.2 m from the car, looking at it, nothing else in between.
    yaw = 0.3
    ga = world.gesturer_id
    world.set_robot_pose(ga, car.pose.x_m - 1.2 * math.cos(yaw), car.pose.y_m - 1.2 * math.sin(yaw), yaw, check=False)
    frame = world.render(ga, segmentation=True)
    result = detect(frame.rgb, models)
    assert "car" in result.best, "the car in plain view was not detected"
    found = result.best["car"]
    assert iou(found.box_px, truth_box(frame, world, "car")) >= 0.5
    estimate = localize_box(found.box_px, models["car"].height_m, frame.intrinsics.matrix, frame.cam2world)
    assert np.linalg.norm(estimate.centroid_m[:2] - world.object_centroid_world("car")[:2]) < 0.1


def test_scene_without_known_objects_gives_no_detection(world, models):
    for k, symbol in enumerate(world.object_symbols):
        world.set_object_pose(symbol, 60.0 + 2 * k, 60.0, 0.0, check=False)
    for yaw in (0.0, 2.0, -2.0):
        world.set_robot_pose(world.gesturer_id, 0.0, 0.0, yaw, check=False)
        result = detect(world.render(world.gesturer_id).rgb, models)
        assert result.best == {}, f"false detections {sorted(result.best)} facing yaw {yaw}"
