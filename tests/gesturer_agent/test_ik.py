"""IK of the GA arm: the commanded axis passes through the target (measured by forward kinematics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.gesturer.ik import (
    ArmSolution,
    Unreachable,
    angle_to_target_rad,
    arm_move_duration_s,
    pointing_ray_world,
    solve_arm,
    solve_pointing,
    target_side,
)
from protocol.messages.geometry import PlanarPose
from tests.described import gesturer_body

BODY = gesturer_body()  # the arms as the world describes them (P-6.7)


def random_case(rng: np.random.Generator) -> tuple[PlanarPose, np.ndarray]:
    """A GA pose and a floor-level target in its front half-plane, 0.4 to 4 m away."""
    base = PlanarPose(
        x_m=float(rng.uniform(-3, 3)), y_m=float(rng.uniform(-3, 3)), yaw_rad=float(rng.uniform(-math.pi, math.pi))
    )
    bearing = rng.uniform(-math.pi / 2 + 0.05, math.pi / 2 - 0.05)
    distance = rng.uniform(0.4, 4.0)
    local = np.array([distance * math.cos(bearing), distance * math.sin(bearing), rng.uniform(0.0, 0.3)])
    c, s = math.cos(base.yaw_rad), math.sin(base.yaw_rad)
    world = np.array([base.x_m + c * local[0] - s * local[1], base.y_m + s * local[0] + c * local[1], local[2]])
    return base, world


def test_random_reachable_targets_are_pointed_at_within_limits():
    rng = np.random.default_rng(6)
    errors = []
    for _ in range(500):
        base, target = random_case(rng)
        solution = solve_pointing(BODY, base, target)
        assert isinstance(solution, ArmSolution), solution
        arm = BODY.arm(solution.arm)
        assert all(j.within(q) for j, q in zip(arm.joints, solution.positions_rad))
        errors.append(angle_to_target_rad(arm, base, solution.positions_rad, target))
        side = target_side(base, target, 0.02)
        if side is not None:
            assert solution.arm == side  # the arm on the target's side
        _origin, direction = pointing_ray_world(arm, base, solution.positions_rad)
        assert np.allclose(direction, solution.direction_world, atol=1e-12)
    assert max(errors) < 1e-9, max(errors)


def test_target_straight_ahead_uses_the_preferred_arm():
    base = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    assert solve_pointing(BODY, base, np.array([2.0, 0.0, 0.0]), preferred_arm="right").arm == "right"
    assert solve_pointing(BODY, base, np.array([2.0, 0.0, 0.0]), preferred_arm="left").arm == "left"


def test_unreachable_targets_are_reported():
    base = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    behind = solve_pointing(BODY, base, np.array([-2.0, 0.0, 0.05]))
    assert isinstance(behind, Unreachable) and "shoulder_yaw" in behind.detail
    too_close = solve_arm(BODY.arm("right"), base, np.array([0.05, -0.1, 0.45]))
    assert isinstance(too_close, Unreachable) and "within the arm" in too_close.detail
    straight_up = solve_arm(BODY.arm("left"), base, np.array([0.2, 0.1, 3.0]))
    assert isinstance(straight_up, Unreachable) and "shoulder_pitch" in straight_up.detail
    # across the body beyond 45 deg: the right arm cannot, the left arm can
    left_target = np.array([0.5, 2.0, 0.0])
    assert isinstance(solve_arm(BODY.arm("right"), base, left_target), Unreachable)
    assert solve_pointing(BODY, base, left_target).arm == "left"
    with pytest.raises(ValueError):
        solve_arm(BODY.arm("left"), base, np.array([np.nan, 0.0, 0.0]))


def test_arm_move_duration_respects_joint_speed():
    arm = BODY.arm("left")
    duration = arm_move_duration_s(arm, arm.rest_joints_rad, (0.5, 0.2), speed_rad_s=10.0)
    assert duration >= abs(0.2 - arm.rest_joints_rad[1]) / arm.joints[1].max_speed_rad_s
    assert arm_move_duration_s(arm, (0.0, 0.0), (0.0, 0.0), 1.0) == 0.0
