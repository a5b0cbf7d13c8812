"""Two processes over loopback Zenoh: `anchoring router` and `anchoring world`; the test is a client.

It queries a camera frame, sends a path, and sees the robot arrive; and it takes part in the
lockstep over Zenoh. Every process the test starts is stopped by the test (anchoring.processes:
SIGTERM to the process group, then SIGKILL after a grace period).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from anchoring.processes import ManagedProcess, anchoring_command, start_router
from protocol.bus import poll_until
from protocol.bus_config import BusConfig
from protocol.messages import CameraFrame, CameraRequest, Clock, FollowPath, MotionState, PositioningPose, TickAck
from protocol.messages.geometry import Point2D
from world_sim.camera import decode_depth_png_mm, decode_rgb_png

from .world_sim_helpers import header

pytestmark = pytest.mark.process

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"


def _world(tmp_path: Path, endpoint: str, *flags: str) -> ManagedProcess:
    argv = anchoring_command("world", "--scenario", str(DEMO), "--mode", "client", "--connect", endpoint, *flags)
    return ManagedProcess("world", argv, tmp_path / "world.log")


def test_world_process_serves_camera_and_motion(tmp_path):
    from protocol.zenoh_bus import ZenohBus

    router, endpoint = start_router(tmp_path)
    with router, _world(tmp_path, endpoint, "--rate", "4", "--lockstep", "none", "--start", "now") as world:
        world.wait_for_output("ready", 30.0)
        with ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
            clock = bus.subscribe(bus.keys.clock(), capacity=1)
            motion = bus.subscribe(bus.keys.state_motion("observer"))
            ips = bus.subscribe(bus.keys.ips("observer"), capacity=1)
            first = clock.get(30.0)
            assert first is not None, world.output()
            assert isinstance(first.decode("clock"), Clock)

            replies = bus.request(
                bus.keys.camera("observer"), CameraRequest(header=header("tester"), width_px=640, height_px=480), 20.0
            )
            assert len(replies) == 1 and isinstance(replies[0].message, CameraFrame), world.output()
            frame = replies[0].message
            assert decode_rgb_png(frame.rgb.data).shape == (480, 640, 3)
            assert decode_depth_png_mm(frame.depth.data).shape == (480, 640)

            goal = (1.5, -0.9)
            bus.publish(
                bus.keys.cmd_path("observer"),
                FollowPath(
                    header=header("tester"),
                    command_id=1,
                    waypoints=[Point2D(x_m=goal[0], y_m=goal[1])],
                    final_yaw_rad=1.57,
                    linear_speed_m_s=0.5,
                    angular_speed_rad_s=1.0,
                ),
            )
            statuses: list[str] = []

            def arrived() -> bool:
                statuses.extend(
                    m.status for m in (s.decode("state") for s in motion.drain()) if isinstance(m, MotionState)
                )
                return "arrived" in statuses

            assert poll_until(arrived, 30.0), statuses
            assert statuses[0] == "accepted"

            def at_goal() -> bool:
                sample = ips.get(1.0)
                pose = sample.decode("ips") if sample is not None else None
                return (
                    isinstance(pose, PositioningPose)
                    and abs(pose.pose.x_m - goal[0]) < 0.15
                    and abs(pose.pose.y_m - goal[1]) < 0.15
                )

            assert poll_until(at_goal, 10.0)
        assert world.stop() == 0, world.output()


def test_world_process_lockstep_over_zenoh(tmp_path):
    """The world waits for a participant's acks over Zenoh, and stops waiting when its
    liveliness token goes away."""
    from protocol.zenoh_bus import ZenohBus

    router, endpoint = start_router(tmp_path)
    with router, ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
        clock = bus.subscribe(bus.keys.clock())
        token = bus.declare_presence("observer")
        with _world(
            tmp_path, endpoint, "--rate", "max", "--lockstep", "observer", "--wait-for", "observer", "--start", "now"
        ) as world:
            ticks_seen: list[int] = []
            for expected in range(6):
                while True:
                    sample = clock.get(30.0)
                    assert sample is not None, world.output()
                    message = sample.decode("clock")
                    assert message.tick <= expected, (
                        f"the world ran ahead: tick {message.tick} before the ack of {expected - 1}"
                    )
                    if message.tick == expected:
                        break
                if expected > 0:  # Clock(0) went out before the world saw anyone (and is re-sent as it was)
                    assert message.participants == ["observer"]
                ticks_seen.append(message.tick)
                bus.publish(
                    bus.keys.lockstep("observer"),
                    TickAck(header=header("observer", seq=expected), tick=expected, wake_seen=0),
                )
            assert ticks_seen == list(range(6))
            token.close()
            assert poll_until(lambda: any(s.decode("clock").tick > 100 for s in clock.drain()), 30.0)
            assert world.stop() == 0, world.output()


def test_world_holds_tick_0_until_the_first_task_and_serves_body_and_map_meanwhile(tmp_path):
    """P-4.14: by default nothing of tick 0 goes out before a task (or link message) to an agent;
    the robot descriptions and the prior map are answered before (P-6.7, P-6.8)."""
    from protocol.messages import PriorMap, RobotDescription, TaskRequest
    from protocol.zenoh_bus import ZenohBus

    router, endpoint = start_router(tmp_path)
    with router, _world(tmp_path, endpoint, "--rate", "max", "--lockstep", "none") as world:
        world.wait_for_output("ready", 30.0)
        with ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
            clock = bus.subscribe(bus.keys.clock())
            ips = bus.subscribe(bus.keys.ips_all())
            (description,) = bus.request(bus.keys.description("gesturer"), None, 20.0)
            assert isinstance(description.message, RobotDescription), world.output()
            assert description.message.arms[0].joints[0].origin.z_m == 0.455
            (room,) = bus.request(bus.keys.prior_map(), None, 20.0)
            assert isinstance(room.message, PriorMap) and room.message.bounds.x_max_m == 2.0
            assert clock.get(1.0) is None and ips.get(0.1) is None, "tick 0 went out before any task"
            bus.publish(
                bus.keys.task("observer"),
                TaskRequest(header=header("operator"), task_id="t-1", action="pick_up", symbol="car"),
            )
            first = clock.get(30.0)
            assert first is not None and first.decode("clock").tick == 0, world.output()
            assert ips.drain(), "tick 0's positioning comes with its Clock"
        assert world.stop() == 0, world.output()
