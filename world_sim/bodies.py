"""Build the pybullet bodies of a scenario: floor, objects, the GA humanoid and the OA base.

Every body is a static multibody (mass 0, never stepped by physics): the simulator moves
them kinematically with ``resetBasePositionAndOrientation`` / ``resetJointState`` and uses
pybullet for collision queries and rendering only. Each body's base frame sits on the floor
(z = 0) under its centre, so a floor pose (x, y, yaw) is all it takes to place one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet_data

from world_sim.kinematics import ARMS, GesturerBody, ObserverBody
from world_sim.scenario import ObjectSpec, StructureSpec

IDENTITY_QUAT = (0.0, 0.0, 0.0, 1.0)
# Rotates a pybullet cylinder/capsule (axis z) onto the x axis (for arms) or y axis (wheels).
Z_TO_X_QUAT = (0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))
Z_TO_Y_QUAT = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))


@dataclass(frozen=True)
class Part:
    """A primitive part of a body: ``kind`` box (full ``size_m``), cylinder/capsule
    (``size_m`` = radius, radius, length along the local z before ``quat``), or sphere."""

    kind: str
    size_m: tuple[float, float, float]
    xyz_m: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    quat: tuple[float, float, float, float] = IDENTITY_QUAT


def _shape_args(client, part: Part) -> tuple[dict, dict]:
    """Keyword arguments for createCollisionShape and createVisualShape of one part."""
    frame = {"collisionFramePosition": part.xyz_m, "collisionFrameOrientation": part.quat}
    vframe = {"visualFramePosition": part.xyz_m, "visualFrameOrientation": part.quat}
    if part.kind == "box":
        half = [s / 2.0 for s in part.size_m]
        return (
            {"shapeType": client.GEOM_BOX, "halfExtents": half, **frame},
            {"shapeType": client.GEOM_BOX, "halfExtents": half, **vframe},
        )
    if part.kind in ("cylinder", "capsule"):
        geom = client.GEOM_CYLINDER if part.kind == "cylinder" else client.GEOM_CAPSULE
        radius, length = part.size_m[0], part.size_m[2]
        return (
            {"shapeType": geom, "radius": radius, "height": length, **frame},
            {"shapeType": geom, "radius": radius, "length": length, **vframe},
        )
    if part.kind == "sphere":
        return (
            {"shapeType": client.GEOM_SPHERE, "radius": part.size_m[0], **frame},
            {"shapeType": client.GEOM_SPHERE, "radius": part.size_m[0], **vframe},
        )
    raise ValueError(f"unknown part kind {part.kind!r}")


def _shapes(client, part: Part) -> tuple[int, int]:
    collision_args, visual_args = _shape_args(client, part)
    collision = client.createCollisionShape(**collision_args)
    visual = client.createVisualShape(rgbaColor=part.rgba, specularColor=(0.1, 0.1, 0.1), **visual_args)
    return collision, visual


@dataclass(frozen=True)
class LinkSpec:
    """One child link: its part, its joint to ``parent`` (-1 = base) and joint origin."""

    name: str
    part: Part
    parent: int
    joint_xyz_m: tuple[float, float, float]
    joint_type: str  # "fixed" or "revolute"
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)


def build_multibody(client, base: Part, links: list[LinkSpec], pose_xyz_m=(0.0, 0.0, 0.0)) -> int:
    """A static multibody from a base part and child links; returns the body unique id."""
    base_collision, base_visual = _shapes(client, base)
    shapes = [_shapes(client, link.part) for link in links]
    joint_types = {"fixed": client.JOINT_FIXED, "revolute": client.JOINT_REVOLUTE}
    return client.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=base_collision,
        baseVisualShapeIndex=base_visual,
        basePosition=pose_xyz_m,
        baseOrientation=IDENTITY_QUAT,
        linkMasses=[0.0] * len(links),
        linkCollisionShapeIndices=[c for c, _ in shapes],
        linkVisualShapeIndices=[v for _, v in shapes],
        linkPositions=[link.joint_xyz_m for link in links],
        linkOrientations=[IDENTITY_QUAT] * len(links),
        linkInertialFramePositions=[(0.0, 0.0, 0.0)] * len(links),
        linkInertialFrameOrientations=[IDENTITY_QUAT] * len(links),
        linkParentIndices=[link.parent + 1 for link in links],
        linkJointTypes=[joint_types[link.joint_type] for link in links],
        linkJointAxis=[link.axis for link in links],
    )


GA_WHITE = (0.93, 0.93, 0.91, 1.0)
GA_GREY = (0.55, 0.57, 0.60, 1.0)
GA_DARK = (0.15, 0.15, 0.17, 1.0)


def build_gesturer(client, body: GesturerBody) -> tuple[int, dict[str, int]]:
    """The NAO-like GA. Returns its body id and the joint index of every named arm joint."""
    legs = Part("box", body.legs_size_m, (0.0, 0.0, body.legs_size_m[2] / 2.0), GA_GREY)
    torso_z = body.torso_bottom_z_m + body.torso_size_m[2] / 2.0
    links = [
        LinkSpec("torso", Part("box", body.torso_size_m, (0.0, 0.0, 0.0), GA_WHITE), -1, (0.0, 0.0, torso_z), "fixed"),
        LinkSpec(
            "head",
            Part("sphere", (body.head_radius_m, body.head_radius_m, body.head_radius_m), (0.0, 0.0, 0.0), GA_WHITE),
            -1,
            (0.0, 0.0, body.head_centre_z_m),
            "fixed",
        ),
        LinkSpec(
            "eyes",
            Part("box", (0.01, 0.07, 0.02), (0.0, 0.0, 0.0), GA_DARK),
            -1,
            (body.head_radius_m - 0.002, 0.0, body.head_centre_z_m + 0.01),
            "fixed",
        ),
    ]
    joint_index: dict[str, int] = {}
    for side in ARMS:
        arm = body.arm(side)
        yaw_joint, pitch_joint = arm.joints
        shoulder_r = arm.radius_m * 1.3
        shoulder = Part("sphere", (shoulder_r, shoulder_r, shoulder_r), (0.0, 0.0, 0.0), GA_GREY)
        links.append(LinkSpec(f"{side}_shoulder", shoulder, -1, arm.shoulder_xyz_m, "revolute", yaw_joint.axis))
        joint_index[yaw_joint.name] = len(links) - 1
        # The capsule's length excludes its hemispherical caps, so the tip lands at length_m.
        cylinder_length = arm.length_m - 2.0 * arm.radius_m
        stick = Part(
            "capsule",
            (arm.radius_m, arm.radius_m, cylinder_length),
            (arm.length_m / 2.0, 0.0, 0.0),
            GA_WHITE,
            Z_TO_X_QUAT,
        )
        links.append(LinkSpec(f"{side}_arm", stick, len(links) - 1, (0.0, 0.0, 0.0), "revolute", pitch_joint.axis))
        joint_index[pitch_joint.name] = len(links) - 1
    uid = build_multibody(client, legs, links)
    return uid, joint_index


OA_BASE_RGB = (0.22, 0.23, 0.25, 1.0)
OA_TOP_RGB = (0.85, 0.45, 0.10, 1.0)
OA_BLACK = (0.05, 0.05, 0.05, 1.0)
OA_SILVER = (0.70, 0.72, 0.74, 1.0)


def build_observer(client, body: ObserverBody) -> int:
    """The YouBot-like OA with its Kinect-like camera on a mast."""
    sx, sy, sz = body.base_size_m
    base = Part("box", body.base_size_m, (0.0, 0.0, body.base_bottom_z_m + sz / 2.0), OA_BASE_RGB)
    links = [
        LinkSpec(
            "plate",
            Part("box", (sx * 0.96, sy * 0.9, 0.01), (0.0, 0.0, 0.0), OA_TOP_RGB),
            -1,
            (0.0, 0.0, body.top_z_m + 0.005),
            "fixed",
        )
    ]
    for ix, iy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        wheel = Part(
            "cylinder",
            (body.wheel_radius_m, body.wheel_radius_m, body.wheel_width_m),
            (0.0, 0.0, 0.0),
            OA_BLACK,
            Z_TO_Y_QUAT,
        )
        xyz = (
            ix * (sx / 2.0 - body.wheel_radius_m - 0.02),
            iy * (sy / 2.0 - body.wheel_width_m / 2.0),
            body.wheel_radius_m,
        )
        links.append(LinkSpec(f"wheel_{ix}_{iy}", wheel, -1, xyz, "fixed"))
    _mx, _my, mz = body.mast_size_m
    links.append(
        LinkSpec(
            "mast",
            Part("box", body.mast_size_m, (0.0, 0.0, 0.0), OA_SILVER),
            -1,
            (body.mast_x_m, 0.0, body.top_z_m + mz / 2.0),
            "fixed",
        )
    )
    cam_x, _, cam_z = body.camera.xyz_m
    box_x = cam_x - body.camera_box_size_m[0] / 2.0 - 0.002
    links.append(
        LinkSpec(
            "kinect", Part("box", body.camera_box_size_m, (0.0, 0.0, 0.0), OA_BLACK), -1, (box_x, 0.0, cam_z), "fixed"
        )
    )
    return build_multibody(client, base, links)


def mesh_vertices(path: Path) -> np.ndarray:
    """Vertex positions (N, 3) of a Wavefront OBJ file.

    Written by hand: only the ``v`` lines are needed for the bounding box, and loading a
    mesh library for that would cost more than these lines.
    """
    rows = [line.split()[1:4] for line in path.read_text(errors="replace").splitlines() if line.startswith("v ")]
    if not rows:
        raise ValueError(f"{path}: no vertices")
    return np.asarray(rows, dtype=np.float64)


def _quat_matrix(client, rpy: tuple[float, float, float]) -> tuple[tuple[float, ...], np.ndarray]:
    quat = client.getQuaternionFromEuler(rpy)
    return quat, np.asarray(client.getMatrixFromQuaternion(quat)).reshape(3, 3)


def build_object(client, spec: ObjectSpec) -> tuple[int, tuple[float, float, float]]:
    """An object at the origin; returns its body id and its actual bounding box (x, y, z)."""
    sx, sy, sz = spec.size_m
    r, g, b, a = spec.color_rgba
    rgba = (r, g, b, a)
    if spec.shape == "box":
        return build_multibody(client, Part("box", spec.size_m, (0.0, 0.0, sz / 2.0), rgba), []), spec.size_m
    if spec.shape == "cylinder":
        radius = min(sx, sy) / 2.0
        part = Part("cylinder", (radius, radius, sz), (0.0, 0.0, sz / 2.0), rgba)
        return build_multibody(client, part, []), (2 * radius, 2 * radius, sz)
    if spec.shape == "sphere":
        radius = min(spec.size_m) / 2.0
        ball = Part("sphere", (radius, radius, radius), (0.0, 0.0, radius), rgba)
        return build_multibody(client, ball, []), (2 * radius, 2 * radius, 2 * radius)
    if spec.shape == "toy_car":
        return _build_toy_car(client, spec.size_m, rgba), spec.size_m
    return _build_mesh_object(client, spec)


def _build_toy_car(client, size_m: tuple[float, float, float], rgba) -> int:
    """A toy car of primitives filling ``size_m``: chassis, cabin, four black wheels."""
    length, width, height = size_m
    wheel_r = 0.3 * height
    wheel_w = 0.16 * width
    chassis_bottom, chassis_top = 0.35 * height, 0.68 * height
    chassis = Part(
        "box",
        (length, width - 2 * wheel_w, chassis_top - chassis_bottom),
        (0.0, 0.0, (chassis_bottom + chassis_top) / 2.0),
        rgba,
    )
    darker = (rgba[0] * 0.75, rgba[1] * 0.75, rgba[2] * 0.75, rgba[3])
    cabin_h = height - chassis_top
    links = [
        LinkSpec(
            "cabin",
            Part("box", (0.5 * length, 0.8 * (width - 2 * wheel_w), cabin_h), (0.0, 0.0, 0.0), darker),
            -1,
            (-0.08 * length, 0.0, chassis_top + cabin_h / 2.0),
            "fixed",
        )
    ]
    for ix in (1, -1):
        for iy in (1, -1):
            wheel = Part("cylinder", (wheel_r, wheel_r, wheel_w), (0.0, 0.0, 0.0), OA_BLACK, Z_TO_Y_QUAT)
            xyz = (ix * (length / 2.0 - wheel_r), iy * (width / 2.0 - wheel_w / 2.0), wheel_r)
            links.append(LinkSpec(f"wheel_{ix}_{iy}", wheel, -1, xyz, "fixed"))
    return build_multibody(client, chassis, links)


def _build_mesh_object(client, spec: ObjectSpec) -> tuple[int, tuple[float, float, float]]:
    """A pybullet_data mesh rotated by ``mesh_rpy_rad``, uniformly scaled to fit inside
    ``size_m``, centred on the base frame and resting on the floor; untextured, one colour."""
    assert spec.mesh is not None  # a mesh object names its mesh (the scenario checks it)
    path = Path(pybullet_data.getDataPath()) / spec.mesh
    quat, rotation = _quat_matrix(client, spec.mesh_rpy_rad)
    vertices = mesh_vertices(path) @ rotation.T
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    extent = np.maximum(high - low, 1e-9)
    scale = float(np.min(np.asarray(spec.size_m) / extent))
    centre = (low + high) / 2.0
    # Shape frame position: the rotated, scaled mesh's box centre goes to (0, 0, h/2).
    offset = (-centre[0] * scale, -centre[1] * scale, -low[2] * scale)
    mesh_scale = [scale] * 3
    collision = client.createCollisionShape(
        shapeType=client.GEOM_MESH,
        fileName=str(path),
        meshScale=mesh_scale,
        collisionFramePosition=offset,
        collisionFrameOrientation=quat,
    )
    visual = client.createVisualShape(
        shapeType=client.GEOM_MESH,
        fileName=str(path),
        meshScale=mesh_scale,
        rgbaColor=spec.color_rgba,
        specularColor=(0.1, 0.1, 0.1),
        visualFramePosition=offset,
        visualFrameOrientation=quat,
    )
    uid = client.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=collision, baseVisualShapeIndex=visual)
    client.changeVisualShape(uid, -1, textureUniqueId=-1, rgbaColor=spec.color_rgba)
    actual = tuple(float(e * scale) for e in extent)
    return uid, actual  # type: ignore[return-value]


def build_structure(client, spec: StructureSpec) -> int:
    """A wall segment or pillar, placed at its pose for good (the world never moves it)."""
    sx, sy, sz = spec.size_m
    r, g, b, a = spec.color_rgba
    rgba = (r, g, b, a)
    if spec.shape == "box":
        part = Part("box", spec.size_m, (0.0, 0.0, sz / 2.0), rgba)
    else:
        radius = min(sx, sy) / 2.0
        part = Part("cylinder", (radius, radius, sz), (0.0, 0.0, sz / 2.0), rgba)
    uid = build_multibody(client, part, [])
    client.resetBasePositionAndOrientation(
        uid, (spec.pose.x_m, spec.pose.y_m, 0.0), client.getQuaternionFromEuler((0.0, 0.0, spec.pose.yaw_rad))
    )
    return uid


def build_floor(
    client, x_range_m: tuple[float, float], y_range_m: tuple[float, float], rgba, border_m: float = 3.0
) -> int:
    """A collision plane at z = 0 with a visible slab covering the workspace plus a border."""
    sx = x_range_m[1] - x_range_m[0] + 2 * border_m
    sy = y_range_m[1] - y_range_m[0] + 2 * border_m
    centre = ((x_range_m[0] + x_range_m[1]) / 2.0, (y_range_m[0] + y_range_m[1]) / 2.0, -0.005)
    collision = client.createCollisionShape(
        shapeType=client.GEOM_PLANE, planeNormal=(0, 0, 1), collisionFramePosition=(0, 0, 0.005)
    )
    visual = client.createVisualShape(
        shapeType=client.GEOM_BOX, halfExtents=(sx / 2, sy / 2, 0.005), rgbaColor=rgba, specularColor=(0.0, 0.0, 0.0)
    )
    return client.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=collision, baseVisualShapeIndex=visual, basePosition=centre
    )
