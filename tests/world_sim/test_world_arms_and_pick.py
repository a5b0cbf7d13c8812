"""GA arms (limits, trajectories, visibility, self-occlusion) and the OA's pick."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world_sim.camera import world_to_pixel
from world_sim.errors import InvalidCommandError, JointLimitError, LayoutError, UnknownObjectError
from world_sim.kinematics import arm_direction, arm_joints_for_direction


def test_kinematics_round_trip():
    rng = np.random.default_rng(5)
    for _ in range(100):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        yaw, pitch = arm_joints_for_direction(direction)
        np.testing.assert_allclose(arm_direction(yaw, pitch), direction, atol=1e-12)


def test_world_arm_matches_the_kinematic_model(world):
    ga = world.gesturer_id
    world.set_robot_pose(ga, -1.6, -0.2, 0.7)
    world.set_arm_joints(ga, {"right_shoulder_yaw": -0.8, "right_shoulder_pitch": 0.4})
    tip = world.fingertip_world("right")
    shoulder = world.shoulder_world("right")
    assert np.linalg.norm(tip - shoulder) == pytest.approx(world.gesturer_body.arm("right").length_m)
    expected = arm_direction(0.7 - 0.8, 0.4)
    np.testing.assert_allclose(world.arm_direction_world("right"), expected, atol=1e-12)
    # pybullet's own link pose agrees with the model (the body really is where the data says).
    robot = world._robot(ga)
    link = world._client.getLinkState(robot.uid, robot.joint_index["right_shoulder_pitch"])
    np.testing.assert_allclose(np.asarray(link[4]), shoulder, atol=1e-6)


def test_every_floor_object_in_front_and_to_the_side_is_pointable(world):
    """A straight arm reaches the direction of any floor point in the front half-plane."""
    body = world.gesturer_body
    for bearing_deg in range(-90, 91, 15):
        for distance_m in (0.3, 1.0, 3.0):
            side = "left" if bearing_deg >= 0 else "right"
            arm = body.arm(side)
            target = np.array(
                [
                    distance_m * math.cos(math.radians(bearing_deg)),
                    distance_m * math.sin(math.radians(bearing_deg)),
                    0.05,
                ]
            )
            yaw, pitch = arm_joints_for_direction(target - np.asarray(arm.shoulder_xyz_m))
            assert arm.joints[0].within(yaw) and arm.joints[1].within(pitch), (bearing_deg, distance_m)


def test_joint_limits_are_enforced(world):
    ga = world.gesturer_id
    before = world.truth()
    with pytest.raises(JointLimitError, match="right_shoulder_pitch"):
        world.command_joints(ga, 1, {"right_shoulder_pitch": 2.5}, 1.0)
    with pytest.raises(JointLimitError, match="no joint"):
        world.command_joints(ga, 1, {"elbow": 0.0}, 1.0)
    with pytest.raises(JointLimitError, match="rad/s"):
        world.command_joints(ga, 1, {"right_shoulder_pitch": -0.5}, 0.1)
    with pytest.raises(InvalidCommandError):
        world.command_joints(ga, 1, {"right_shoulder_pitch": math.nan}, 1.0)
    with pytest.raises(JointLimitError):
        world.set_arm_joints(ga, {"left_shoulder_yaw": -2.0})
    with pytest.raises(JointLimitError):
        world.command_joints(world.observer_id, 1, {"left_shoulder_yaw": 0.0}, 1.0)
    assert world.truth() == before


def test_joint_trajectory_interpolates_over_its_duration(world):
    ga = world.gesturer_id
    start = world.joint_positions(ga)["right_shoulder_pitch"]
    world.command_joints(ga, 5, {"right_shoulder_pitch": 0.2, "right_shoulder_yaw": -0.6}, 2.0)
    ticks = round(2.0 * 1e9 / world.tick_ns)
    world.step(ticks // 2)
    middle = world.joint_positions(ga)
    assert middle["right_shoulder_pitch"] == pytest.approx((start + 0.2) / 2)
    assert world.joint_state(ga).status == "moving"
    world.step(ticks - ticks // 2)
    assert world.joint_positions(ga)["right_shoulder_pitch"] == pytest.approx(0.2)
    assert world.joint_state(ga).status == "done"
    kinds = [(e.state.command_id, e.state.status) for e in world.drain_events()]
    assert kinds == [(5, "moving"), (5, "done")]


def _arm_visibility(world, frame, side: str) -> float:
    """Share of points along an arm's axis that the depth image sees (not hidden behind)."""
    shoulder, direction = world.shoulder_world(side), world.arm_direction_world(side)
    radius = world.gesturer_body.arm(side).radius_m
    samples = shoulder + np.outer(np.linspace(0.06, 0.2, 15), direction)
    pixels, z = world_to_pixel(samples, frame.cam2world, frame.intrinsics)
    seen = 0
    for (u, v), depth in zip(np.rint(pixels).astype(int), z):
        assert 0 <= u < frame.intrinsics.width_px and 0 <= v < frame.intrinsics.height_px
        if frame.depth_m[v, u] > depth - radius - 0.03:
            seen += 1
    return seen / len(samples)


def test_arm_is_visible_to_depth_and_the_body_hides_the_far_arm(world):
    ga, oa = world.gesturer_id, world.observer_id
    world.set_robot_pose(ga, -1.2, -1.2, 0.0)
    world.set_robot_pose(oa, -1.25, -0.25, -math.pi / 2)  # on the GA's left, looking at it
    world.set_arm_joints(
        ga,
        {
            "left_shoulder_yaw": math.radians(80),
            "left_shoulder_pitch": 0.5,
            "right_shoulder_yaw": math.radians(-80),
            "right_shoulder_pitch": 0.5,
        },
    )
    frame = world.render(oa, noise=False)
    assert _arm_visibility(world, frame, "left") > 0.9
    assert _arm_visibility(world, frame, "right") < 0.3
    # Raising the near arm changes what the depth camera sees.
    world.set_arm_joints(ga, {"left_shoulder_pitch": 1.5})
    lowered = world.render(oa, noise=False)
    assert np.count_nonzero(np.abs(lowered.depth_m - frame.depth_m) > 0.05) > 50


def _face_car(world):
    car = world.object_pose("car")
    world.set_robot_pose(world.observer_id, car.x_m, car.y_m - 0.5, math.pi / 2)


def test_pick_the_object_in_front(world):
    oa = world.observer_id
    assert world.pick(oa).reason == "nothing_in_reach"
    _face_car(world)
    result = world.pick(oa)
    assert result.success and result.object_handle == world.object_handle("car")
    assert "car" not in result.object_handle
    truth = {o["symbol"]: o for o in world.truth()["objects"]}
    assert truth["car"]["carried_by"] == oa
    assert world.pick(oa).reason == "already_carrying"
    world.set_robot_pose(oa, 1.5, -1.5, 0.0)
    car = world.object_centroid_world("car")
    assert car[2] > world.observer_body.top_z_m
    assert math.dist(car[:2], (1.5 - 0.16, -1.5)) < 1e-9
    with pytest.raises(InvalidCommandError):
        world.pick(world.gesturer_id)


def test_shuffle_releases_and_keeps_the_layout_valid(world, demo_scenario):
    _face_car(world)
    world.pick(world.observer_id)
    world.set_robot_pose(world.observer_id, 1.5, -1.5, 2.36)
    before = {s: world.object_pose(s) for s in world.object_symbols}
    layout = world.shuffle(1)
    assert set(layout) == set(world.object_symbols)
    truth = world.truth()
    assert all(o["carried_by"] is None for o in truth["objects"])
    assert world._layout_problem({s: world.object_pose(s) for s in world.object_symbols}, 0.1) is None
    assert any(world.object_pose(s) != before[s] for s in before)
    from world_sim.sim import World

    with World.from_scenario(demo_scenario) as again:
        again.set_robot_pose(again.observer_id, 1.5, -1.5, 2.36)
        assert again.shuffle(1) == layout
        assert again.shuffle(2) != layout


def test_experimenter_moves_are_validated(world):
    before = world.truth()
    car = world.object_pose("car")
    with pytest.raises(LayoutError, match="overlaps"):
        world.move_objects({"duck": (car.x_m + 0.02, car.y_m, 0.0)})
    with pytest.raises(LayoutError, match="outside"):
        world.move_objects({"duck": (3.0, 0.0, 0.0)})
    ga = world.robot_pose(world.gesturer_id)
    with pytest.raises(LayoutError, match="robot"):
        world.move_objects({"duck": (ga.x_m + 0.1, ga.y_m, 0.0)})
    with pytest.raises(UnknownObjectError):
        world.move_objects({"unicorn": (0.0, 0.0, 0.0)})
    with pytest.raises(InvalidCommandError):
        world.move_objects({"duck": (math.nan, 0.0, 0.0)})
    assert world.truth() == before
    world.move_objects({"duck": (-0.5, 1.0, 1.0)})
    assert world.object_pose("duck").as_tuple() == pytest.approx((-0.5, 1.0, 1.0))


def test_a_parked_object_does_not_block_later_checked_moves(world):
    world.set_object_pose("teddy", 50.0, 50.0, 0.0, check=False)  # parked far away, e.g. for training renders
    world.move_objects({"duck": (-0.5, 1.0, 0.0)})
    assert world.object_pose("duck").as_tuple() == pytest.approx((-0.5, 1.0, 0.0))
