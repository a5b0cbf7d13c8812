"""`anchoring demo`: the end-to-end part of the system that exists so far, as separate processes.

Until the gesturer, observer and recorder land (issues 6, 8, 9), the demo starts a Zenoh
router and the world simulator as their own OS processes on loopback, then acts as a client:
it follows the clock, captures both robots' cameras, drives the observer along a short path
and waits for it to arrive, all in simulation time. It says so when it runs.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from anchoring.processes import ManagedProcess, anchoring_command, start_router

WALL_TIMEOUT_S = 120.0


def _say(text: str) -> None:
    print(f"[demo] {text}", flush=True)


def _latest(subscription, kind: type):
    messages = [sample.decode() for sample in subscription.drain()]
    messages = [m for m in messages if isinstance(m, kind)]
    return messages[-1] if messages else None


def run_demo(scenario_path: Path, rate: str, out_dir: Path) -> dict:
    from protocol.bus_config import BusConfig
    from protocol.messages import (
        CameraFrame,
        CameraRequest,
        Clock,
        FollowPath,
        Header,
        MotionState,
        Point2D,
        PositioningPose,
    )
    from protocol.zenoh_bus import ZenohBus
    from world_sim.scenario import load_scenario

    scenario = load_scenario(scenario_path)
    observer_id = scenario.observer.agent_id
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    _say("the anchoring dialogue (gesturer, observer, recorder) is not built yet; this demo runs the world only")
    router, endpoint = start_router(out_dir)
    world = None
    try:
        world = ManagedProcess(
            "world",
            anchoring_command("world", "--scenario", str(scenario_path), "--rate", rate, "--lockstep", "none",
                              "--connect", endpoint),
            out_dir / "world.log",
        )
        with ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
            keys = bus.keys
            clock = bus.subscribe(keys.clock(), capacity=1)
            motion = bus.subscribe(keys.state_motion(observer_id), capacity=256)
            ips = bus.subscribe(keys.ips(observer_id), capacity=1)
            world.wait_for(lambda: clock.inbox.received > 0, WALL_TIMEOUT_S, "clock")
            _say("world is up: clock running")

            frames = {}
            for agent in (scenario.gesturer.agent_id, observer_id):
                request = CameraRequest(header=Header(sender="operator", seq=len(frames), stamp_ns=0))
                replies = bus.request(keys.camera(agent), request, timeout_s=30.0)
                frame = next((r.message for r in replies if isinstance(r.message, CameraFrame)), None)
                if frame is None:
                    raise RuntimeError(f"no camera frame from {agent}: {replies}")
                frames[agent] = {
                    "width_px": frame.calibration.width,
                    "height_px": frame.calibration.height,
                    "rgb_bytes": len(frame.rgb.data),
                    "depth_bytes": len(frame.depth.data) if frame.depth else 0,
                }
                _say(f"camera of {agent}: {frame.calibration.width} x {frame.calibration.height}, "
                     f"depth {'yes' if frame.depth else 'no'}")

            world.wait_for(lambda: len(ips.inbox) > 0, WALL_TIMEOUT_S, "positioning")
            pose = _latest(ips, PositioningPose).pose
            goal = Point2D(x_m=pose.x_m + 0.5 * math.cos(pose.yaw_rad), y_m=pose.y_m + 0.5 * math.sin(pose.yaw_rad))
            start_clock = _latest(clock, Clock) or clock.get(5.0).decode()
            bus.publish(keys.cmd_path(observer_id), FollowPath(
                header=Header(sender="operator", seq=10, stamp_ns=start_clock.sim_time_ns), command_id=1,
                waypoints=[goal], linear_speed_m_s=0.4, angular_speed_rad_s=0.5))
            final: list[MotionState] = []

            def arrived() -> bool:
                for sample in motion.drain():
                    state = sample.decode()
                    if isinstance(state, MotionState) and state.status in ("arrived", "blocked", "rejected", "preempted"):
                        final.append(state)
                return bool(final)

            world.wait_for(arrived, WALL_TIMEOUT_S, "the observer's arrival")
            end_ns = final[0].header.stamp_ns
            _say(f"observer drove 0.5 m: {final[0].status} after {(end_ns - start_clock.sim_time_ns) / 1e9:.2f} s sim time")
        summary = {
            "success": final[0].status == "arrived",
            "scope": "world only (router + world processes); the anchoring agents are not built yet",
            "wall_time_s": round(time.monotonic() - started, 2),
            "sim_time_s": round(end_ns / 1e9, 3),
            "cameras": frames,
            "motion": final[0].status,
            "logs": str(out_dir),
        }
    finally:
        if world is not None:
            world.stop()
        router.stop()
    return summary


def demo_command(args: argparse.Namespace) -> int:
    summary = run_demo(Path(args.scenario), args.rate, Path(args.out))
    text = json.dumps(summary, indent=2)
    print(text)
    if args.summary_json:
        Path(args.summary_json).write_text(text + "\n", encoding="utf-8")
    return 0 if summary["success"] else 1


def register_demo(registry) -> None:
    parser = registry.add("demo", "run the system end to end as separate processes on loopback", demo_command)
    parser.add_argument("--scenario", default="scenarios/demo.yaml")
    parser.add_argument("--rate", default="max", help="real-time factor, or 'max' (default)")
    parser.add_argument("--out", default="out/demo", help="where logs (and later recordings) go")
    parser.add_argument("--summary-json", metavar="PATH", help="also write the summary here")
