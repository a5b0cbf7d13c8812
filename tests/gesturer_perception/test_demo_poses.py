"""Issue 5's "Done when": the shipped models detect and localize every demo object from the
GA's start pose and from the pointing pose its planner picks.

Rendered through world_sim's World (the GA's own camera, its DIRECT pybullet client), not the
bus. The pipeline is the node's, without the node: the start-pose frame -> the detector and
floor localization (agents/gesturer/locate.py) -> the sighting -> the planner the node uses
(plan_in_view, with the observer's start pose as a no-go disc and the view limit measured from
the frame) -> the GA put at the plan's goal -> a new frame -> the target detected again. Truth
(object centroids from the world) is read by the test only, to score the localization.

Known failures of the shipped models go into ``START_MISSES``/``PLANNED_MISSES`` and are marked
``xfail(strict=True)``: real misses (docs/perception.md, "The demo poses"); a model that fixes
one makes the test fail until the mark is removed. The models shipped now miss none.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from agents.gesturer.locate import DecodedFrame, seen_objects, sighting_of
from agents.gesturer.perception.model import load_models, shipped_models_dir
from agents.gesturer.plan_in_view import plan_in_view, view_limit
from agents.gesturer.policy_types import PlanPointingPose
from agents.gesturer.settings import load_settings
from protocol.messages.geometry import PlanarPose
from world_sim.scenario import load_scenario
from world_sim.sim import World

SCENARIO = "scenarios/demo.yaml"
LOC_TOLERANCE_M = 0.10
"""Per object: twice the goal on the median (5 cm at 2 m); the planner's objects are 0.25 m apart or more."""

SYMBOLS = tuple(load_scenario(SCENARIO).gesturer.known_symbols)

START_MISSES: dict[str, str] = {}
"""symbol -> reason, for objects the shipped models miss from the start pose (none now)."""
PLANNED_MISSES: dict[str, str] = {}
"""symbol -> reason, for objects missed from the planned pose (none now)."""


def _marked(misses: dict[str, str]) -> list:
    return [
        pytest.param(s, marks=pytest.mark.xfail(strict=True, reason=misses[s])) if s in misses else s for s in SYMBOLS
    ]


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO)


@pytest.fixture(scope="module")
def models(scenario):
    return load_models(shipped_models_dir(), list(scenario.gesturer.known_symbols))


@pytest.fixture(scope="module")
def world(scenario):
    with World.from_scenario(scenario) as w:
        yield w


def _look(world: World, models, pose: PlanarPose):
    """Put the GA at ``pose``, render its camera, detect and localize every known object."""
    world.set_robot_pose(world.gesturer_id, pose.x_m, pose.y_m, pose.yaw_rad, check=False)
    frame = world.render(world.gesturer_id)
    decoded = DecodedFrame(frame.rgb, frame.intrinsics.matrix, frame.cam2world, 0)
    return decoded, seen_objects(decoded, models)


def _error_m(world: World, seen, symbol: str) -> float:
    """The class's detection's floor error; its alternatives (further proposals, which the
    node's ``sighting_of`` skips too) are not it, whatever their order."""
    found = {o.symbol: o for o in seen if not o.alternative}
    assert symbol in found, f"{symbol} not detected (found {sorted(found)})"
    return float(np.linalg.norm(found[symbol].centroid_m[:2] - world.object_centroid_world(symbol)[:2]))


def _start(scenario) -> PlanarPose:
    start = scenario.gesturer.start
    return PlanarPose(x_m=start.x_m, y_m=start.y_m, yaw_rad=start.yaw_rad)


@pytest.mark.parametrize("symbol", _marked(START_MISSES))
def test_detected_and_localized_from_the_start_pose(world, models, scenario, symbol):
    _, seen = _look(world, models, _start(scenario))
    assert _error_m(world, seen, symbol) < LOC_TOLERANCE_M


@pytest.mark.parametrize("symbol", _marked(PLANNED_MISSES))
def test_detected_and_localized_from_the_planned_pose(world, models, scenario, symbol):
    base = _start(scenario)
    frame, seen = _look(world, models, base)
    sighting = sighting_of(seen, symbol)
    assert sighting is not None, f"{symbol} not detected from the start pose"
    from tests.described import gesturer_scene

    settings = load_settings(None, {k: v for k, v in os.environ.items() if not k.startswith("ANCHORING_GESTURER_")})
    scene = gesturer_scene(settings, scenario)
    observer = (scenario.observer.start.x_m, scenario.observer.start.y_m)
    limit = view_limit(frame.camera_matrix, frame.rgb.shape[0], frame.cam2world, base)
    computed, _ = plan_in_view(PlanPointingPose(1, symbol, 1, base, sighting, ()), scene, observer, limit)
    assert computed.plan is not None, computed.reason
    goal = computed.plan.goal
    assert math.hypot(goal.x_m - base.x_m, goal.y_m - base.y_m) > 0.05, "the planner kept the start pose"
    _, seen_there = _look(world, models, goal)
    assert _error_m(world, seen_there, symbol) < LOC_TOLERANCE_M
