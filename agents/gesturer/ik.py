"""Inverse kinematics of the GA's pointing arm: which arm, and the joint angles (paper Sec. IV).

The arm is a straight pointer with a two-joint shoulder, as the robot's description says
(P-6.7, protocol/kinematics.py; the simulated GA: yaw about the base z axis, then pitch about
the yawed y axis, positive lowering the arm). Pointing means
the arm's axis passes through the target's 3-D centroid, so the pointing direction is the unit
vector from the shoulder to the target, and the joint angles follow in closed form (a two-joint
spherical shoulder has exactly one solution with pitch in [-90, 90] deg; no optimizer needed).
What remains is the choice of arm and the joint limits, which is all this module adds.

Measured in the pybullet world (tests/gesturer_agent/test_ik_executed.py, demo scenario, 36
gestures at 0.6-1.6 m): the executed arm link is on the shoulder-to-centroid ray to within
1e-4 deg when the GA knows its pose exactly; solved from the positioning system's noisy pose
(sigma 2 cm, 2 deg) the error is 1.76 deg mean and 4.95 deg at the 95th percentile, inside the
planner's vMF model (kappa = 65: median 8.4 deg), so the two agree. At the planner's chosen
pose for each of the six demo objects, one positioning reading each: 0.07 to 3.1 deg.

Frames: world (z up, floor z = 0); robot base at a floor pose (x_m, y_m, yaw_rad), x forward,
y left. Lengths in metres, angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.kinematics import ArmKinematics, RobotBody, arm_joints_for_direction, arm_ray_base, base_to_world
from protocol.messages.geometry import PlanarPose

ARMS: tuple[str, str] = ("left", "right")


@dataclass(frozen=True)
class ArmSolution:
    """Joint angles that point ``arm`` at the target, and the ray they produce (world frame).

    ``positions_rad`` is in the order of ``joint_names`` (yaw, pitch); ``direction_world`` (3,)
    is the unit arm axis; ``distance_m`` from the shoulder to the target.
    """

    arm: str
    joint_names: tuple[str, ...]
    positions_rad: tuple[float, ...]
    shoulder_world_m: np.ndarray
    direction_world: np.ndarray
    distance_m: float


@dataclass(frozen=True)
class Unreachable:
    """No arm can point at the target; ``reasons`` says why, per arm tried."""

    reasons: tuple[str, ...]

    @property
    def detail(self) -> str:
        return "; ".join(self.reasons)


def shoulder_world(arm: ArmKinematics, base: PlanarPose) -> np.ndarray:
    """Shoulder joint centre in the world (3,), metres."""
    return (base_to_world(base.x_m, base.y_m, base.yaw_rad) @ np.array([*arm.shoulder_xyz_m, 1.0]))[:3]


def pointing_ray_world(
    arm: ArmKinematics, base: PlanarPose, positions_rad: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics: (shoulder origin (3,), unit arm direction (3,)) in the world."""
    rotation = base_to_world(base.x_m, base.y_m, base.yaw_rad)[:3, :3]
    return shoulder_world(arm, base), rotation @ arm_ray_base(arm, positions_rad)[1]


def angle_to_target_rad(
    arm: ArmKinematics, base: PlanarPose, positions_rad: tuple[float, ...], target_world_m: np.ndarray
) -> float:
    """Angle (rad) between the arm axis at ``positions_rad`` and the shoulder-to-target ray."""
    origin, direction = pointing_ray_world(arm, base, positions_rad)
    to_target = np.asarray(target_world_m, dtype=float) - origin
    # atan2 of |cross| and dot stays accurate near zero, where acos of the cosine does not.
    return math.atan2(float(np.linalg.norm(np.cross(direction, to_target))), float(direction @ to_target))


def solve_arm(arm: ArmKinematics, base: PlanarPose, target_world_m: np.ndarray) -> ArmSolution | Unreachable:
    """Joint angles of ``arm`` whose axis passes through ``target_world_m`` (3,), or why not.

    Unreachable when a joint limit would be exceeded, or when the target is within the arm's
    own length of the shoulder (the arm would run into it rather than point at it).
    """
    target = np.asarray(target_world_m, dtype=float)
    if target.shape != (3,) or not np.isfinite(target).all():
        raise ValueError(f"target_world_m must be a finite (3,) vector, got {target!r}")
    shoulder = shoulder_world(arm, base)
    to_target = target - shoulder
    distance_m = float(np.linalg.norm(to_target))
    if distance_m <= arm.length_m:
        return Unreachable(
            (f"{arm.side} arm: target {distance_m:.3f} m from the shoulder, within the arm's {arm.length_m} m",)
        )
    rotation = base_to_world(base.x_m, base.y_m, base.yaw_rad)[:3, :3]
    positions_rad = arm_joints_for_direction(arm, (rotation.T @ to_target).tolist())
    problems = [
        f"{arm.side} arm: {joint.name} {math.degrees(value):.1f} deg outside "
        f"[{math.degrees(joint.lower_rad):.1f}, {math.degrees(joint.upper_rad):.1f}] deg"
        for joint, value in zip(arm.joints, positions_rad, strict=True)
        if not joint.within(value)
    ]
    if problems:
        return Unreachable(tuple(problems))
    return ArmSolution(
        arm=arm.side,
        joint_names=arm.joint_names,
        positions_rad=positions_rad,
        shoulder_world_m=shoulder,
        direction_world=to_target / distance_m,
        distance_m=distance_m,
    )


def target_side(base: PlanarPose, target_world_m: np.ndarray, tie_m: float) -> str | None:
    """ "left" or "right" of the body's forward axis; None within ``tie_m`` of it (m)."""
    local = np.linalg.inv(base_to_world(base.x_m, base.y_m, base.yaw_rad)) @ np.array(
        [*np.asarray(target_world_m, float), 1.0]
    )
    if local[1] > tie_m:
        return "left"
    if local[1] < -tie_m:
        return "right"
    return None


def solve_pointing(
    body: RobotBody,
    base: PlanarPose,
    target_world_m: np.ndarray,
    preferred_arm: str = "right",
    tie_m: float = 0.02,
) -> ArmSolution | Unreachable:
    """Point with the arm on the target's side (``preferred_arm`` when the target is straight
    ahead within ``tie_m``); the other arm only if the first cannot reach. The far arm would
    cross the torso and be hidden from an observer on the target's side (paper Sec. V-B)."""
    if preferred_arm not in ARMS:
        raise ValueError(f"preferred_arm must be one of {ARMS}, not {preferred_arm!r}")
    first = target_side(base, target_world_m, tie_m) or preferred_arm
    order = (first, "left" if first == "right" else "right")
    reasons: list[str] = []
    for side in order:
        solution = solve_arm(body.arm(side), base, target_world_m)
        if isinstance(solution, ArmSolution):
            return solution
        reasons.extend(solution.reasons)
    return Unreachable(tuple(reasons))


def arm_move_duration_s(
    arm: ArmKinematics, start_rad: tuple[float, ...], goal_rad: tuple[float, ...], speed_rad_s: float
) -> float:
    """Time (s), rounded up to 10 ms, for a linear joint move at ``speed_rad_s`` on the joint that moves most,
    never above a joint's own limit (the world refuses faster moves, P-6.3)."""
    if not speed_rad_s > 0.0:
        raise ValueError(f"speed_rad_s must be positive, got {speed_rad_s}")
    duration_s = 0.0
    for joint, start, goal in zip(arm.joints, start_rad, goal_rad, strict=True):
        speed = min(speed_rad_s, joint.max_speed_rad_s)
        duration_s = max(duration_s, abs(goal - start) / speed)
    return math.ceil(duration_s * 100.0) / 100.0  # up to 10 ms, so rounding never exceeds a speed limit
