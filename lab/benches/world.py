"""`anchoring bench world`: camera frame cost and the real-time factor at full speed.

- ``render_ms_320`` / ``render_ms_640``: one OA RGB-D frame as the camera queryable makes it
  (render, depth sensor model, RGB PNG and 16-bit depth PNG), median over repetitions.
- ``rtf_core``: simulated seconds per wall second stepping the core alone, both robots driving
  back and forth between two free poses, no camera traffic.
- ``rtf_node_memory``: the same through the world node at ``--rate max`` on an in-process
  MemoryBus (clock, positioning, truth and state publishing, no agents in the lockstep).
- ``rtf_max``: the same over real Zenoh on loopback, a listener subscribed to every key (as
  the recorder is). Goal: >= 10.
- ``render_ms_320_shadows``: the 320 x 240 frame with TinyRenderer shadows on (the baseline
  the default, shadows off, is compared with).
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

from world_sim.scenario import Scenario, load_scenario
from world_sim.sim import World

DEMO_SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"

# Two free poses per robot in the demo scenario; the robots shuttle between them.
SHUTTLES = {"gesturer": ((-1.6, -0.2), (-1.6, 1.2)), "observer": ((1.5, -1.5), (1.5, 0.0))}


def _frame_ms(world: World, width_px: int, height_px: int, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        frame = world.render(world.observer_id, width_px, height_px)
        frame.rgb_png()
        frame.depth_png_mm()
        samples.append((time.perf_counter() - start) * 1000.0)
        world.step()
    return statistics.median(samples)


def keep_moving(world: World, command_ids: dict[str, int]) -> None:
    """Send each idle robot to the other end of its shuttle."""
    for agent_id, (a, b) in SHUTTLES.items():
        state = world.motion_state(agent_id)
        if state.status != "moving":
            pose = world.robot_pose(agent_id)
            target = b if math.dist((pose.x_m, pose.y_m), a) < math.dist((pose.x_m, pose.y_m), b) else a
            command_ids[agent_id] += 1
            world.command_path(agent_id, command_ids[agent_id], [target], linear_speed_m_s=0.4, angular_speed_rad_s=1.0)


def rtf_core(scenario: Scenario, sim_seconds: float) -> float:
    with World.from_scenario(scenario) as world:
        ids = dict.fromkeys(SHUTTLES, 0)
        ticks = int(sim_seconds * 1e9 / world.tick_ns)
        start = time.perf_counter()
        for _ in range(ticks):
            keep_moving(world, ids)
            world.step()
            world.drain_events()
        wall = time.perf_counter() - start
        return ticks * world.tick_ns / 1e9 / wall


def run_bench(
    scenario_path: Path = DEMO_SCENARIO, repeats: int = 15, sim_seconds: float = 60.0, progress=print
) -> dict:
    scenario = load_scenario(scenario_path)
    results: dict = {"scenario": scenario.name, "tick_hz": scenario.tick_hz}
    with World.from_scenario(scenario) as world:
        progress("rendering 320 x 240 ...")
        results["render_ms_320"] = round(_frame_ms(world, 320, 240, repeats), 2)
        progress("rendering 640 x 480 ...")
        results["render_ms_640"] = round(_frame_ms(world, 640, 480, repeats), 2)
        world.set_lighting(shadows=True)
        results["render_ms_320_shadows"] = round(_frame_ms(world, 320, 240, repeats), 2)
    progress(f"stepping the core for {sim_seconds:g} simulated seconds ...")
    results["rtf_core"] = round(rtf_core(scenario, sim_seconds), 1)
    from lab.benches.world_node import rtf_node, rtf_node_zenoh

    progress(f"stepping the node on a memory bus for {sim_seconds:g} simulated seconds ...")
    results["rtf_node_memory"] = round(rtf_node(scenario, sim_seconds), 1)
    progress(f"stepping the node over loopback Zenoh for {sim_seconds:g} simulated seconds ...")
    results["rtf_max"] = round(rtf_node_zenoh(scenario, sim_seconds), 1)
    results["rtf_goal"] = 10.0
    return results
