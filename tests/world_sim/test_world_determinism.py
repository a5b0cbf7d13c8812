"""Same scenario and seed: byte-identical truth and sensor outputs; another seed: other noise."""

from __future__ import annotations

import hashlib
import json
import math

from world_sim.sim import World


def _session(scenario, seed=None) -> list[str]:
    """A scripted session; returns digests of everything the world produced, in order."""
    out: list[str] = []
    with World.from_scenario(scenario, seed) as world:
        world.command_path(
            world.observer_id,
            1,
            [(1.0, -1.0), (0.8, -1.2)],
            final_yaw_rad=2.0,
            linear_speed_m_s=0.4,
            angular_speed_rad_s=0.8,
        )
        world.command_path(world.gesturer_id, 1, [(-1.2, -0.5)], linear_speed_m_s=0.3, angular_speed_rad_s=0.5)
        world.command_joints(world.gesturer_id, 1, {"right_shoulder_pitch": 0.3, "right_shoulder_yaw": -0.4}, 1.5)
        for tick in range(120):
            world.step()
            for agent in world.agent_ids:
                pose = world.positioning_pose(agent)
                out.append(f"{agent}:{pose.x_m!r}:{pose.y_m!r}:{pose.yaw_rad!r}")
            if tick % 40 == 0:
                for agent in world.agent_ids:
                    frame = world.render(agent)
                    out.append(hashlib.sha256(frame.rgb_png()).hexdigest())
                    if frame.depth_m is not None:
                        out.append(hashlib.sha256(frame.depth_png_mm()).hexdigest())
            out.append(json.dumps(world.truth(), sort_keys=True))
            out.extend(repr(e) for e in world.drain_events())
        world.shuffle(1)
        out.append(json.dumps(world.truth(), sort_keys=True))
    return out


def test_two_runs_are_byte_identical(demo_scenario):
    assert _session(demo_scenario) == _session(demo_scenario)


def test_another_seed_changes_the_noise_not_the_truth(demo_scenario):
    first, other = _session(demo_scenario), _session(demo_scenario, seed=demo_scenario.seed + 1)
    positioning = [line for line in first if line.startswith(("gesturer:", "observer:"))]
    positioning_other = [line for line in other if line.startswith(("gesturer:", "observer:"))]
    assert positioning != positioning_other
    truth = [line for line in first if line.startswith("{") and '"tick": 119' in line]
    truth_other = [line for line in other if line.startswith("{") and '"tick": 119' in line]
    assert json.loads(truth[0])["robots"] == json.loads(truth_other[0])["robots"]


def test_positioning_noise_has_the_configured_size(world):
    spec = world.scenario.positioning
    errors = []
    for _ in range(400):
        world.step()
        noisy, exact = world.positioning_pose(world.observer_id), world.robot_pose(world.observer_id)
        errors.append((noisy.x_m - exact.x_m, math.remainder(noisy.yaw_rad - exact.yaw_rad, math.tau)))
    xs = [e[0] for e in errors]
    yaws = [e[1] for e in errors]
    std = lambda values: (sum(v * v for v in values) / len(values)) ** 0.5
    assert 0.8 * spec.sigma_xy_m < std(xs) < 1.2 * spec.sigma_xy_m
    assert 0.8 * spec.sigma_yaw_rad < std(yaws) < 1.2 * spec.sigma_yaw_rad
    assert world.positioning_pose(world.observer_id) == world.positioning_pose(world.observer_id)
