"""What the world describes, for tests: the demo robots' bodies and the demo room's prior map
(P-6.7, P-6.8), built by world_sim/description.py as the world node serves them."""

from __future__ import annotations

from functools import cache
from pathlib import Path

DEMO_SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "demo.yaml"


@cache
def demo_scenario():
    from world_sim.scenario import load_scenario

    return load_scenario(DEMO_SCENARIO)


def gesturer_body(scenario=None):
    """The RobotBody a gesturer builds from the world's RobotDescription of the demo's GA."""
    from world_sim.description import described_body

    scenario = scenario or demo_scenario()
    return described_body(scenario, scenario.gesturer.agent_id)


def observer_description(scenario=None):
    from protocol.messages import Header
    from world_sim.description import observer_description as describe

    scenario = scenario or demo_scenario()
    return describe(Header(sender="world", seq=0, stamp_ns=0), scenario.observer)


def prior_map(scenario=None):
    """The demo room's PriorMap."""
    from world_sim.description import described_map

    return described_map(scenario or demo_scenario())


def gesturer_scene(settings=None, scenario=None):
    """GesturerSettings.scene_params on the demo room and body, as the node builds it."""
    from agents.gesturer.settings import GesturerSettings

    return (settings or GesturerSettings()).scene_params(prior_map(scenario).bounds, gesturer_body(scenario))


def observer_drive(scenario=None):
    """The observer's DriveParams from its description and the room's map, as the node builds them."""
    from agents.observer.approach import drive_params

    return drive_params(observer_description(scenario), prior_map(scenario))
