"""The gesturer node with the world node on one MemoryBus (threads), a scripted observer.

Invariants over everything the gesturer published (P-2.2 seq, simulation stamps, lockstep
reports), the same run twice gives the same messages, and a peer lost mid-gesture leaves
the GA idle with its arm back at rest (checked from truth).
"""

from __future__ import annotations

import contextlib
import threading
from pathlib import Path

import pytest

from agents.gesturer.node import GesturerNode
from agents.gesturer.perception.model import load_models
from agents.gesturer.policy_types import Phase
from agents.gesturer.settings import load_settings
from agents.runtime.scripted_peer import ScriptedPeer, scripted_observer
from agents.runtime.world_model import fetch_description, fetch_prior_map
from protocol.codec import decode
from protocol.kinematics import body_from_description
from protocol.messages import ConversationEnd, IdleUntil, Message, ObservationResult, PleasePoint, ShowRequest, TickAck
from tests.described import gesturer_body
from tests.world_sim.world_sim_helpers import NodeThread, join_stopped
from world_sim.node import NodeSettings
from world_sim.scenario import load_scenario

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"


class Run:
    """World + gesturer threads on one network, an observer, and a tap on every key."""

    def __init__(self, scenario=None) -> None:
        scenario = scenario or load_scenario(DEMO)
        self.world = NodeThread(scenario, NodeSettings(wait_for=frozenset({"gesturer", "observer"}))).start()
        try:  # a half-built run stops its world: left ticking it would slow every later test
            settings = load_settings()
            models = load_models(settings.model_dir)
            tap_bus = self.world.client()
            self.tap = tap_bus.subscribe(tap_bus.keys.everything(), capacity=1_000_000)
            bus = self.world.client()
            # The body and the map from the world over the bus, as the gesturer process starts (P-6.7, P-6.8).
            body = body_from_description(fetch_description(bus, "gesturer", timeout_s=30.0))
            room = fetch_prior_map(bus, timeout_s=30.0)
            self.node = GesturerNode(
                bus, settings.policy_config(frozenset(models), body), models, settings.scene_params(room.bounds, body)
            )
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
            with contextlib.suppress(Exception):  # already closed by a test
                self.observer.close()
        finally:
            self.world.stop()

    def gesturer_messages(self) -> list[tuple[str, Message]]:
        out = []
        for sample in self.tap.drain():
            message = decode(sample.payload, sample.encoding)
            if isinstance(message, Message) and message.header.sender == "gesturer":
                out.append((sample.key, message))
        return out


@pytest.fixture
def run():
    started = Run()
    yield started
    started.close()


def _show_and_point(observer: ScriptedPeer, cid: str, symbol: str = "car") -> None:
    observer.send(ShowRequest, cid, symbol=symbol)
    assert observer.wait_message("ShowReply", 60.0).accepted
    observer.wait_message("ReadyToPoint", 60.0)
    observer.send(PleasePoint, cid, round=1, attempt=1)
    observer.wait_message("GestureStart", 60.0)


def _conversation(run: Run) -> list[tuple[str, str, int]]:
    observer, cid = run.observer, "observer-1"
    _show_and_point(observer, cid)
    observer.wait_message("PointingDone", 60.0)
    observer.send(ObservationResult, cid, round=1, attempt=1, success=True)
    observer.send(ConversationEnd, cid, symbol="car", outcome="anchored")
    observer.wait_for(lambda: not run.node.busy and run.node.state.retract_id is None, 60.0, "idle")
    messages = run.gesturer_messages()
    seqs = [m.header.seq for _, m in messages]
    # P-2.2: one counter for everything it sends; camera requests and info replies use it too
    assert seqs[0] == 0 and all(a < b for a, b in zip(seqs, seqs[1:])), seqs
    stamps = [m.header.stamp_ns for _, m in messages]
    assert stamps == sorted(stamps), "stamps are simulation time and never go back"
    reports = [m for _, m in messages if isinstance(m, (TickAck, IdleUntil))]
    assert reports and all(r.wake_seen <= s.wake_seen for r, s in zip(reports, reports[1:]))
    assert all(r.tick <= s.tick for r, s in zip(reports, reports[1:]))
    kinds = [m.kind for key, m in messages if key.endswith("/link/observer")]
    assert kinds == ["ShowReply", "ReadyToPoint", "GestureStart", "PointingDone"], kinds
    return [(key, m.kind, m.header.stamp_ns) for key, m in messages if not isinstance(m, (TickAck, IdleUntil))]


def test_happy_path_invariants_and_same_run_twice():
    first = Run()
    try:
        trace_a = _conversation(first)
    finally:
        first.close()
    second = Run()
    try:
        trace_b = _conversation(second)
    finally:
        second.close()
    assert trace_a == trace_b, "the same scenario gives the same messages at the same simulation times"


def test_peer_lost_mid_gesture_retracts_and_idles(run):
    observer = run.observer
    _show_and_point(observer, "observer-2")
    observer.wait_for(
        lambda: run.node.state.phase is Phase.HOLDING, 60.0, "the arm held at the target", every_tick=True
    )
    observer.close()  # the observer's token disappears (P-3.2, P-5.13)
    tap = run.world.client()
    truth_sub = tap.subscribe(tap.keys.truth_state(), capacity=10_000)
    rest = {
        name: value
        for side in ("left", "right")
        for name, value in zip(gesturer_body().arm(side).joint_names, gesturer_body().arm(side).rest_joints_rad)
    }

    def at_rest() -> bool:
        for sample in truth_sub.drain():
            truth = sample.decode("truth")
            joints = dict(zip(truth.joint_names, truth.joint_positions_rad))
            if not run.node.busy and all(abs(joints[n] - v) < 1e-6 for n, v in rest.items()):
                return True
        return False

    from protocol.bus import poll_until

    assert poll_until(at_rest, 60.0), "arm not back at rest after the peer was lost"
    sent = [m.kind for key, m in run.gesturer_messages() if key.endswith("/link/observer")]
    assert "ConversationEnd" not in sent, "nothing is sent to a lost peer"


def test_the_gesturer_plans_in_a_room_it_learns_from_the_world():
    """No room constants (P-6.8): the demo moved to the [0, 4] x [0, 4] m frame of the paper's
    scenarios; the gesturer's planning grid is that map, read from the world, and it drives to
    a pointing pose inside it."""
    from tests.described import demo_scenario
    from world_sim.scenario import parse_scenario

    document = demo_scenario().model_dump(mode="json")
    document["workspace"] = {"x_min_m": 0.0, "x_max_m": 4.0, "y_min_m": 0.0, "y_max_m": 4.0}
    for pose in [o["pose"] for o in document["objects"]] + [document[r]["start"] for r in ("gesturer", "observer")]:
        pose["x_m"] += 2.0
        pose["y_m"] += 2.0
    moved = Run(parse_scenario(document))
    try:
        observer, cid = moved.observer, "observer-1"
        observer.send(ShowRequest, cid, symbol="car")
        assert observer.wait_message("ShowReply", 60.0).accepted
        observer.wait_message("ReadyToPoint", 60.0)
        pose = moved.world.world.robot_pose("gesturer")
        assert 0.0 < pose.x_m < 4.0 and 0.0 < pose.y_m < 4.0
        assert moved.node.scene.x_min_m == 0.0 and moved.node.scene.x_max_m == 4.0
        observer.send(ConversationEnd, cid, symbol="car", outcome="aborted")
    finally:
        moved.close()
