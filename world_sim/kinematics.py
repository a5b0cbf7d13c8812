"""The robots' bodies as data: link sizes, joint axes and limits, camera mounts.

This module is pure (numpy only): the simulator builds its pybullet bodies from these
numbers, and agent engineers can read them for inverse kinematics (the gesturer) or for the
GA's shoulder height (the observer). All lengths in metres, angles in radians, in the robot's
base frame: origin on the floor under the body centre, x forward, y left, z up.

The GA arm is a straight pointer with two revolute joints at the shoulder, applied in order:
``shoulder_yaw`` about the base z axis, then ``shoulder_pitch`` about the yawed y axis
(positive pitch lowers the arm). With both at zero the arm points straight forward (+x), so
the pointing direction in the base frame is
``(cos(pitch) cos(yaw), cos(pitch) sin(yaw), -sin(pitch))`` and IK for a target direction is
``yaw = atan2(dy, dx)``, ``pitch = atan2(-dz, hypot(dx, dy))`` (see :func:`arm_joints_for_direction`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from protocol.messages.link import Arm

ARMS: tuple[Arm, Arm] = ("left", "right")


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint: name, axis in its parent frame, position and speed limits."""

    name: str
    axis: tuple[float, float, float]
    lower_rad: float
    upper_rad: float
    max_speed_rad_s: float

    def within(self, position_rad: float, tolerance_rad: float = 1e-9) -> bool:
        return self.lower_rad - tolerance_rad <= position_rad <= self.upper_rad + tolerance_rad


@dataclass(frozen=True)
class ArmSpec:
    """A straight two-joint arm: shoulder position in the base frame and its joints."""

    side: str
    shoulder_xyz_m: tuple[float, float, float]
    length_m: float
    radius_m: float
    joints: tuple[JointSpec, JointSpec]
    rest_joints_rad: tuple[float, float]

    @property
    def joint_names(self) -> tuple[str, str]:
        return (self.joints[0].name, self.joints[1].name)


@dataclass(frozen=True)
class CameraMount:
    """Where a camera sits on its robot: optical centre in the base frame and down-tilt."""

    xyz_m: tuple[float, float, float]
    pitch_rad: float


@dataclass(frozen=True)
class GesturerBody:
    """A NAO-like humanoid, about 0.58 m tall. Boxes are (dx, dy, dz) full sizes."""

    legs_size_m: tuple[float, float, float] = (0.09, 0.14, 0.30)
    torso_size_m: tuple[float, float, float] = (0.12, 0.16, 0.18)
    torso_bottom_z_m: float = 0.30
    head_radius_m: float = 0.062
    head_centre_z_m: float = 0.53
    camera: CameraMount = CameraMount(xyz_m=(0.055, 0.0, 0.54), pitch_rad=math.radians(20.0))
    arms: dict[str, ArmSpec] = field(default_factory=dict)

    @property
    def height_m(self) -> float:
        return self.head_centre_z_m + self.head_radius_m

    @property
    def shoulder_height_m(self) -> float:
        return self.arms["right"].shoulder_xyz_m[2]

    def arm(self, side: str) -> ArmSpec:
        try:
            return self.arms[side]
        except KeyError:
            raise KeyError(f"arm must be one of {ARMS}, not {side!r}") from None

    def joint(self, name: str) -> JointSpec:
        for arm in self.arms.values():
            for joint in arm.joints:
                if joint.name == name:
                    return joint
        raise KeyError(name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for side in ARMS for j in self.arms[side].joints)


@dataclass(frozen=True)
class ObserverBody:
    """A YouBot-like omnidirectional base with a Kinect-like RGB-D camera on a mast."""

    base_size_m: tuple[float, float, float] = (0.58, 0.38, 0.10)
    base_bottom_z_m: float = 0.05
    wheel_radius_m: float = 0.05
    wheel_width_m: float = 0.04
    mast_size_m: tuple[float, float, float] = (0.04, 0.04, 0.42)
    mast_x_m: float = 0.18
    camera_box_size_m: tuple[float, float, float] = (0.07, 0.28, 0.05)
    camera: CameraMount = CameraMount(xyz_m=(0.22, 0.0, 0.58), pitch_rad=math.radians(15.0))
    tray_xyz_m: tuple[float, float, float] = (-0.16, 0.0, 0.15)

    @property
    def top_z_m(self) -> float:
        return self.base_bottom_z_m + self.base_size_m[2]


def _arm(side: str) -> ArmSpec:
    sign = 1.0 if side == "left" else -1.0
    # Yaw reaches 120 deg outwards (the arm's own side) and 45 deg across the body.
    outward, inward = math.radians(120.0), math.radians(45.0)
    lower, upper = (-inward, outward) if side == "left" else (-outward, inward)
    return ArmSpec(
        side=side,
        shoulder_xyz_m=(0.0, sign * 0.098, 0.455),
        length_m=0.22,
        radius_m=0.022,
        joints=(
            JointSpec(f"{side}_shoulder_yaw", (0.0, 0.0, 1.0), lower, upper, 2.0),
            JointSpec(f"{side}_shoulder_pitch", (0.0, 1.0, 0.0), math.radians(-60.0), math.radians(90.0), 2.0),
        ),
        rest_joints_rad=(0.0, math.radians(90.0)),
    )


def default_gesturer_body(camera_pitch_rad: float | None = None) -> GesturerBody:
    """The NAO-like GA; ``camera_pitch_rad`` overrides the head camera's down-tilt."""
    body = GesturerBody(arms={"left": _arm("left"), "right": _arm("right")})
    if camera_pitch_rad is not None:
        body = GesturerBody(arms=body.arms, camera=CameraMount(xyz_m=body.camera.xyz_m, pitch_rad=camera_pitch_rad))
    return body


def default_observer_body(camera_pitch_rad: float | None = None) -> ObserverBody:
    """The YouBot-like OA; ``camera_pitch_rad`` overrides the Kinect's down-tilt."""
    body = ObserverBody()
    if camera_pitch_rad is not None:
        body = ObserverBody(camera=CameraMount(xyz_m=body.camera.xyz_m, pitch_rad=camera_pitch_rad))
    return body


def arm_direction(yaw_rad: float, pitch_rad: float) -> np.ndarray:
    """Unit pointing direction (3,) of an arm in the base frame for its two joint angles."""
    return np.array(
        [
            math.cos(pitch_rad) * math.cos(yaw_rad),
            math.cos(pitch_rad) * math.sin(yaw_rad),
            -math.sin(pitch_rad),
        ]
    )


def arm_joints_for_direction(direction_base: np.ndarray) -> tuple[float, float]:
    """(yaw_rad, pitch_rad) that point a straight arm along ``direction_base`` (3,).

    Limits are not applied: check them with :meth:`JointSpec.within`.
    """
    dx, dy, dz = (float(c) for c in direction_base)
    if math.hypot(dx, dy, dz) < 1e-12:
        raise ValueError("direction must be non-zero")
    return math.atan2(dy, dx), math.atan2(-dz, math.hypot(dx, dy))


def base_to_world(x_m: float, y_m: float, yaw_rad: float) -> np.ndarray:
    """4x4 homogeneous transform of a robot base frame at a floor pose."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    transform = np.eye(4)
    transform[:2, :2] = [[c, -s], [s, c]]
    transform[0, 3], transform[1, 3] = x_m, y_m
    return transform


def arm_ray_world(
    arm: ArmSpec, x_m: float, y_m: float, yaw_rad: float, joints_rad: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """(hand (3,), unit direction (3,)) in the world, metres, of ``arm`` at (yaw, pitch)
    ``joints_rad`` on a base at the floor pose (``x_m``, ``y_m``, ``yaw_rad``)."""
    base = base_to_world(x_m, y_m, yaw_rad)
    direction = base[:3, :3] @ arm_direction(*joints_rad)
    shoulder = base[:3, :3] @ np.asarray(arm.shoulder_xyz_m) + base[:3, 3]
    return shoulder + arm.length_m * direction, direction


def camera_to_base(mount: CameraMount) -> np.ndarray:
    """4x4 transform of the optical frame (x right, y down, z forward: OpenCV) in the base frame."""
    # Columns are the optical axes expressed in the base frame, before the down-tilt.
    optical_axes = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    c, s = math.cos(mount.pitch_rad), math.sin(mount.pitch_rad)
    tilt = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # about base y, + looks down
    transform = np.eye(4)
    transform[:3, :3] = tilt @ optical_axes
    transform[:3, 3] = mount.xyz_m
    return transform
