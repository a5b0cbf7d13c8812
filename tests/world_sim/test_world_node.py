"""The world node on a MemoryBus: services, typed rejections, lockstep, determinism across rates."""

from __future__ import annotations

import hashlib
import math
import threading

import pytest

from protocol.bus import poll_until
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import (
    CameraFrame,
    CameraRequest,
    Clock,
    ExperimenterResult,
    IdleUntil,
    JointState,
    MotionState,
    MoveJoints,
    MoveObjects,
    ObjectPlacement,
    PickRequest,
    PickResult,
    PlanarPose,
    ProtocolError,
    ShuffleObjects,
    TickAck,
    TruthEvent,
    TruthState,
)
from world_sim.camera import decode_depth_png_mm, decode_rgb_png
from world_sim.node import NodeSettings, WorldNode
from world_sim.sim import World

from .world_sim_helpers import NodeThread, ScriptedAgent, follow_path, header, raw

FREE = NodeSettings(rate=None, lockstep_enabled=False, max_sim_ns=None)


def _latest(sub, family):
    messages = [s.decode(family) for s in sub.drain()]
    return messages


def test_clock_positioning_and_truth_flow(demo_scenario):
    node = NodeThread(
        demo_scenario, NodeSettings(rate=None, lockstep_enabled=False, max_sim_ns=2_000_000_000, exit_at_max_sim=False)
    )
    client = node.client()
    clock = client.subscribe(client.keys.clock())
    ips = client.subscribe(client.keys.ips_all())
    truth = client.subscribe(client.keys.truth_state())
    with node:
        ticks: list[int] = []

        def all_ticks() -> bool:
            ticks.extend(m.tick for m in _latest(clock, "clock") if isinstance(m, Clock))
            return bool(ticks) and ticks[-1] == 40

        assert poll_until(all_ticks, 20.0)
        assert sorted(set(ticks)) == list(range(41)) and ticks == sorted(ticks)
        poses = _latest(ips, "ips")
        assert {p.agent_id for p in poses} == {"gesturer", "observer"}
        assert len(poses) == 2 * (1 + 40 // 2)  # at start, then at 10 Hz
        assert all(isinstance(m, TruthState) for m in _latest(truth, "truth"))


def test_camera_queryable(demo_scenario):
    with NodeThread(
        demo_scenario, NodeSettings(rate=None, lockstep_enabled=False, max_sim_ns=0, exit_at_max_sim=False)
    ) as node:
        client = node.client()
        (reply,) = client.request(client.keys.camera("observer"), CameraRequest(header=header("tester")), 10.0)
        frame = reply.message
        assert isinstance(frame, CameraFrame) and frame.agent_id == "observer"
        assert decode_rgb_png(frame.rgb.data).shape == (240, 320, 3)
        depth = decode_depth_png_mm(frame.depth.data)
        assert depth.shape == (240, 320) and depth.max() <= frame.max_range_m
        assert frame.calibration.K[0] == pytest.approx(node.world.camera_intrinsics("observer").fx)
        (big,) = client.request(
            client.keys.camera("gesturer"), CameraRequest(header=header("tester"), width_px=640, height_px=480), 10.0
        )
        assert big.message.depth is None and decode_rgb_png(big.message.rgb.data).shape == (480, 640, 3)
        (empty,) = client.request(client.keys.camera("gesturer"), None, 10.0)
        assert isinstance(empty.message, CameraFrame)
        (bad,) = client.request_raw(
            client.keys.camera("gesturer"), b"{not json", "application/json;anchoring.CameraRequest", 10.0
        )
        assert isinstance(bad.message, ProtocolError) and bad.message.code == "not_json"


def _states(sub):
    return [s.decode("state") for s in sub.drain()]


def test_path_command_accepted_then_arrived(demo_scenario):
    node = NodeThread(demo_scenario, FREE)
    client = node.client()
    states = client.subscribe(client.keys.state_motion("observer"))
    with node:
        agent = ScriptedAgent(client, "tester")
        follow_path(agent, 1, [(1.5, -0.8)], linear=0.4, angular=0.5, robot="observer")
        assert poll_until(lambda: any(getattr(m, "status", "") == "arrived" for m in _seen(states, seen_states)), 20.0)
        statuses = [m.status for m in seen_states]
        assert statuses[0] == "accepted" and statuses[-1] == "arrived"
        moving = [m for m in seen_states if m.status == "moving"]
        assert len(moving) in (3, 4)  # 1 Hz progress (on whole sim seconds) over the 3.3 s path
        progress = [m.progress for m in seen_states]
        assert progress == sorted(progress) and progress[-1] == 1.0
        remaining = [m.distance_remaining_m for m in seen_states]
        assert remaining[0] == pytest.approx(0.7) and remaining[-1] == 0.0
        pose = node.world.robot_pose("observer")
        assert (pose.x_m, pose.y_m) == pytest.approx((1.5, -0.8))


seen_states: list = []


def _seen(sub, store):
    store.extend(_states(sub))
    return store


def test_bad_commands_get_typed_rejections_and_change_nothing(demo_scenario):
    with NodeThread(
        demo_scenario, NodeSettings(rate=None, lockstep_enabled=False, max_sim_ns=0, exit_at_max_sim=False)
    ) as node:
        client = node.client()
        motion = client.subscribe(client.keys.state_motion("observer"))
        joints = client.subscribe(client.keys.state_joints("gesturer"))
        before = node.world.truth()
        agent = ScriptedAgent(client, "tester")
        follow_path(agent, 5, [(9.0, 0.0)], robot="observer")
        client.publish(
            client.keys.cmd_joints("gesturer"),
            MoveJoints(
                header=header("tester"),
                command_id=6,
                joint_names=["right_shoulder_pitch"],
                positions_rad=[3.0],
                duration_s=1.0,
            ),
        )
        client.publish_raw(client.keys.cmd_path("observer"), b"\x00garbage", "application/json;anchoring.FollowPath")
        received: list = []
        assert poll_until(lambda: len(_seen(motion, received)) >= 2, 10.0)
        rejected, garbage = received[:2]
        assert (
            isinstance(rejected, MotionState)
            and rejected.status == "rejected"
            and rejected.reason.startswith("outside_workspace")
        )
        assert isinstance(garbage, ProtocolError) and garbage.code == "not_json"
        joint_states: list = []
        assert poll_until(lambda: len(_seen(joints, joint_states)) >= 1, 10.0)
        assert (
            isinstance(joint_states[0], JointState)
            and joint_states[0].status == "rejected"
            and "joint_limit" in joint_states[0].reason
        )
        assert node.world.truth() == before


def test_pick_and_experimenter(demo_scenario):
    with NodeThread(
        demo_scenario, NodeSettings(rate=None, lockstep_enabled=False, max_sim_ns=0, exit_at_max_sim=False)
    ) as node:
        client = node.client()
        events = client.subscribe(client.keys.truth_events())
        (miss,) = client.request(client.keys.pick("observer"), PickRequest(header=header("tester"), command_id=1), 10.0)
        assert isinstance(miss.message, PickResult) and not miss.message.success
        (refused,) = client.request(
            client.keys.pick("gesturer"), PickRequest(header=header("tester"), command_id=2), 10.0
        )
        assert isinstance(refused.message, ProtocolError)
        car = node.world.object_pose("car")
        node.world.set_robot_pose("observer", car.x_m, car.y_m - 0.5, math.pi / 2)
        (hit,) = client.request(client.keys.pick("observer"), PickRequest(header=header("tester"), command_id=3), 10.0)
        assert hit.message.success and hit.message.body_handle == node.world.object_handle("car")
        node.world.set_robot_pose("observer", 1.5, -1.5, 2.36)
        (bad_move,) = client.request(
            client.keys.experimenter(),
            MoveObjects(
                header=header("tester"),
                placements=[ObjectPlacement(symbol="duck", pose=PlanarPose(x_m=9.0, y_m=0.0, yaw_rad=0.0))],
            ),
            10.0,
        )
        assert (
            isinstance(bad_move.message, ExperimenterResult)
            and not bad_move.message.ok
            and "invalid_layout" in bad_move.message.reason
        )
        (shuffled,) = client.request(client.keys.experimenter(), ShuffleObjects(header=header("tester"), seed=1), 10.0)
        assert shuffled.message.ok and len(shuffled.message.placements) == len(node.world.object_symbols)
        kinds = [m.event for m in (s.decode("truth") for s in events.drain()) if isinstance(m, TruthEvent)]
        assert kinds == ["pick", "shuffle"]


def test_world_waits_for_a_participant(demo_scenario):
    settings = NodeSettings(rate=None, participants=frozenset({"observer"}), wait_for=frozenset({"observer"}))
    with NodeThread(demo_scenario, settings) as node:
        client = node.client()
        token = client.declare_presence("observer")
        assert poll_until(lambda: "observer" in node.node.lockstep.participants, 5.0)
        assert node.world.tick_index == 0
        assert node.node.lockstep.blocking(0, 0) == ["observer"]
        client.publish(client.keys.lockstep("observer"), TickAck(header=header("observer"), tick=0, wake_seen=0))
        assert poll_until(lambda: node.world.tick_index == 1, 5.0)
        assert node.node.lockstep.blocking(1, node.world.stamp_ns) == ["observer"]
        assert node.world.tick_index == 1
        token.close()  # an agent that disappears stops counting
        assert poll_until(lambda: node.world.tick_index > 20, 5.0)


def _record_camera_frame(agent: ScriptedAgent, tick: int) -> None:
    (reply,) = agent.bus.request(
        agent.bus.keys.camera(agent.agent_id), CameraRequest(header=agent.next_header(0)), 10.0
    )
    frame = reply.message
    agent.record.append(
        ("camera", tick, frame.header.stamp_ns, hashlib.sha256(frame.rgb.data + frame.depth.data).hexdigest())
    )


def _lockstep_session(scenario, delay_s: float, rate: float | None, seed=None) -> tuple[list, list]:
    """World + a scripted observer in lockstep; returns the agent's view and every world message."""
    settings = NodeSettings(rate=rate, participants=frozenset({"observer"}), wait_for=frozenset({"observer"}))
    with NodeThread(scenario, settings, seed=seed) as node:
        tap_bus = node.client()
        tap = tap_bus.subscribe(tap_bus.keys.everything(), capacity=100_000)
        script = {
            2: lambda a, t: follow_path(a, 1, [(1.5, -1.0)], linear=0.5, angular=1.0),
            12: lambda a, t: follow_path(a, 2, [(1.0, -1.0)], linear=0.5, angular=1.0),  # pre-empts 1
            20: _record_camera_frame,
            30: lambda a, t: follow_path(a, 3, [(0.6, -0.5)], linear=0.5, angular=1.0),  # into the mug: blocked
        }
        agent = ScriptedAgent(node.client(), "observer", script=script, delay_s=delay_s, until_tick=90)
        stop = threading.Event()
        runner = threading.Thread(target=agent.run, args=(stop,), daemon=True)
        runner.start()
        runner.join(60.0)
        stop.set()
        assert not runner.is_alive()
        samples = tap.drain()
    world_messages = []
    last = None
    for sample in samples:
        if (
            sample.key.startswith(f"{tap_bus.keys.root}/world/")
            and "/lockstep/" not in sample.key
            and "/cmd/" not in sample.key
        ):
            payload = sample.payload
            if sample.key == tap_bus.keys.clock():  # the clock states the requested rate: leave it out
                payload = raw(sample.decode("clock").model_copy(update={"target_rtf": None}))
            digest = (sample.key, hashlib.sha256(payload).hexdigest())
            if digest != last:  # a re-sent clock is the same bytes again
                world_messages.append(digest)
            last = digest
    ticks = [m for m in world_messages if m[0].endswith("/clock")]
    return agent.record, world_messages[: world_messages.index(ticks[88]) if len(ticks) > 88 else None]


def test_slow_agent_sees_the_same_simulation_as_a_fast_one(demo_scenario):
    fast_view, fast_world = _lockstep_session(demo_scenario, 0.0, None)
    slow_view, slow_world = _lockstep_session(demo_scenario, 0.02, None)
    assert [r for r in fast_view if r[0] == "state"][-1][4] == "blocked"
    assert [r[1:3] for r in fast_view if r[0] == "camera"] == [(20, 1_000_000_000)]
    assert fast_view == slow_view
    assert fast_world == slow_world


def test_same_messages_at_rate_max_and_at_a_finite_rate(demo_scenario):
    view_at_max, at_max = _lockstep_session(demo_scenario, 0.0, None)
    view_paced, paced = _lockstep_session(demo_scenario, 0.0, 10.0)
    assert at_max == paced
    assert view_at_max == view_paced  # camera frames included
    _, other_seed = _lockstep_session(demo_scenario, 0.0, None, seed=demo_scenario.seed + 1)
    assert other_seed != at_max


def test_the_world_declares_its_token_and_a_new_epoch_at_every_start(demo_scenario):
    """P-3.4, P-4.16: the token is there while the world serves and gone when it closes; each
    start's Clock carries its own epoch in header.conversation_id."""
    import re

    from protocol.memory_bus import MemoryBus, MemoryNetwork
    from protocol.messages import Clock
    from world_sim.node import NodeSettings, WorldNode
    from world_sim.sim import World

    epochs = []
    for _start in range(2):
        network = MemoryNetwork()
        watcher_bus = MemoryBus(network)
        watcher = watcher_bus.watch_presence(watcher_bus.keys.world_presence())
        clocks = watcher_bus.subscribe(watcher_bus.keys.clock())
        with World.from_scenario(demo_scenario) as world:
            node = WorldNode(world, MemoryBus(network), NodeSettings(lockstep_enabled=False))
            node.open()
            assert [e.alive for e in watcher.drain()] == [True]
            (clock,) = [s.decode("clock") for s in clocks.drain()]
            assert isinstance(clock, Clock) and re.fullmatch("[0-9a-f]{16}", clock.header.conversation_id)
            epochs.append(clock.header.conversation_id)
            node.close()
            assert [e.alive for e in watcher.drain()] == [False]
    assert epochs[0] != epochs[1]


def test_a_restart_within_one_pass_is_not_taken_for_a_reconnect(demo_scenario):
    """The old instance's last report, its token's loss and the new instance's token can all be
    drained in one pass (a restart while the world is busy). The old report is the gone
    instance's: had it been taken for the new one's first (P-4.17), the world would wait for
    wakes the new instance never saw, and the session would stall for good."""
    network = MemoryNetwork()
    world = World.from_scenario(demo_scenario, None)
    node = WorldNode(world, MemoryBus(network), NodeSettings(rate=None, participants=frozenset({"observer"})))
    node.open()
    try:
        old, new = MemoryBus(network), MemoryBus(network)
        token = old.declare_presence("observer")
        node.poll(0.0)
        for _ in range(3):  # three wake messages the old instance reads
            old.publish_raw(old.keys.link("observer"), b"{}", "application/json")
        old.publish(old.keys.lockstep("observer"), TickAck(header=header("observer"), tick=0, wake_seen=3))
        assert poll_until(lambda: node.poll(0.0) or world.tick_index == 1, 5.0)

        old.publish(old.keys.lockstep("observer"), TickAck(header=header("observer"), tick=1, wake_seen=3))
        token.close()
        new.declare_presence("observer")
        node.poll(0.0)  # all three in one pass
        assert world.tick_index == 1 and node.lockstep.blocking(1, world.stamp_ns) == ["observer"]
        idle = IdleUntil(header=header("observer"), tick=1, until_ns=None, wake_seen=0)
        new.publish(new.keys.lockstep("observer"), idle)  # the new instance has read nothing yet
        assert poll_until(lambda: node.poll(0.0) or world.tick_index > 1, 5.0)
    finally:
        node.close()
        world.close()


def test_place_over_the_bus_answers_and_tells_truth(demo_scenario):
    """P-6.10 (1.2): PlaceRequest on {r}/world/{a}/place; a refusal keeps the object carried, a
    put-down answers where it landed and publishes TruthEvent(place) with the symbol and point."""
    from protocol.messages import PlaceRequest, PlaceResult
    from protocol.messages.geometry import Point2D

    with NodeThread(
        demo_scenario, NodeSettings(rate=None, lockstep_enabled=False, max_sim_ns=0, exit_at_max_sim=False)
    ) as node:
        client = node.client()
        events = client.subscribe(client.keys.truth_events())
        key = client.keys.place("observer")
        (empty,) = client.request(key, PlaceRequest(header=header("tester"), command_id=1), 10.0)
        assert isinstance(empty.message, PlaceResult) and empty.message.reason == "not_carrying"
        (refused,) = client.request(
            client.keys.place("gesturer"), PlaceRequest(header=header("tester"), command_id=2), 10.0
        )
        assert isinstance(refused.message, ProtocolError) and refused.message.code == "bad_command"
        car = node.world.object_pose("car")
        node.world.set_robot_pose("observer", car.x_m, car.y_m - 0.5, math.pi / 2)
        (hit,) = client.request(client.keys.pick("observer"), PickRequest(header=header("tester"), command_id=3), 10.0)
        assert hit.message.success
        far = Point2D(x_m=car.x_m, y_m=car.y_m + 1.0)  # 1.5 m ahead: beyond the reach
        (unreachable,) = client.request(key, PlaceRequest(header=header("tester"), command_id=4, at=far), 10.0)
        assert not unreachable.message.success and unreachable.message.reason == "out_of_reach"
        node.world.set_robot_pose("observer", 1.5, -1.5, 2.36)
        spot = Point2D(x_m=1.5 - 0.35, y_m=-1.5 + 0.35)  # 0.49 m ahead on the heading
        (placed,) = client.request(key, PlaceRequest(header=header("tester"), command_id=5, at=spot), 10.0)
        assert placed.message.success and placed.message.at == spot, placed.message
        assert placed.message.body_handle == node.world.object_handle("car")
        truth = [m for m in (s.decode("truth") for s in events.drain()) if isinstance(m, TruthEvent)]
        assert [(m.event, m.symbol) for m in truth] == [("pick", "car"), ("place", "car")]
        assert truth[-1].at == spot
