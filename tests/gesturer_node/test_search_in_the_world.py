"""The gesturer's active search with the real world (issue 14): the world node and the gesturer
node on one MemoryBus, a scripted observer, the demo room changed so that the target is not in
view at the start: behind the GA, too close to see, or not in the room at all. The detector,
the camera, the motion and the collisions are the real ones; truth is read only to check."""

from __future__ import annotations

import contextlib
import math
import threading

import pytest

from agents.gesturer.node import GesturerNode
from agents.gesturer.perception.model import load_models
from agents.gesturer.settings import load_settings
from agents.planning.static_map import structure_discs
from agents.runtime.scripted_peer import scripted_observer
from agents.runtime.world_model import fetch_description, fetch_prior_map
from protocol.kinematics import body_from_description
from protocol.messages import ConversationEnd, ShowRequest
from tests.described import demo_scenario
from tests.world_sim.world_sim_helpers import NodeThread, join_stopped
from world_sim.node import NodeSettings
from world_sim.scenario import parse_scenario


class SearchRun:
    """World + gesturer (configured as `anchoring gesturer` is: body, map and search map from
    the world) on one network, and a scripted observer."""

    def __init__(self, document: dict) -> None:
        self.world = NodeThread(parse_scenario(document), NodeSettings(wait_for=frozenset({"gesturer", "observer"})))
        self.world.start()
        try:  # a half-built run stops its world: left ticking it would slow every later test
            settings = load_settings()
            models = load_models(settings.model_dir)
            bus = self.world.client()
            body = body_from_description(fetch_description(bus, "gesturer", timeout_s=30.0))
            room = fetch_prior_map(bus, timeout_s=30.0)
            structure = structure_discs(room.structures)
            config = settings.policy_config(frozenset(models), body, settings.search_map(room.bounds, body, structure))
            self.node = GesturerNode(bus, config, models, settings.scene_params(room.bounds, body, structure))
            self.node.open()
            self.stop = threading.Event()
            self.thread = threading.Thread(target=self.node.run, args=(self.stop,), daemon=True)
            self.thread.start()
            self.observer = scripted_observer(self.world.client()).open()
        except BaseException:
            self.world.stop()
            raise

    def close(self) -> None:
        try:
            self.stop.set()
            self.node.bus.doorbell.wake()  # the loop sees the flag now, not after its wait
            join_stopped(self.thread)
            self.node.close()
            with contextlib.suppress(Exception):
                self.observer.close()
        finally:
            self.world.stop()


def _demo(**gesturer_start) -> dict:
    document = demo_scenario().model_dump(mode="json")
    document["gesturer"]["start"].update(gesturer_start)
    return document


@pytest.fixture
def started():
    runs: list[SearchRun] = []

    def start(document: dict) -> SearchRun:
        runs.append(SearchRun(document))
        return runs[-1]

    yield start
    for run in runs:
        run.close()


def _ready(run: SearchRun, symbol: str, wall_s: float = 240.0) -> None:
    run.observer.send(ShowRequest, "observer-1", symbol=symbol)
    assert run.observer.wait_message("ShowReply", 60.0).accepted
    ready = run.observer.wait_message("ReadyToPoint", wall_s)
    assert ready.symbol == symbol


def test_a_target_behind_the_gesturer_is_found_by_turning(started):
    run = started(_demo(yaw_rad=math.pi))  # facing the wall, every object behind it
    _ready(run, "car")


def test_a_target_too_close_to_see_is_found_by_backing_away(started):
    document = _demo(x_m=-0.42, y_m=-0.05, yaw_rad=0.0)  # the car 0.42 m ahead: under the camera's view
    run = started(document)
    _ready(run, "car")
    pose = run.world.world.robot_pose("gesturer")
    assert math.hypot(pose.x_m, pose.y_m) > 0.6, "it points from where it can see the car"


def test_a_symbol_not_in_the_room_ends_not_found_after_the_search(started):
    document = _demo()
    document["objects"] = [o for o in document["objects"] if o["symbol"] != "teddy"]
    run = started(document)
    run.observer.send(ShowRequest, "observer-1", symbol="teddy")
    assert run.observer.wait_message("ShowReply", 60.0).accepted
    end = run.observer.wait_message("ConversationEnd", 600.0)
    assert isinstance(end, ConversationEnd) and end.outcome == "failed"
    assert end.reason.startswith("not_found") and "covered" in end.reason, end.reason
