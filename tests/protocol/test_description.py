"""The robot descriptions and the prior map the world serves (P-6.7, P-6.8), and the body an
agent builds from them (protocol/kinematics.py): the same arms, camera and reach the world
simulates, checked against world_sim's own tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.codec import decode, encode
from protocol.kinematics import (
    ArmKinematics,
    Joint,
    arm_joints_for_direction,
    arm_ray_base,
    body_from_description,
    frame_matrix,
)
from protocol.messages import MapBounds, PriorMap, RobotDescription
from tests.described import demo_scenario, gesturer_body, observer_description, prior_map
from world_sim import kinematics as world_kinematics
from world_sim.description import described_body
from world_sim.scenario import parse_scenario


def test_the_gesturers_arms_point_where_the_world_points_them():
    """Forward kinematics from the description equals the world's own, for random joints."""
    body = gesturer_body()
    world_body = world_kinematics.default_gesturer_body()
    rng = np.random.default_rng(5)
    for side in ("left", "right"):
        arm, spec = body.arm(side), world_body.arm(side)
        assert arm.joint_names == spec.joint_names and arm.rest_joints_rad == spec.rest_joints_rad
        assert arm.shoulder_xyz_m == spec.shoulder_xyz_m and arm.length_m == spec.length_m
        for joint, limits in zip(arm.joints, spec.joints):
            assert (joint.lower_rad, joint.upper_rad, joint.max_speed_rad_s) == (
                limits.lower_rad,
                limits.upper_rad,
                limits.max_speed_rad_s,
            )
        for _ in range(200):
            q = tuple(rng.uniform(j.lower_rad, j.upper_rad) for j in arm.joints)
            origin, direction = arm_ray_base(arm, q)
            np.testing.assert_allclose(origin, spec.shoulder_xyz_m, atol=1e-12)
            np.testing.assert_allclose(direction, world_kinematics.arm_direction(*q), atol=1e-12)
            np.testing.assert_allclose(arm_joints_for_direction(arm, direction), q, atol=1e-9)


def test_shoulder_height_is_the_worlds_not_the_papers():
    """docs/planning.md's 0.43 m is the paper's NAO; the simulated GA's shoulder is 0.455 m."""
    assert gesturer_body().shoulder_height_m == pytest.approx(0.455)


def test_a_chain_of_another_shape_is_solved_numerically():
    """IK is not tied to the simulated shoulder: a pitch-then-yaw arm with a flipped axis."""
    arm = ArmKinematics(
        "left",
        (
            Joint("pitch", (0.0, 0.1, 0.5), (0.0, -1.0, 0.0), -1.5, 1.5, 2.0, 0.0),
            Joint("yaw", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), -2.0, 2.0, 2.0, 0.0),
        ),
        (1.0, 0.0, 0.0),
        0.2,
        0.02,
    )
    target = np.array([0.6, 0.3, -0.4])
    q = arm_joints_for_direction(arm, target)
    _, direction = arm_ray_base(arm, q)
    assert math.degrees(math.acos(np.clip(direction @ target / np.linalg.norm(target), -1, 1))) < 1e-3


def test_the_camera_mounts_are_the_worlds():
    scenario = demo_scenario()
    for agent_id, mount in (
        (scenario.gesturer.agent_id, world_kinematics.default_gesturer_body(math.radians(20.0)).camera),
        (scenario.observer.agent_id, world_kinematics.default_observer_body(math.radians(15.0)).camera),
    ):
        body = described_body(scenario, agent_id)
        np.testing.assert_allclose(frame_matrix(body.camera.mount), world_kinematics.camera_to_base(mount), atol=1e-12)
        assert body.camera.tilt_down_rad == pytest.approx(mount.pitch_rad)


def test_the_observers_description_has_its_reach_and_the_descriptions_travel():
    scenario = demo_scenario()
    description = observer_description()
    assert description.role == "observer" and description.camera.depth and not description.arms
    gripper = description.gripper
    assert (gripper.reach_min_m, gripper.reach_max_m) == (scenario.observer.pick_reach_min_m, 0.75)
    assert gripper.half_angle_rad == pytest.approx(math.radians(35.0))
    assert (description.base.length_m, description.base.width_m) == (0.58, 0.38)
    assert (description.camera.min_range_m, description.camera.max_range_m) == (0.4, 4.5)
    assert decode(*encode(description), "description") == description
    body = body_from_description(description)
    assert body.gripper == gripper and body.shoulder_height_m == 0.0


def test_a_broken_chain_is_refused():
    scenario = demo_scenario()
    from protocol.messages import Header
    from world_sim.description import gesturer_description

    description = gesturer_description(Header(sender="world", seq=0, stamp_ns=0), scenario.gesturer)
    arm = description.arms[0]
    wrong = arm.model_copy(update={"joints": [arm.joints[1], arm.joints[0]]})
    with pytest.raises(ValueError, match="parent"):
        body_from_description(description.model_copy(update={"arms": [wrong, description.arms[1]]}))


def test_the_prior_map_has_the_rooms_bounds_and_structure_and_never_an_object():
    room = prior_map()
    ws = demo_scenario().workspace
    assert (room.bounds.x_min_m, room.bounds.x_max_m, room.bounds.y_min_m, room.bounds.y_max_m) == (
        ws.x_min_m,
        ws.x_max_m,
        ws.y_min_m,
        ws.y_max_m,
    )
    assert room.structures == []
    document = demo_scenario().model_dump(mode="json")
    document["structures"] = [
        {"name": "pillar", "shape": "cylinder", "size_m": [0.3, 0.3, 2.0], "pose": {"x_m": 1.0, "y_m": 1.5}},
        {"name": "wall-north", "size_m": [4.0, 0.1, 1.0], "pose": {"x_m": 0.0, "y_m": 1.95}},
    ]
    room = prior_map(parse_scenario(document))
    assert [s.name for s in room.structures] == ["pillar", "wall-north"]
    text = encode(room)[0].decode()
    assert all(o.symbol not in text for o in demo_scenario().objects)
    assert isinstance(decode(*encode(room), "map"), PriorMap)


def test_map_bounds_must_be_ordered():
    with pytest.raises(ValueError):
        MapBounds(x_min_m=1.0, x_max_m=0.0, y_min_m=0.0, y_max_m=1.0)


def test_every_robot_of_the_demo_is_described():
    from protocol.messages import Header
    from world_sim.description import robot_description

    scenario = demo_scenario()
    header = Header(sender="world", seq=0, stamp_ns=0)
    for agent_id in (scenario.gesturer.agent_id, scenario.observer.agent_id):
        description = robot_description(header, scenario, agent_id)
        assert isinstance(description, RobotDescription) and description.agent_id == agent_id
    assert robot_description(header, scenario, "nobody") is None
