"""What the gesturer's arm truly pointed at, from a recording's truth.

Issue 14 counts "a gesture that truth says points at another object" as the gesturer's
failure and issue 15 counts a wrong selection from a right gesture as the observer's; a
campaign tells the two apart with this. The true ray is the world's: the gesturer's base pose
and joint positions in TruthState, through the simulated body's arm geometry
(world_sim.kinematics, the tables the world itself moves the arm with). What it "points at" is
the free object whose centre is nearest the ray in angle, seen from the hand: the measure the
observer's selection also ranks candidates by (agents/observer/perception/selection.py), here
applied to the true ray and the true centres, so it judges the gesture alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.messages.world import TruthState
from world_sim.kinematics import GesturerBody, arm_ray_world


@dataclass(frozen=True)
class PointedObject:
    """The object nearest the true ray in angle (degrees, from the hand) and the requested
    symbol's own angle, None when the symbol is not on the floor."""

    symbol: str | None
    angle_deg: float
    target_angle_deg: float | None


def true_pointing_ray(truth: TruthState, body: GesturerBody, side: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(hand (3,), unit direction (3,)) of the gesturer's ``side`` arm in the world, metres;
    None when truth has no gesturer."""
    base = next((b for b in truth.bodies if b.body_kind == "gesturer"), None)
    if base is None:
        return None
    arm = body.arm(side)
    joints = dict(zip(truth.joint_names, truth.joint_positions_rad))
    yaw_rad, pitch_rad = (joints.get(name, rest) for name, rest in zip(arm.joint_names, arm.rest_joints_rad))
    return arm_ray_world(arm, base.x_m, base.y_m, base.yaw_rad, (yaw_rad, pitch_rad))


def most_raised_arm(truth: TruthState, body: GesturerBody) -> str:
    """The arm with the smallest pitch (pitch is positive downwards): the pointing one."""
    joints = dict(zip(truth.joint_names, truth.joint_positions_rad))

    def pitch_rad(side: str) -> float:
        arm = body.arm(side)
        return joints.get(arm.joint_names[1], arm.rest_joints_rad[1])

    return min(sorted(body.arms), key=pitch_rad)


def pointed_object(truth: TruthState, body: GesturerBody, side: str, symbol: str) -> PointedObject | None:
    """What the ``side`` arm points at in ``truth``; None without a gesturer or free objects."""
    ray = true_pointing_ray(truth, body, side)
    objects = [b for b in truth.bodies if b.body_kind == "object" and b.held_by is None]
    if ray is None or not objects:
        return None
    hand, direction = ray
    centres = np.array([[b.x_m, b.y_m, b.z_m] for b in objects]) - hand
    cosines = (centres @ direction) / np.maximum(np.linalg.norm(centres, axis=1), 1e-12)
    angles_deg = np.degrees(np.arccos(np.clip(cosines, -1.0, 1.0)))
    best = int(np.argmin(angles_deg))
    target = [float(a) for a, b in zip(angles_deg, objects) if b.symbol == symbol]
    return PointedObject(
        symbol=objects[best].symbol,
        angle_deg=round(float(angles_deg[best]), 2),
        target_angle_deg=round(min(target), 2) if target else None,
    )
