"""The room's static structure (walls, pillars) in the scenario, the world and the prior map
(P-6.8), and what the joints and paths promise (P-6.2, P-6.3, 1.1)."""

from __future__ import annotations

import threading

import pytest

from protocol.messages import JointState, MoveJoints, PriorMap
from world_sim.errors import LayoutError
from world_sim.node import NodeSettings
from world_sim.scenario import ScenarioError, parse_scenario
from world_sim.sim import World

from .world_sim_helpers import NodeThread, ScriptedAgent

PILLAR = {"name": "pillar", "shape": "cylinder", "size_m": [0.3, 0.3, 1.5], "pose": {"x_m": 1.5, "y_m": 1.0}}
WALL = {"name": "wall-north", "size_m": [4.0, 0.1, 1.0], "pose": {"x_m": 0.0, "y_m": 1.95}}


@pytest.fixture()
def room_document(demo_document):
    demo_document["structures"] = [PILLAR, WALL]
    return demo_document


def test_structures_are_validated_like_objects(room_document):
    parse_scenario(room_document)  # the demo's objects and robots are clear of both
    bad = dict(room_document, structures=[{**PILLAR, "pose": {"x_m": 0.0, "y_m": 0.0}}])
    with pytest.raises(ScenarioError, match="overlaps structures"):
        parse_scenario(bad)
    outside = dict(room_document, structures=[{**WALL, "pose": {"x_m": 0.0, "y_m": 2.0}}])
    with pytest.raises(ScenarioError, match="outside the workspace"):
        parse_scenario(outside)
    twice = dict(room_document, structures=[PILLAR, PILLAR])
    with pytest.raises(ScenarioError, match="name already used"):
        parse_scenario(twice)


def test_a_robot_is_blocked_by_a_pillar_and_objects_keep_clear_of_it(room_document):
    scenario = parse_scenario(room_document)
    with World.from_scenario(scenario) as world:
        start = world.robot_pose("observer")
        world.command_path("observer", 1, [(1.5, 0.3), (1.5, 1.6)], linear_speed_m_s=0.5, angular_speed_rad_s=1.0)
        world.step(400)
        state = world.motion_state("observer")
        assert state.status == "blocked" and state.blocked_by == "structure", (start, state)
        assert world.robot_pose("observer").y_m < 1.0 - 0.15 - 0.19  # stopped before the pillar
        with pytest.raises(LayoutError, match="structure 'pillar'"):
            world.move_objects({"car": (1.5, 1.1, 0.0)})
        for seed in range(5):
            world.shuffle(seed, margin_m=3.0)
            for symbol in world.object_symbols:
                pose = world.object_pose(symbol)
                assert scenario.structures[0].footprint().distance_m(pose.x_m, pose.y_m) > 0.05


def test_the_prior_map_is_served_before_tick_0_without_objects(room_document):
    scenario = parse_scenario(room_document)
    settings = NodeSettings(lockstep_enabled=False, hold_until_first_task=True)
    with NodeThread(scenario, settings) as node:
        client = node.client()
        (reply,) = client.request(client.keys.prior_map(), None, 5.0)
        room = reply.message
        assert isinstance(room, PriorMap) and [s.name for s in room.structures] == ["pillar", "wall-north"]
        assert room.structures[0].shape == "cylinder" and room.bounds.y_max_m == 2.0
        assert node.world.tick_index == 0 and not any(o.symbol in reply.payload.decode() for o in scenario.objects)


def test_joint_state_timing_and_preemption(demo_scenario):
    """No JointState before the first MoveJoints; accepted at tick k, nothing moves at k; a
    second command pre-empts the first, which never reports done (P-6.3). The tester is the
    lockstep's only participant, so the world waits for it at every tick: the second command
    comes 0.5 s of simulated time into the first's 2 s, however slow the machine."""
    names = ["right_shoulder_yaw", "right_shoulder_pitch"]

    def move(command_id: int, positions_rad: list[float], duration_s: float):
        def send(agent: ScriptedAgent, tick: int) -> None:
            stamp_ns = tick * 50_000_000
            agent.send(
                agent.bus.keys.cmd_joints("gesturer"),
                MoveJoints(
                    header=agent.next_header(stamp_ns),
                    command_id=command_id,
                    joint_names=names,
                    positions_rad=positions_rad,
                    duration_s=duration_s,
                ),
            )

        return send

    settings = NodeSettings(participants=frozenset({"gesturer"}), wait_for=frozenset({"gesturer"}), max_sim_ns=None)
    with NodeThread(demo_scenario, settings) as node:
        client = node.client()
        joints = client.subscribe(client.keys.state_joints("gesturer"), capacity=10_000)
        rest = [node.world.joint_positions("gesturer")[n] for n in names]
        script = {2: move(1, [0.0, 0.0], 2.0), 12: move(2, [0.5, 0.5], 1.0)}
        agent = ScriptedAgent(client, "gesturer", script=script, until_tick=60)
        stop = threading.Event()
        runner = threading.Thread(target=agent.run, args=(stop,), daemon=True)
        runner.start()
        runner.join(60.0)
        stop.set()
        assert not runner.is_alive()
        seen: list[JointState] = [s.decode("state") for s in joints.drain()]
    states = [
        (tick, command_id, status) for kind, tick, _, command_id, status in (r for r in agent.record if r[0] == "state")
    ]
    assert states and states[0][0] == 2, "a JointState before the first MoveJoints, or not at its tick"
    first = seen[0]
    assert first.status == "moving" and first.command_id == 1
    assert [dict(zip(first.joint_names, first.positions_rad))[n] for n in names] == rest  # not yet moved
    done = [s for s in seen if s.status == "done"]
    assert [s.command_id for s in done] == [2], [(s.command_id, s.status) for s in seen]
