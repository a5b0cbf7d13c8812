"""What the world tells an agent about its own body and about the room (protocol 1.1).

A real robot knows its URDF and a prior map of the room; in this system both come from the
world simulator, over two queryables (docs/protocol.md, P-6.7 and P-6.8):

- ``{r}/world/{a}/description``: robot ``a``'s RobotDescription: base, camera, arms, gripper;
- ``{r}/world/map``: the PriorMap: the floor's bounds and the static structure on it (walls,
  pillars), never the movable objects.

Frames. A robot's *base frame* has its origin on the floor under the body's centre, x
forward, y left, z up. A camera's *optical frame* is OpenCV's: x right, y down, z forward.
Joints are URDF-like revolute joints: a joint's frame is its parent's frame moved to
``origin`` and then turned by the joint position q, right-handed about ``axis`` (both given in
the parent's frame, with every joint at zero). Lengths in metres, angles in radians.
"""

from typing import Annotated, ClassVar, Literal

from pydantic import Field, model_validator

from protocol.messages.base import AgentId, Message, WireModel
from protocol.messages.geometry import Frame3D, PlanarPose, Point3D, UnitVector3D
from protocol.messages.link import Arm

PositiveM = Annotated[float, Field(gt=0.0, le=1000.0)]
NonNegativeM = Annotated[float, Field(ge=0.0, le=1000.0)]
AngleRad = Annotated[float, Field(ge=-100.0, le=100.0)]


class BaseDescription(WireModel):
    """The mobile base. ``footprint_radius_m``: the circle about the base origin the world keeps
    inside the map's bounds and clear of objects in layouts (P-6.6); ``length_m`` x ``width_m``:
    the base's rectangle, centred on the origin, length along x; ``height_m``: the whole body's.
    FollowPath speeds above the maxima are rejected (P-6.2). ``motion`` "turn_then_drive": the
    world turns in place towards each waypoint, then drives straight, exactly (P-6.2)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.BaseDescription"
    footprint_radius_m: PositiveM
    length_m: PositiveM
    width_m: PositiveM
    height_m: PositiveM
    max_linear_speed_m_s: Annotated[float, Field(gt=0.0, le=5.0)]
    max_angular_speed_rad_s: Annotated[float, Field(gt=0.0, le=10.0)]
    motion: Literal["turn_then_drive"] = "turn_then_drive"


class DepthNoise(WireModel):
    """Axial depth noise: a Gaussian of sigma(z) = a_m + b_per_m (z - c_m)^2 metres at depth z."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.DepthNoise"
    a_m: NonNegativeM
    b_per_m: Annotated[float, Field(ge=0.0, le=1000.0)]
    c_m: NonNegativeM


class CameraDescription(WireModel):
    """The robot's camera. ``mount``: the optical frame (x right, y down, z forward) in the base
    frame; ``tilt_down_rad`` the same mount's pitch below the horizontal, for readers.
    Intrinsics of a W x H image (every CameraFrame also carries its own K, P-2.6): square
    pixels, fx = fy = (W / 2) / tan(hfov_rad / 2), cx = W / 2 + ``cx_offset_px``,
    cy = H / 2 + ``cy_offset_px`` (pixel indices, (0, 0) the top-left pixel's centre).
    ``width_px`` x ``height_px``: the size of a CameraRequest that names none. ``depth``: an
    RGB-D camera (readings outside ``min_range_m``..``max_range_m`` are 0, no return)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.CameraDescription"
    frame_id: str = Field(description="the frame_id of this camera's CameraFrame images")
    mount: Frame3D
    tilt_down_rad: AngleRad
    hfov_rad: Annotated[float, Field(gt=0.0, lt=3.14159)]
    width_px: Annotated[int, Field(ge=16, le=4096)]
    height_px: Annotated[int, Field(ge=16, le=4096)]
    cx_offset_px: Annotated[float, Field(ge=-16.0, le=16.0)] = 0.0
    cy_offset_px: Annotated[float, Field(ge=-16.0, le=16.0)] = 0.0
    depth: bool
    min_range_m: NonNegativeM
    max_range_m: PositiveM
    depth_noise: DepthNoise | None = None


class JointDescription(WireModel):
    """One revolute joint. ``parent``: "base" or the name of the joint before it in the arm.
    ``origin`` and ``axis`` are in the parent's frame with every joint at zero; a position q
    turns the joint's frame by q right-handed about ``axis``. MoveJoints beyond
    ``lower_rad``..``upper_rad`` or faster than ``max_speed_rad_s`` is rejected (P-6.3);
    ``rest_rad`` is where the joint is at the start and after a retract."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.JointDescription"
    name: Annotated[str, Field(min_length=1, max_length=64)]
    parent: Annotated[str, Field(min_length=1, max_length=64)]
    origin: Point3D
    axis: UnitVector3D
    lower_rad: AngleRad
    upper_rad: AngleRad
    max_speed_rad_s: Annotated[float, Field(gt=0.0, le=100.0)]
    rest_rad: AngleRad

    @model_validator(mode="after")
    def _limits(self) -> "JointDescription":
        if not self.lower_rad <= self.rest_rad <= self.upper_rad:
            raise ValueError("rest_rad: must lie within lower_rad..upper_rad")
        return self


class ArmDescription(WireModel):
    """A pointing arm: its joints from the base outwards; a straight link of ``length_m`` and
    ``radius_m`` from the last joint's origin along ``pointing_axis`` (in the last joint's
    frame). The shoulder is the first joint's origin; the pointing ray starts there."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ArmDescription"
    side: Arm
    joints: Annotated[list[JointDescription], Field(min_length=1, max_length=16)]
    pointing_axis: UnitVector3D
    length_m: PositiveM
    radius_m: PositiveM


class GripperDescription(WireModel):
    """What PickRequest can reach: an object whose centre is ``reach_min_m``..``reach_max_m``
    from the base origin and within ``half_angle_rad`` of the heading (P-6.4). A picked object
    rides at ``carry_origin`` (base frame) until it is put down or moved."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.GripperDescription"
    reach_min_m: NonNegativeM
    reach_max_m: PositiveM
    half_angle_rad: Annotated[float, Field(gt=0.0, le=3.14159)]
    carry_origin: Point3D


class DescriptionRequest(Message):
    """Query payload for ``{r}/world/{a}/description`` (the payload may also be empty)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.DescriptionRequest"
    kind: Literal["DescriptionRequest"] = "DescriptionRequest"


class RobotDescription(Message):
    """World -> agent: robot ``agent_id``'s body (P-6.7); frames, joints and the camera model
    are P-6.9's: the base frame x forward, y left, z up; a joint turns right-handed about its
    axis; lengths in metres, angles in radians."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.RobotDescription"
    kind: Literal["RobotDescription"] = "RobotDescription"
    agent_id: AgentId
    role: Literal["gesturer", "observer"]
    model: str = Field(default="", description="free text: what kind of robot this is")
    base: BaseDescription
    camera: CameraDescription
    arms: Annotated[list[ArmDescription], Field(max_length=8)] = []
    gripper: GripperDescription | None = None


class MapBounds(WireModel):
    """The floor rectangle, world frame, metres. Its edges are the room's walls."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.MapBounds"
    x_min_m: Annotated[float, Field(ge=-1000.0, le=1000.0)]
    x_max_m: Annotated[float, Field(ge=-1000.0, le=1000.0)]
    y_min_m: Annotated[float, Field(ge=-1000.0, le=1000.0)]
    y_max_m: Annotated[float, Field(ge=-1000.0, le=1000.0)]

    @model_validator(mode="after")
    def _ordered(self) -> "MapBounds":
        if not (self.x_max_m > self.x_min_m and self.y_max_m > self.y_min_m):
            raise ValueError("x_max_m > x_min_m and y_max_m > y_min_m")
        return self


class StaticStructure(WireModel):
    """A fixed part of the room (a wall segment, a pillar): ``pose`` its centre on the floor
    and the yaw of its length; a box fills ``length_m`` x ``width_m`` x ``height_m``; a cylinder
    has the diameter min(length_m, width_m). Robots are blocked by it (P-6.2)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.StaticStructure"
    name: Annotated[str, Field(min_length=1, max_length=64)]
    shape: Literal["box", "cylinder"]
    pose: PlanarPose
    length_m: PositiveM
    width_m: PositiveM
    height_m: PositiveM


class MapRequest(Message):
    """Query payload for ``{r}/world/map`` (the payload may also be empty)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.MapRequest"
    kind: Literal["MapRequest"] = "MapRequest"


class PriorMap(Message):
    """World -> agent: the room's static structure (P-6.8): the floor's bounds and what never
    moves on it. Never the objects: those an agent must perceive."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PriorMap"
    kind: Literal["PriorMap"] = "PriorMap"
    frame_id: Literal["world"] = "world"
    bounds: MapBounds
    structures: Annotated[list[StaticStructure], Field(max_length=10_000)] = []
