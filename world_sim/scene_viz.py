"""The world as Foxglove sees it: bodies as foxglove.SceneUpdate, robot frames as
foxglove.FrameTransforms, built from ground truth (a TruthState) and the scenario.

Pure (numpy, scipy, the wire models): the world node calls :meth:`SceneViz.update` after each
TruthState and publishes what it returns on ``keys.world_scene()`` and ``keys.world_tf()``; the
same code can turn an old recording's truth into a scene offline.

Frames (all right-handed, z up, metres):

- ``world``: the floor, origin at the workspace origin.
- ``{agent}/base``: each robot's base, on the floor under its centre, x forward (TruthState pose).
- ``{agent}/camera``: the camera's optical frame (x right, y down, z forward), child of the
  base; the world's camera replies use this frame id, so images line up with the scene.
- ``{gesturer}/left_arm``, ``{gesturer}/right_arm``: at the shoulder, x along the arm
  (``shoulder_yaw`` about z, then ``shoulder_pitch`` about the yawed y, as in kinematics.py).

Entities (ids): ``workspace`` (floor and bounds), ``object/{symbol}`` (a cube, cylinder or
sphere of the object's size and colour, a label), ``robot/{agent}`` (the body's boxes, locked
to its base frame), ``arm/{agent}/{side}`` (a cylinder locked to the arm frame) and
``pointing/{agent}/{side}`` (the true pointing ray from the hand to the floor, only while that
arm is raised; deleted when it is lowered).

To keep the recording small, an update carries only what changed since the last one (to
``POSE_TOLERANCE_M`` / ``ANGLE_TOLERANCE_RAD``), plus everything once every
``keyframe_period_ns`` of simulation time, so a viewer that seeks sees the full scene soon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from protocol.messages.foxglove import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    Duration,
    FrameTransform,
    FrameTransforms,
    KeyValuePair,
    LinePrimitive,
    LineType,
    Pose,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Time,
    Vector3,
)
from protocol.messages.world import TruthBody, TruthState
from world_sim.kinematics import GesturerBody, ObserverBody, arm_ray_world, camera_to_base
from world_sim.scenario import ObjectSpec, Scenario

WORLD_FRAME = "world"
POSE_TOLERANCE_M = 1e-4
ANGLE_TOLERANCE_RAD = 1e-4
RAISED_BELOW_REST_RAD = 0.15
"""An arm counts as raised (pointing) when its pitch is this far above its rest pitch."""
RAY_MAX_LENGTH_M = 4.0


def _vec(x: float, y: float, z: float) -> Vector3:
    return Vector3(x=float(x), y=float(y), z=float(z))


def _quat(rotation: Rotation) -> Quaternion:
    x, y, z, w = rotation.as_quat()
    return Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))


def _yaw_quat(yaw_rad: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw_rad / 2.0), w=math.cos(yaw_rad / 2.0))


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, orientation: Quaternion | None = None) -> Pose:
    return Pose(position=_vec(x, y, z), orientation=orientation or Quaternion())


def _color(rgba) -> Color:
    r, g, b, a = (min(1.0, max(0.0, float(c))) for c in rgba)
    return Color(r=r, g=g, b=b, a=a)


def base_frame(agent_id: str) -> str:
    return f"{agent_id}/base"


def camera_frame(agent_id: str) -> str:
    return f"{agent_id}/camera"


def arm_frame(agent_id: str, side: str) -> str:
    return f"{agent_id}/{side}_arm"


# The cylinder primitive's axis is its z; arms lie along their frame's x.
_Z_TO_X = _quat(Rotation.from_euler("y", 90.0, degrees=True))


@dataclass
class SceneViz:
    """Turns successive TruthStates into scene and transform updates (see the module doc)."""

    scenario: Scenario
    gesturer_body: GesturerBody
    observer_body: ObserverBody
    keyframe_period_ns: int = 1_000_000_000
    _last_keyframe_ns: int | None = None
    _published: dict[str, tuple] = field(default_factory=dict)
    _published_tf: tuple | None = None

    # -- public ---------------------------------------------------------------------------------
    def update(self, truth: TruthState) -> tuple[SceneUpdate | None, FrameTransforms | None]:
        """What to publish after ``truth``: (scene update or None, transforms or None)."""
        stamp_ns = truth.header.stamp_ns
        keyframe = self._last_keyframe_ns is None or stamp_ns - self._last_keyframe_ns >= self.keyframe_period_ns
        if keyframe:
            self._last_keyframe_ns = stamp_ns
            self._published.clear()
            self._published_tf = None
        joints = dict(zip(truth.joint_names, truth.joint_positions_rad))
        robots = {b.body_kind: b for b in truth.bodies if b.body_kind in ("gesturer", "observer")}
        signature = tuple(
            (kind, round(b.x_m, 4), round(b.y_m, 4), round(b.yaw_rad, 4)) for kind, b in sorted(robots.items())
        )
        signature += tuple(round(v, 4) for _, v in sorted(joints.items()))
        tf = None if signature == self._published_tf else self._transforms(robots, joints, stamp_ns)
        self._published_tf = signature
        entities, deletions = [], []
        for entity_id, state, build in self._entity_states(truth, robots, joints):
            if state is None:  # entity that should not be shown now
                if self._published.pop(entity_id, None) is not None:
                    deletions.append(
                        SceneEntityDeletion(
                            timestamp=Time.from_ns(stamp_ns), type=SceneEntityDeletionType.MATCHING_ID, id=entity_id
                        )
                    )
                continue
            if self._published.get(entity_id) == state:
                continue
            self._published[entity_id] = state
            entities.append(build(stamp_ns))
        scene = SceneUpdate(deletions=deletions, entities=entities) if entities or deletions else None
        return scene, tf

    # -- transforms -----------------------------------------------------------------------------
    def _transforms(self, robots: dict[str, TruthBody], joints: dict[str, float], stamp_ns: int) -> FrameTransforms:
        stamp = Time.from_ns(stamp_ns)
        out = []
        for kind, body in sorted(robots.items()):
            agent = self._agent_id(kind)
            out.append(
                FrameTransform(
                    timestamp=stamp,
                    parent_frame_id=WORLD_FRAME,
                    child_frame_id=base_frame(agent),
                    translation=_vec(body.x_m, body.y_m, 0.0),
                    rotation=_yaw_quat(body.yaw_rad),
                )
            )
            mount = self.gesturer_body.camera if kind == "gesturer" else self.observer_body.camera
            cam = camera_to_base(mount)
            out.append(
                FrameTransform(
                    timestamp=stamp,
                    parent_frame_id=base_frame(agent),
                    child_frame_id=camera_frame(agent),
                    translation=_vec(*cam[:3, 3]),
                    rotation=_quat(Rotation.from_matrix(cam[:3, :3])),
                )
            )
            if kind == "gesturer":
                for side, arm in sorted(self.gesturer_body.arms.items()):
                    yaw, pitch = self._arm_joints(side, joints)
                    rotation = Rotation.from_euler("ZY", [yaw, pitch])  # intrinsic: yaw, then pitch about the yawed y
                    out.append(
                        FrameTransform(
                            timestamp=stamp,
                            parent_frame_id=base_frame(agent),
                            child_frame_id=arm_frame(agent, side),
                            translation=_vec(*arm.shoulder_xyz_m),
                            rotation=_quat(rotation),
                        )
                    )
        return FrameTransforms(transforms=out)

    # -- entities -------------------------------------------------------------------------------
    def _agent_id(self, kind: str) -> str:
        return self.scenario.gesturer.agent_id if kind == "gesturer" else self.scenario.observer.agent_id

    def _arm_joints(self, side: str, joints: dict[str, float]) -> tuple[float, float]:
        arm = self.gesturer_body.arm(side)
        yaw_name, pitch_name = arm.joint_names
        return joints.get(yaw_name, arm.rest_joints_rad[0]), joints.get(pitch_name, arm.rest_joints_rad[1])

    def _entity_states(self, truth: TruthState, robots: dict[str, TruthBody], joints: dict[str, float]):
        """(entity id, a hashable state or None for 'not shown', builder(stamp_ns)) per entity."""
        specs = {o.symbol: o for o in self.scenario.objects}
        yield "workspace", ("static",), self._workspace
        for body in truth.bodies:
            if body.body_kind == "object" and body.symbol in specs:
                spec = specs[body.symbol]
                state = tuple(round(v, 4) for v in (body.x_m, body.y_m, body.z_m, body.yaw_rad)) + (body.held_by,)
                yield f"object/{body.symbol}", state, (lambda stamp, b=body, s=spec: self._object(b, s, stamp))
        for kind in sorted(robots):
            agent = self._agent_id(kind)
            yield f"robot/{agent}", ("static",), (lambda stamp, k=kind, a=agent: self._robot(k, a, stamp))
        if "gesturer" in robots:
            agent = self._agent_id("gesturer")
            base = robots["gesturer"]
            for side, arm in sorted(self.gesturer_body.arms.items()):
                yield f"arm/{agent}/{side}", ("static",), (lambda stamp, a=agent, s=side: self._arm(a, s, stamp))
                yaw, pitch = self._arm_joints(side, joints)
                raised = pitch < arm.rest_joints_rad[1] - RAISED_BELOW_REST_RAD
                state = tuple(round(v, 4) for v in (base.x_m, base.y_m, base.yaw_rad, yaw, pitch)) if raised else None
                yield (
                    f"pointing/{agent}/{side}",
                    state,
                    (lambda stamp, a=agent, s=side, b=base, j=(yaw, pitch): self._pointing(a, s, b, j, stamp)),
                )

    def _entity(self, entity_id: str, frame_id: str, stamp_ns: int, **primitives) -> SceneEntity:
        return SceneEntity(
            timestamp=Time.from_ns(stamp_ns),
            frame_id=frame_id,
            id=entity_id,
            lifetime=Duration(sec=0, nsec=0),
            frame_locked=frame_id != WORLD_FRAME,
            **primitives,
        )

    def _workspace(self, stamp_ns: int) -> SceneEntity:
        w = self.scenario.workspace
        floor = CubePrimitive(
            pose=_pose((w.x_min_m + w.x_max_m) / 2, (w.y_min_m + w.y_max_m) / 2, -0.005),
            size=_vec(w.x_max_m - w.x_min_m, w.y_max_m - w.y_min_m, 0.01),
            color=_color((*self.scenario.floor_rgba[:3], 0.35)),
        )
        corners = [(w.x_min_m, w.y_min_m), (w.x_max_m, w.y_min_m), (w.x_max_m, w.y_max_m), (w.x_min_m, w.y_max_m)]
        bounds = LinePrimitive(
            type=LineType.LINE_LOOP,
            pose=_pose(),
            thickness=0.02,
            points=[_vec(x, y, 0.002) for x, y in corners],
            color=Color(r=0.3, g=0.3, b=0.3),
        )
        cubes, cylinders = [floor], []
        for structure in self.scenario.structures:  # the prior map's static structure (P-6.8)
            sx, sy, sz = structure.size_m
            pose = _pose(structure.pose.x_m, structure.pose.y_m, sz / 2, _yaw_quat(structure.pose.yaw_rad))
            color = _color(structure.color_rgba)
            if structure.shape == "box":
                cubes.append(CubePrimitive(pose=pose, size=_vec(sx, sy, sz), color=color))
            else:
                diameter = min(sx, sy)
                cylinders.append(CylinderPrimitive(pose=pose, size=_vec(diameter, diameter, sz), color=color))
        return self._entity(
            "workspace",
            WORLD_FRAME,
            stamp_ns,
            cubes=cubes,
            cylinders=cylinders,
            lines=[bounds],
            metadata=[KeyValuePair(key="scenario", value=self.scenario.name)],
        )

    def _object(self, body: TruthBody, spec: ObjectSpec, stamp_ns: int) -> SceneEntity:
        sx, sy, sz = spec.size_m
        pose = _pose(body.x_m, body.y_m, body.z_m, _yaw_quat(body.yaw_rad))
        color = _color(spec.color_rgba)
        primitives: dict[str, list] = {"cubes": [], "cylinders": [], "spheres": []}
        if spec.shape == "sphere":
            primitives["spheres"].append(SpherePrimitive(pose=pose, size=_vec(sx, sy, sz), color=color))
        elif spec.shape == "cylinder":
            primitives["cylinders"].append(CylinderPrimitive(pose=pose, size=_vec(sx, sy, sz), color=color))
        else:  # box, and the bounding box of meshes and the toy car
            primitives["cubes"].append(CubePrimitive(pose=pose, size=_vec(sx, sy, sz), color=color))
        label = TextPrimitive(
            pose=_pose(body.x_m, body.y_m, body.z_m + sz / 2 + 0.06),
            font_size=12.0,
            color=Color(r=1.0, g=1.0, b=1.0),
            text=spec.symbol,
        )
        metadata = [KeyValuePair(key="handle", value=body.handle), KeyValuePair(key="shape", value=spec.shape)]
        if body.held_by:
            metadata.append(KeyValuePair(key="held_by", value=body.held_by))
        return self._entity(
            f"object/{spec.symbol}", WORLD_FRAME, stamp_ns, texts=[label], metadata=metadata, **primitives
        )

    def _robot(self, kind: str, agent: str, stamp_ns: int) -> SceneEntity:
        frame = base_frame(agent)
        cubes, spheres = [], []
        if kind == "gesturer":
            body, color = self.gesturer_body, Color(r=0.85, g=0.85, b=0.9)
            lx, ly, lz = body.legs_size_m
            cubes.append(CubePrimitive(pose=_pose(0.0, 0.0, lz / 2), size=_vec(lx, ly, lz), color=color))
            tx, ty, tz = body.torso_size_m
            cubes.append(
                CubePrimitive(pose=_pose(0.0, 0.0, body.torso_bottom_z_m + tz / 2), size=_vec(tx, ty, tz), color=color)
            )
            d = 2 * body.head_radius_m
            spheres.append(SpherePrimitive(pose=_pose(0.0, 0.0, body.head_centre_z_m), size=_vec(d, d, d), color=color))
            top_z = body.height_m
        else:
            body, color = self.observer_body, Color(r=0.95, g=0.6, b=0.1)
            bx, by, bz = body.base_size_m
            cubes.append(
                CubePrimitive(pose=_pose(0.0, 0.0, body.base_bottom_z_m + bz / 2), size=_vec(bx, by, bz), color=color)
            )
            mx, my, mz = body.mast_size_m
            cubes.append(
                CubePrimitive(
                    pose=_pose(body.mast_x_m, 0.0, body.top_z_m + mz / 2),
                    size=_vec(mx, my, mz),
                    color=Color(r=0.2, g=0.2, b=0.2),
                )
            )
            cx, cy, cz = body.camera_box_size_m
            cam = body.camera.xyz_m
            cubes.append(
                CubePrimitive(
                    pose=_pose(cam[0] - cx / 2, cam[1], cam[2]), size=_vec(cx, cy, cz), color=Color(r=0.1, g=0.1, b=0.1)
                )
            )
            top_z = body.top_z_m + mz
        label = TextPrimitive(
            pose=_pose(0.0, 0.0, top_z + 0.1), font_size=12.0, color=Color(r=1.0, g=1.0, b=1.0), text=agent
        )
        return self._entity(
            f"robot/{agent}",
            frame,
            stamp_ns,
            cubes=cubes,
            spheres=spheres,
            texts=[label],
            metadata=[KeyValuePair(key="role", value=kind)],
        )

    def _arm(self, agent: str, side: str, stamp_ns: int) -> SceneEntity:
        arm = self.gesturer_body.arm(side)
        d = 2 * arm.radius_m
        cylinder = CylinderPrimitive(
            pose=_pose(arm.length_m / 2, 0.0, 0.0, _Z_TO_X),
            size=_vec(d, d, arm.length_m),
            color=Color(r=0.3, g=0.5, b=0.95),
        )
        return self._entity(f"arm/{agent}/{side}", arm_frame(agent, side), stamp_ns, cylinders=[cylinder])

    def pointing_ray_m(
        self, side: str, base: TruthBody, joints_rad: tuple[float, float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """The true pointing ray in the world: (hand (3,), end (3,)), the end on the floor
        (or ``RAY_MAX_LENGTH_M`` from the hand when the arm does not point down)."""
        hand, direction = arm_ray_world(self.gesturer_body.arm(side), base.x_m, base.y_m, base.yaw_rad, joints_rad)
        length = RAY_MAX_LENGTH_M
        if direction[2] < -1e-6:
            length = min(length, hand[2] / -direction[2])
        return hand, hand + length * direction

    def _pointing(
        self, agent: str, side: str, base: TruthBody, joints_rad: tuple[float, float], stamp_ns: int
    ) -> SceneEntity:
        hand, end = self.pointing_ray_m(side, base, joints_rad)
        line = LinePrimitive(
            type=LineType.LINE_STRIP,
            pose=_pose(),
            thickness=0.01,
            points=[_vec(*hand), _vec(*end)],
            color=Color(r=1.0, g=0.1, b=0.6),
        )
        return self._entity(
            f"pointing/{agent}/{side}",
            WORLD_FRAME,
            stamp_ns,
            lines=[line],
            metadata=[KeyValuePair(key="source", value="truth")],
        )
