"""The experimenter's hands on the simulated world: frames in the perception's types, the
gesturer's arms pointed by the world's own kinematics, truth for scoring."""

from __future__ import annotations

import math

import numpy as np

from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame
from protocol.messages.geometry import PlanarPose


def to_rgbd_frame(camera_frame) -> RgbdFrame:
    """A world_sim CameraFrame (RGB-D) as the perception's RgbdFrame."""
    k = camera_frame.intrinsics
    intrinsics = PinholeIntrinsics(k.width_px, k.height_px, k.fx, k.fy, k.cx, k.cy)
    return RgbdFrame.from_arrays(
        camera_frame.rgb, camera_frame.depth_m, intrinsics, camera_frame.cam2world, camera_frame.stamp_ns
    )


def rest_arms(world) -> None:
    """Both arms hanging down (the body's rest posture)."""
    ga = world.gesturer_id
    for side in ("left", "right"):
        arm = world.gesturer_body.arm(side)
        world.set_arm_joints(ga, dict(zip(arm.joint_names, arm.rest_joints_rad)))


def point_arm_at(world, side: str, target_m: np.ndarray) -> None:
    """Point the GA's straight ``side`` arm from its shoulder through ``target_m`` (world),
    clipped to the joint limits; the other arm at rest."""
    from world_sim.kinematics import arm_joints_for_direction

    rest_arms(world)
    ga_pose = world.robot_pose(world.gesturer_id)
    direction_world = np.asarray(target_m, dtype=float) - world.shoulder_world(side)
    c, s = math.cos(ga_pose.yaw_rad), math.sin(ga_pose.yaw_rad)
    to_base = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    yaw, pitch = arm_joints_for_direction(to_base @ direction_world)
    arm = world.gesturer_body.arm(side)
    targets = {}
    for joint, value in zip(arm.joints, (yaw, pitch)):
        targets[joint.name] = min(max(value, joint.lower_rad), joint.upper_rad)
    world.set_arm_joints(world.gesturer_id, targets)


def positioning_pose(world, agent_id: str) -> PlanarPose:
    """What the positioning system reports for an agent now (noisy)."""
    pose = world.positioning_pose(agent_id)
    return PlanarPose(x_m=pose.x_m, y_m=pose.y_m, yaw_rad=pose.yaw_rad)


def advance_to_tick(world, tick: int) -> None:
    """Step the world forward to ``tick`` (sensor noise is keyed on time, so a trial's noise
    depends on its index, not on which worker ran it or what ran before)."""
    if tick < world.tick_index:
        raise ValueError(f"cannot go back in time: at tick {world.tick_index}, asked for {tick}")
    world.step(tick - world.tick_index)


def in_view(frame: RgbdFrame, point_m: np.ndarray, min_range_m: float, max_range_m: float) -> bool:
    """True when ``point_m`` projects inside the image within the depth range (truth side)."""
    world2cam = np.linalg.inv(frame.cam2world)
    x, y, z = world2cam[:3, :3] @ np.asarray(point_m, dtype=float) + world2cam[:3, 3]
    if not min_range_m <= z <= max_range_m:
        return False
    k = frame.intrinsics
    u, v = k.fx_px * x / z + k.cx_px, k.fy_px * y / z + k.cy_px
    return bool(0.0 <= u < k.width_px and 0.0 <= v < k.height_px)
