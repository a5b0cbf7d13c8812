"""A robot's body from its RobotDescription (protocol 1.1, P-6.7): joints, forward and inverse
kinematics of its arms, its camera mount. Pure (numpy, scipy).

Agents build their body with :func:`body_from_description` from what the world answers on
``{r}/world/{a}/description`` instead of importing the simulator's own tables; the
conformance kit does the same for the gesturer it plays. Conventions (docs/protocol.md
Section 6, protocol/messages/description.py): base frame x forward, y left, z up, origin on
the floor; a joint's frame is its parent's moved to ``origin`` and turned by q right-handed
about ``axis``; an arm points along ``pointing_axis`` of its last joint's frame.

Inverse kinematics is closed-form for the common pointing shoulder (a joint about +-z, then
one about +-y at the same origin, pointing along +x: the simulated gesturer's); any other
chain is solved numerically (scipy least squares within the joint limits).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from protocol.messages.description import (
    ArmDescription,
    BaseDescription,
    CameraDescription,
    GripperDescription,
    RobotDescription,
)
from protocol.messages.geometry import Frame3D

JointPositions = Sequence[float] | npt.NDArray[np.float64]
"""One position per joint of an arm, radians: a list, or the array a numerical solver passes."""


@dataclass(frozen=True)
class Joint:
    """A revolute joint of an arm (JointDescription as numbers): ``origin_m`` (3,) and unit
    ``axis`` (3,) in the parent's frame, limits, speed and rest position."""

    name: str
    origin_m: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower_rad: float
    upper_rad: float
    max_speed_rad_s: float
    rest_rad: float

    def within(self, position_rad: float, tolerance_rad: float = 1e-9) -> bool:
        return self.lower_rad - tolerance_rad <= position_rad <= self.upper_rad + tolerance_rad


@dataclass(frozen=True)
class ArmKinematics:
    """One arm: its joints from the base outwards, the pointing axis of the last joint's frame,
    the link's length and radius (metres)."""

    side: str
    joints: tuple[Joint, ...]
    pointing_axis: tuple[float, float, float]
    length_m: float
    radius_m: float

    @property
    def shoulder_xyz_m(self) -> tuple[float, float, float]:
        """The first joint's origin in the base frame: where the pointing ray starts."""
        return self.joints[0].origin_m

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def rest_joints_rad(self) -> tuple[float, ...]:
        return tuple(j.rest_rad for j in self.joints)


@dataclass(frozen=True)
class RobotBody:
    """A robot's body as its description gives it, with the arms as ArmKinematics."""

    agent_id: str
    role: str
    base: BaseDescription
    camera: CameraDescription
    arms: dict[str, ArmKinematics]
    gripper: GripperDescription | None = None

    def arm(self, side: str) -> ArmKinematics:
        try:
            return self.arms[side]
        except KeyError:
            raise KeyError(f"no {side!r} arm; this robot has {sorted(self.arms) or 'none'}") from None

    def joint(self, name: str) -> Joint:
        for arm in self.arms.values():
            for joint in arm.joints:
                if joint.name == name:
                    return joint
        raise KeyError(name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for side in sorted(self.arms) for j in self.arms[side].joints)

    @property
    def shoulder_height_m(self) -> float:
        """Height of the pointing origin above the floor (the highest shoulder; 0 without arms)."""
        return max((arm.shoulder_xyz_m[2] for arm in self.arms.values()), default=0.0)

    @property
    def cam2base(self) -> np.ndarray:
        """4x4 transform of the camera's optical frame in the base frame."""
        return frame_matrix(self.camera.mount)


def _arm(description: ArmDescription) -> ArmKinematics:
    joints = tuple(
        Joint(
            j.name,
            (j.origin.x_m, j.origin.y_m, j.origin.z_m),
            (j.axis.x, j.axis.y, j.axis.z),
            j.lower_rad,
            j.upper_rad,
            j.max_speed_rad_s,
            j.rest_rad,
        )
        for j in description.joints
    )
    expected = "base"
    for joint, spec in zip(joints, description.joints):
        if spec.parent != expected:
            raise ValueError(
                f"arm {description.side}: joint {joint.name!r} has parent {spec.parent!r}, not {expected!r}"
            )
        expected = joint.name
    axis = description.pointing_axis
    return ArmKinematics(description.side, joints, (axis.x, axis.y, axis.z), description.length_m, description.radius_m)


def body_from_description(description: RobotDescription) -> RobotBody:
    """The body of a RobotDescription; ValueError if its arms' joints do not form chains from the base."""
    arms = {arm.side: _arm(arm) for arm in description.arms}
    if len(arms) != len(description.arms):
        raise ValueError("two arms on the same side")
    return RobotBody(
        description.agent_id, description.role, description.base, description.camera, arms, description.gripper
    )


def frame_matrix(frame: Frame3D) -> np.ndarray:
    """4x4 homogeneous transform of a Frame3D in its parent."""
    q = frame.orientation
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    transform[:3, 3] = (frame.origin.x_m, frame.origin.y_m, frame.origin.z_m)
    return transform


def base_to_world(x_m: float, y_m: float, yaw_rad: float) -> np.ndarray:
    """4x4 homogeneous transform of a robot's base frame at a floor pose."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    transform = np.eye(4)
    transform[:2, :2] = [[c, -s], [s, c]]
    transform[0, 3], transform[1, 3] = x_m, y_m
    return transform


def _axis_rotation(axis: Sequence[float], angle_rad: float) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(axis, dtype=np.float64) * angle_rad).as_matrix()


def joint_frames(arm: ArmKinematics, positions_rad: JointPositions) -> list[np.ndarray]:
    """The 4x4 frame of every joint in the base frame at ``positions_rad`` (forward kinematics)."""
    if len(positions_rad) != len(arm.joints):
        raise ValueError(f"{arm.side} arm: {len(arm.joints)} joint positions needed, got {len(positions_rad)}")
    frames: list[np.ndarray] = []
    transform = np.eye(4)
    for joint, q in zip(arm.joints, positions_rad):
        step = np.eye(4)
        step[:3, :3] = _axis_rotation(joint.axis, float(q))
        step[:3, 3] = joint.origin_m
        transform = transform @ step
        frames.append(transform)
    return frames


def arm_ray_base(arm: ArmKinematics, positions_rad: JointPositions) -> tuple[np.ndarray, np.ndarray]:
    """(origin (3,), unit direction (3,)) of the arm in the base frame: the link starts at the
    last joint's origin and points along ``pointing_axis``."""
    last = joint_frames(arm, positions_rad)[-1]
    direction = last[:3, :3] @ np.asarray(arm.pointing_axis, dtype=np.float64)
    return last[:3, 3].copy(), direction / np.linalg.norm(direction)


def _yaw_pitch_signs(arm: ArmKinematics) -> tuple[float, float] | None:
    """(+-1, +-1) when the arm is a yaw (+-z) then pitch (+-y) shoulder at one point pointing +x."""
    if len(arm.joints) != 2 or not np.allclose(arm.pointing_axis, (1.0, 0.0, 0.0)):
        return None
    first, second = (np.asarray(j.axis) for j in arm.joints)
    if not np.allclose(arm.joints[1].origin_m, (0.0, 0.0, 0.0)):
        return None
    if np.allclose(np.abs(first), (0.0, 0.0, 1.0)) and np.allclose(np.abs(second), (0.0, 1.0, 0.0)):
        return float(first[2]), float(second[1])
    return None


def arm_joints_for_direction(arm: ArmKinematics, direction_base: Sequence[float]) -> tuple[float, ...]:
    """Joint positions that point the arm along ``direction_base`` (3,), limits not applied
    (check them with Joint.within). The yaw-pitch shoulder in closed form:
    yaw = atan2(dy, dx), pitch = atan2(-dz, hypot(dx, dy)) (a rotation about +y by pitch
    lowers +x), each times its axis' sign; any other chain numerically."""
    d = np.asarray(direction_base, dtype=np.float64)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-12:
        raise ValueError("direction must be a finite non-zero 3-vector")
    signs = _yaw_pitch_signs(arm)
    if signs is not None:
        yaw_sign, pitch_sign = signs
        dx, dy, dz = (float(c) for c in d)
        return (yaw_sign * math.atan2(dy, dx), pitch_sign * math.atan2(-dz, math.hypot(dx, dy)))
    d = d / np.linalg.norm(d)
    lower = np.array([j.lower_rad for j in arm.joints])
    upper = np.array([j.upper_rad for j in arm.joints])
    start = np.clip(np.array(arm.rest_joints_rad, dtype=np.float64), lower, upper)
    # Hand-written residual for scipy's solver: the direction error at the chain's tip.
    fit = least_squares(lambda q: arm_ray_base(arm, q)[1] - d, start, bounds=(lower - 1e-9, upper + 1e-9))
    return tuple(float(q) for q in fit.x)
