"""The world's side of issue 18's probe (the conformance kit covers the agents'): 1000 levels
of JSON nesting, bytes that are not JSON and a far-future stamp on every key the world reads
and on each of its queryables. The world survives (P-7.1), answers a query or a command with a
typed ProtocolError (P-7.2), and keeps its clock running and its services answering. On a
MemoryBus with the world node on a thread, no processes."""

from __future__ import annotations

import threading

import pytest

from conformance.gesturer_cases import DEEP_NESTING
from protocol.bus import poll_until
from protocol.codec import encode
from protocol.messages import (
    Clock,
    FollowPath,
    IdleUntil,
    MapRequest,
    MotionState,
    Point2D,
    PriorMap,
    ProtocolError,
    ShowRequest,
    TaskRequest,
)
from world_sim.node import NodeSettings

from .world_sim_helpers import NodeThread, header

FAR_FUTURE_NS = 10**18
BAD = {f"nesting-{i}": payload for i, payload in enumerate(DEEP_NESTING)} | {"not-json": b"\x00garbage"}
RUNNING = NodeSettings(rate=None, lockstep_enabled=False, max_sim_ns=None)


def _future(message_cls, **fields):
    return encode(message_cls(header=header("observer", seq=1, stamp_ns=FAR_FUTURE_NS), **fields))


def _first(subscription, within_s: float = 10.0):
    """The first message on a state key within ``within_s`` (fails without one)."""
    answers: list = []
    assert poll_until(
        lambda: bool(answers.extend(x.decode("state") for x in subscription.drain()) or answers), within_s
    )
    return answers[0]


def _ticks_go_on(clock, within_s: float = 20.0) -> bool:
    seen: list[int] = []

    def more() -> bool:
        seen.extend(m.tick for m in (s.decode("clock") for s in clock.drain()) if isinstance(m, Clock))
        return len(set(seen)) >= 5

    return poll_until(more, within_s)


@pytest.mark.parametrize("payload", list(BAD.values()), ids=list(BAD))
def test_bad_bytes_on_every_key_and_queryable_of_the_world_are_answered_typed(demo_scenario, payload):
    with NodeThread(demo_scenario, RUNNING) as node:
        client = node.client()
        keys = client.keys
        clock = client.subscribe(keys.clock())
        motion = client.subscribe(keys.state_motion("observer"))
        joints = client.subscribe(keys.state_motion("gesturer"))  # the world answers every bad command there
        for key in (keys.lockstep("observer"), keys.link("observer"), keys.task("observer")):
            client.publish_raw(key, payload, None)  # wake-counting and lockstep keys: logged and counted
        client.publish_raw(keys.cmd_path("observer"), payload, None)
        client.publish_raw(keys.cmd_joints("gesturer"), payload, None)
        for key in (
            keys.camera("observer"),
            keys.pick("observer"),
            keys.description("observer"),
            keys.prior_map(),
            keys.experimenter(),
        ):
            replies = client.request_raw(key, payload, None, 10.0)
            assert [type(r.message) for r in replies] == [ProtocolError], (key, replies)
        for state in (motion, joints):  # a command's error goes to the robot's state key (P-7.2)
            assert isinstance(_first(state), ProtocolError)
        assert _ticks_go_on(clock), "the world's clock stopped"
        (good,) = client.request(keys.prior_map(), MapRequest(header=header("observer")), 10.0)
        assert isinstance(good.message, PriorMap)


def test_far_future_stamps_on_the_worlds_keys_hold_nothing(demo_scenario):
    """P-4.15 from the world's side: a command, a lockstep report, a link message and a task
    stamped 1e18 ns are answered or counted at once, and time goes on."""
    with NodeThread(demo_scenario, RUNNING) as node:
        client = node.client()
        keys = client.keys
        clock = client.subscribe(keys.clock())
        motion = client.subscribe(keys.state_motion("observer"))
        client.publish_raw(keys.lockstep("observer"), *_future(IdleUntil, tick=10**9, until_ns=None, wake_seen=10**9))
        client.publish_raw(keys.link("observer"), *_future(ShowRequest, symbol="car"))
        client.publish_raw(keys.task("observer"), *_future(TaskRequest, task_id="t-1", action="pick_up", symbol="car"))
        path = FollowPath(
            header=header("observer", seq=2, stamp_ns=FAR_FUTURE_NS),
            command_id=1,
            waypoints=[Point2D(x_m=1.4, y_m=-1.4)],
            linear_speed_m_s=0.3,
            angular_speed_rad_s=0.5,
        )
        client.publish_raw(keys.cmd_path("observer"), *encode(path))
        assert isinstance(_first(motion), MotionState | ProtocolError)
        assert _ticks_go_on(clock), "the world's clock stopped after far-future stamps"


def test_a_lockstep_report_of_a_tick_not_yet_published_is_refused(demo_scenario):
    """P-4.18: an IdleUntil for tick 1e9 with wake_seen 1e9 under a participant's name, sent
    before it appears, used to stand as its newest report for good (P-4.5 keeps the newest),
    so the world never waited for it again. Refused, the world waits for the real agent's
    acknowledgements: a slow agent sees every tick, none skipped."""
    from .world_sim_helpers import ScriptedAgent

    settings = NodeSettings(rate=None, participants=frozenset({"observer"}), wait_for=frozenset({"observer"}))
    with NodeThread(demo_scenario, settings) as node:
        forger = node.client()
        forger.publish_raw(
            forger.keys.lockstep("observer"),
            *encode(IdleUntil(header=header("observer", seq=10**6), tick=10**9, until_ns=None, wake_seen=10**9)),
        )
        agent = ScriptedAgent(node.client(), "observer", delay_s=0.02, until_tick=20)
        stop = threading.Event()
        runner = threading.Thread(target=agent.run, args=(stop,), daemon=True)
        runner.start()
        runner.join(60.0)
        stop.set()
        assert not runner.is_alive()
    ticks = [entry[1] for entry in agent.record if entry[0] == "tick"]
    assert ticks == list(range(21)), f"ticks the agent saw: {ticks[:30]}"
