"""Shared fixtures: the demo scenario and fresh worlds built from it."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from world_sim.scenario import Scenario, load_scenario
from world_sim.sim import World

DEMO_PATH = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"


@pytest.fixture(scope="session")
def demo_scenario() -> Scenario:
    return load_scenario(DEMO_PATH)


@pytest.fixture()
def demo_document() -> dict:
    """The demo scenario as a mutable YAML document (to break it in validator tests)."""
    return yaml.safe_load(DEMO_PATH.read_text())


@pytest.fixture()
def world(demo_scenario):
    with World.from_scenario(demo_scenario) as w:
        yield w
