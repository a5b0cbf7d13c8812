"""What truth says the gesturer's arm points at (recordings/gesture_truth.py), on poses built
with the world's own kinematics: the judge of issue 14's "a gesture that truth says points at
another object"."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.messages import Header
from protocol.messages.world import TruthBody, TruthState
from recordings.gesture_truth import most_raised_arm, pointed_object, true_pointing_ray
from world_sim.kinematics import arm_joints_for_direction, default_gesturer_body

BODY = default_gesturer_body()


def _truth(base_xy_yaw: tuple[float, float, float], aim_at_m: tuple[float, float, float], side: str = "right"):
    """A TruthState with the gesturer at ``base_xy_yaw`` (m, m, rad) pointing its ``side`` arm
    from the shoulder at ``aim_at_m``, the other arm at rest, and three objects."""
    x_m, y_m, yaw_rad = base_xy_yaw
    arm = BODY.arm(side)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    shoulder = rotation @ np.asarray(arm.shoulder_xyz_m) + np.array([x_m, y_m, 0.0])
    joints = {}
    for other in BODY.arms.values():
        joints.update(zip(other.joint_names, other.rest_joints_rad))
    joints.update(zip(arm.joint_names, arm_joints_for_direction(rotation.T @ (np.asarray(aim_at_m) - shoulder))))
    objects = [("car", 1.5, 0.0), ("duck", 1.5, 0.4), ("teddy", 0.0, 2.0)]
    bodies = [TruthBody(handle="robot-gesturer", body_kind="gesturer", x_m=x_m, y_m=y_m, z_m=0.0, yaw_rad=yaw_rad)]
    bodies += [
        TruthBody(handle=f"object-{n}", body_kind="object", symbol=n, x_m=ox, y_m=oy, z_m=0.05, yaw_rad=0.0)
        for n, ox, oy in objects
    ]
    return TruthState(
        header=Header(stamp_ns=1, sender="world", seq=1),
        bodies=bodies,
        joint_names=list(joints),
        joint_positions_rad=list(joints.values()),
    )


@pytest.mark.parametrize("side", ["left", "right"])
def test_the_arm_aimed_at_an_object_points_at_it_and_not_at_its_neighbour(side):
    truth = _truth((0.0, 0.0, 0.0), (1.5, 0.4, 0.05), side)
    assert most_raised_arm(truth, BODY) == side
    aimed = pointed_object(truth, BODY, side, "car")
    assert aimed is not None and aimed.symbol == "duck"
    assert aimed.angle_deg < 2.0  # aimed from the shoulder, judged from the hand: nearly on the ray
    assert aimed.target_angle_deg is not None and aimed.target_angle_deg > 10.0


def test_the_ray_turns_with_the_base():
    # The same objects seen from a base turned +90 deg at (1.5, -1.5): the car straight ahead.
    truth = _truth((1.5, -1.5, math.pi / 2), (1.5, 0.0, 0.05))
    hand, direction = true_pointing_ray(truth, BODY, "right")
    assert np.linalg.norm(direction) == pytest.approx(1.0)
    assert hand[1] > -1.5 and 0.0 < hand[2] < BODY.height_m  # an arm's length ahead, below the head
    assert direction[1] > 0.9  # along world +y, where the base faces
    aimed = pointed_object(truth, BODY, "right", "car")
    assert aimed is not None and aimed.symbol == "car" and aimed.target_angle_deg == aimed.angle_deg


def test_without_a_gesturer_or_a_free_object_nothing_is_pointed_at():
    truth = _truth((0.0, 0.0, 0.0), (1.5, 0.0, 0.05))
    nobody = truth.model_copy(update={"bodies": [b for b in truth.bodies if b.body_kind != "gesturer"]})
    assert pointed_object(nobody, BODY, "right", "car") is None
    held = [b.model_copy(update={"held_by": "observer"}) if b.body_kind == "object" else b for b in truth.bodies]
    assert pointed_object(truth.model_copy(update={"bodies": held}), BODY, "right", "car") is None
    absent = pointed_object(truth, BODY, "right", "ball")
    assert absent is not None and absent.symbol == "car" and absent.target_angle_deg is None
