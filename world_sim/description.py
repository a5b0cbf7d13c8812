"""What the world serves about bodies and the room: RobotDescription and PriorMap (P-6.7, P-6.8).

Built from the simulator's own tables (world_sim/kinematics.py for the bodies, the scenario for
speeds, footprints, cameras, the gripper's reach and the static structure), so the description
an agent reads is the body the world simulates. Pure (numpy, scipy).
"""

from __future__ import annotations

import math

from scipy.spatial.transform import Rotation

from protocol.messages import (
    ArmDescription,
    BaseDescription,
    CameraDescription,
    DepthNoise,
    Frame3D,
    GripperDescription,
    Header,
    JointDescription,
    MapBounds,
    Point3D,
    PriorMap,
    RobotDescription,
    Rotation3D,
    StaticStructure,
    UnitVector3D,
)
from world_sim.camera import (
    KINECT_SIGMA_A_M,
    KINECT_SIGMA_B_PER_M,
    KINECT_SIGMA_C_M,
    RENDERER_CX_OFFSET_PX,
    RENDERER_CY_OFFSET_PX,
)
from world_sim.kinematics import (
    ARMS,
    CameraMount,
    GesturerBody,
    ObserverBody,
    camera_to_base,
    default_gesturer_body,
    default_observer_body,
)
from world_sim.scenario import CameraSpec, GesturerSpec, ObserverSpec, Scenario

GESTURER_MODEL = "NAO-like humanoid: RGB head camera, two straight pointing arms"
OBSERVER_MODEL = "YouBot-like wheeled base: Kinect-like RGB-D camera on a mast, a tray for picked objects"


def _point(xyz: tuple[float, float, float] | list[float]) -> Point3D:
    return Point3D(x_m=float(xyz[0]), y_m=float(xyz[1]), z_m=float(xyz[2]))


def _unit(xyz: tuple[float, float, float]) -> UnitVector3D:
    norm = math.sqrt(sum(c * c for c in xyz))
    return UnitVector3D(x=xyz[0] / norm, y=xyz[1] / norm, z=xyz[2] / norm)


def _camera(agent_id: str, mount: CameraMount, spec: CameraSpec, depth: bool) -> CameraDescription:
    transform = camera_to_base(mount)
    x, y, z, w = Rotation.from_matrix(transform[:3, :3]).as_quat()
    return CameraDescription(
        frame_id=f"{agent_id}/camera",
        mount=Frame3D(origin=_point(transform[:3, 3].tolist()), orientation=Rotation3D(x=x, y=y, z=z, w=w)),
        tilt_down_rad=mount.pitch_rad,
        hfov_rad=math.radians(spec.hfov_deg),
        width_px=spec.width_px,
        height_px=spec.height_px,
        cx_offset_px=RENDERER_CX_OFFSET_PX,
        cy_offset_px=RENDERER_CY_OFFSET_PX,
        depth=depth,
        min_range_m=spec.near_m,
        max_range_m=spec.far_m,
        depth_noise=DepthNoise(a_m=KINECT_SIGMA_A_M, b_per_m=KINECT_SIGMA_B_PER_M, c_m=KINECT_SIGMA_C_M)
        if depth and spec.depth_noise
        else None,
    )


def gesturer_description(header: Header, spec: GesturerSpec, body: GesturerBody | None = None) -> RobotDescription:
    """The GA of ``spec`` (the scenario's gesturer) with the simulated ``body``."""
    body = body or default_gesturer_body(math.radians(spec.camera.pitch_deg))
    arms = []
    for side in ARMS:
        arm = body.arm(side)
        parent, joints = "base", []
        for index, (joint, rest) in enumerate(zip(arm.joints, arm.rest_joints_rad)):
            joints.append(
                JointDescription(
                    name=joint.name,
                    parent=parent,
                    origin=_point(arm.shoulder_xyz_m if index == 0 else (0.0, 0.0, 0.0)),
                    axis=_unit(joint.axis),
                    lower_rad=joint.lower_rad,
                    upper_rad=joint.upper_rad,
                    max_speed_rad_s=joint.max_speed_rad_s,
                    rest_rad=rest,
                )
            )
            parent = joint.name
        arms.append(
            ArmDescription(
                side=side,
                joints=joints,
                pointing_axis=_unit((1.0, 0.0, 0.0)),
                length_m=arm.length_m,
                radius_m=arm.radius_m,
            )
        )
    return RobotDescription(
        header=header,
        agent_id=spec.agent_id,
        role="gesturer",
        model=GESTURER_MODEL,
        base=BaseDescription(
            footprint_radius_m=spec.footprint_radius_m,
            length_m=max(body.legs_size_m[0], body.torso_size_m[0]),
            width_m=max(body.legs_size_m[1], body.torso_size_m[1]),
            height_m=body.height_m,
            max_linear_speed_m_s=spec.max_linear_speed_m_s,
            max_angular_speed_rad_s=spec.max_angular_speed_rad_s,
        ),
        camera=_camera(spec.agent_id, body.camera, spec.camera, depth=False),
        arms=arms,
    )


def observer_description(header: Header, spec: ObserverSpec, body: ObserverBody | None = None) -> RobotDescription:
    """The OA of ``spec`` (the scenario's observer) with the simulated ``body``."""
    body = body or default_observer_body(math.radians(spec.camera.pitch_deg))
    camera_top_m = body.camera.xyz_m[2] + body.camera_box_size_m[2] / 2.0
    tray_x, tray_y, _ = body.tray_xyz_m
    return RobotDescription(
        header=header,
        agent_id=spec.agent_id,
        role="observer",
        model=OBSERVER_MODEL,
        base=BaseDescription(
            footprint_radius_m=spec.footprint_radius_m,
            length_m=body.base_size_m[0],
            width_m=body.base_size_m[1],
            height_m=camera_top_m,
            max_linear_speed_m_s=spec.max_linear_speed_m_s,
            max_angular_speed_rad_s=spec.max_angular_speed_rad_s,
        ),
        camera=_camera(spec.agent_id, body.camera, spec.camera, depth=True),
        gripper=GripperDescription(
            reach_min_m=spec.pick_reach_min_m,
            reach_max_m=spec.pick_reach_max_m,
            half_angle_rad=math.radians(spec.pick_half_angle_deg),
            carry_origin=_point((tray_x, tray_y, body.top_z_m + 0.01)),
        ),
    )


def robot_description(
    header: Header, scenario: Scenario, agent_id: str, gesturer_body=None, observer_body=None
) -> RobotDescription | None:
    """The description of robot ``agent_id`` of ``scenario``; None for an unknown id."""
    if agent_id == scenario.gesturer.agent_id:
        return gesturer_description(header, scenario.gesturer, gesturer_body)
    if agent_id == scenario.observer.agent_id:
        return observer_description(header, scenario.observer, observer_body)
    return None


def prior_map(header: Header, scenario: Scenario) -> PriorMap:
    """The room as a prior map: the workspace's bounds and the static structure, no objects."""
    ws = scenario.workspace
    return PriorMap(
        header=header,
        bounds=MapBounds(x_min_m=ws.x_min_m, x_max_m=ws.x_max_m, y_min_m=ws.y_min_m, y_max_m=ws.y_max_m),
        structures=[
            StaticStructure(
                name=s.name,
                shape=s.shape,
                pose=s.pose.to_wire(),
                length_m=s.size_m[0],
                width_m=s.size_m[1],
                height_m=s.size_m[2],
            )
            for s in scenario.structures
        ],
    )


def _header() -> Header:
    return Header(sender="world", seq=0, stamp_ns=0)


def described_body(scenario: Scenario, agent_id: str):
    """The RobotBody (protocol/kinematics.py) an agent builds from this world's description of
    ``agent_id``: for offline tools and tests, which may use the world in-process."""
    from protocol.kinematics import body_from_description

    description = robot_description(_header(), scenario, agent_id)
    if description is None:
        raise KeyError(f"no robot {agent_id!r} in scenario {scenario.name!r}")
    return body_from_description(description)


def described_map(scenario: Scenario) -> PriorMap:
    """The PriorMap this world serves (offline tools and tests)."""
    return prior_map(_header(), scenario)
