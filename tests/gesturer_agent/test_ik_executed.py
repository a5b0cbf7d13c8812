"""Executed gestures in the pybullet world: the arm link's axis vs the true target centroid.

The GA solves IK from its positioning-system pose (noisy, as live); the test measures, from
truth, the angle between the executed arm link's x axis (the arm, world_sim/bodies.py) and the
ray from the true shoulder to the true object centroid. The planner assumes a vMF pointing
error with kappa = 65, whose median angle is sqrt(2 ln 2 / kappa) = 8.4 deg; the executed
error must be well inside it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agents.gesturer.ik import ArmSolution, solve_pointing
from agents.planning.pointing import PAPER_KAPPA
from protocol.messages.geometry import PlanarPose
from world_sim.description import described_body
from world_sim.scenario import load_scenario
from world_sim.sim import World

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"


def executed_angle_rad(world: World, solution: ArmSolution, target_m: np.ndarray) -> float:
    # World has no public link-frame accessor; the test (never the agent) reads pybullet.
    client = world._client
    uid = world.robot_uid(world.gesturer_id)
    link = world._robots[world.gesturer_id].joint_index[solution.joint_names[1]]  # the pitch joint moves the arm link
    state = client.getLinkState(uid, link, computeForwardKinematics=True)
    origin = np.array(state[4])
    axis = np.array(client.getMatrixFromQuaternion(state[5])).reshape(3, 3)[:, 0]
    to_target = target_m - origin
    return math.acos(float(np.clip(axis @ to_target / np.linalg.norm(to_target), -1.0, 1.0)))


@pytest.fixture(scope="module")
def world():
    with World.from_scenario(load_scenario(DEMO)) as w:
        yield w


def test_executed_pointing_error_is_inside_the_planner_model(world, record_property):
    rng = np.random.default_rng(61)
    ga = world.gesturer_id
    exact, noisy = [], []
    for symbol in world.object_symbols:
        target = np.asarray(world.object_centroid_world(symbol), dtype=float)
        for _ in range(6):
            distance, bearing = rng.uniform(0.6, 1.6), rng.uniform(-math.pi, math.pi)
            x, y = target[0] - distance * math.cos(bearing), target[1] - distance * math.sin(bearing)
            yaw = bearing + rng.uniform(-0.4, 0.4)  # roughly facing the target, as the planner ends
            world.set_robot_pose(ga, x, y, yaw, check=False)
            world.step(1)
            for poses, pose in ((exact, world.robot_pose(ga)), (noisy, world.positioning_pose(ga))):
                solution = solve_pointing(
                    described_body(world.scenario, world.gesturer_id),
                    PlanarPose(x_m=pose.x_m, y_m=pose.y_m, yaw_rad=pose.yaw_rad),
                    target,
                )
                assert isinstance(solution, ArmSolution), solution.detail
                world.set_arm_joints(ga, dict(zip(solution.joint_names, solution.positions_rad)))
                poses.append(executed_angle_rad(world, solution, target))
    vmf_median_rad = math.sqrt(2.0 * math.log(2.0) / PAPER_KAPPA)
    record_property("executed_error_exact_pose_max_deg", math.degrees(max(exact)))
    record_property("executed_error_ips_pose_mean_deg", math.degrees(float(np.mean(noisy))))
    record_property("executed_error_ips_pose_p95_deg", math.degrees(float(np.quantile(noisy, 0.95))))
    print(
        f"executed pointing error: exact pose max {math.degrees(max(exact)):.4f} deg; "
        f"IPS pose mean {math.degrees(float(np.mean(noisy))):.2f} deg, "
        f"p95 {math.degrees(float(np.quantile(noisy, 0.95))):.2f} deg;"
        f" vMF median {math.degrees(vmf_median_rad):.2f} deg"
    )
    assert max(exact) < math.radians(0.05)
    assert float(np.quantile(noisy, 0.95)) < vmf_median_rad


def test_planned_pose_and_executed_gesture_for_every_demo_object(record_property):
    """The Done-when chain minus the detector: plan from a perfect sighting, stand at the
    planned pose in the world, solve IK from the positioning system, execute, measure.
    Its own world, so the positioning noise drawn does not depend on which tests ran before."""
    with World.from_scenario(load_scenario(DEMO)) as world:
        _planned_pose_case(world, record_property)


def _planned_pose_case(world: World, record_property) -> None:
    from agents.gesturer.pointing_pose import plan_pointing_pose
    from agents.gesturer.policy_types import PlanPointingPose, Sighting
    from agents.gesturer.settings import GesturerSettings
    from tests.described import gesturer_scene

    scenario = world.scenario
    params = gesturer_scene(GesturerSettings(), scenario)
    symbols = [o.symbol for o in scenario.objects]
    sighted = np.array([[o.pose.x_m, o.pose.y_m, o.height_m / 2.0] for o in scenario.objects])
    start = scenario.gesturer.start
    ga = world.gesturer_id
    errors = {}
    for index, symbol in enumerate(symbols):
        intent = PlanPointingPose(
            1, symbol, 1, PlanarPose(x_m=start.x_m, y_m=start.y_m, yaw_rad=start.yaw_rad), Sighting(sighted, index), ()
        )
        event, _ = plan_pointing_pose(
            intent, params, observer_xy_m=(scenario.observer.start.x_m, scenario.observer.start.y_m)
        )
        assert event.plan is not None, event.reason
        goal = event.plan.goal
        world.set_robot_pose(ga, goal.x_m, goal.y_m, goal.yaw_rad, check=False)
        world.step(1)
        ips = world.positioning_pose(ga)
        solution = solve_pointing(
            described_body(world.scenario, world.gesturer_id),
            PlanarPose(x_m=ips.x_m, y_m=ips.y_m, yaw_rad=ips.yaw_rad),
            sighted[index],
        )
        assert isinstance(solution, ArmSolution), solution.detail
        world.set_arm_joints(ga, dict(zip(solution.joint_names, solution.positions_rad)))
        errors[symbol] = executed_angle_rad(
            world, solution, np.asarray(world.object_centroid_world(symbol), dtype=float)
        )
    vmf_median_rad = math.sqrt(2.0 * math.log(2.0) / PAPER_KAPPA)
    print(
        "executed error at the planned pose: " + ", ".join(f"{s} {math.degrees(e):.2f} deg" for s, e in errors.items())
    )
    for symbol, error in errors.items():
        record_property(f"executed_error_{symbol}_deg", math.degrees(error))
        assert error < vmf_median_rad, (symbol, math.degrees(error))
