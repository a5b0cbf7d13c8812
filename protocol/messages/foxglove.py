"""Foxglove's well-known JSON schemas, field for field, so a recording opens in Foxglove as is.

Only the schemas the system uses, each with every field Foxglove defines: names, types and
enums are Foxglove's (https://docs.foxglove.dev/docs/visualization/message-schemas), checked
field for field against its published JSON Schemas by tests/protocol/test_foxglove_schemas.py.
Bounds and patterns may be tighter than Foxglove's; optional fields have Foxglove's zero
value as default. These are carried bare on visualization keys, without the anchoring
header: their ``timestamp`` is the simulation time and the sender is the key's agent segment.
"""

from typing import Annotated, ClassVar, Literal

from pydantic import ConfigDict, Field

from protocol.messages.base import Base64Bytes, NonNegativeInt, WireIntEnum, WireModel


class Time(WireModel):
    """Foxglove's built-in ``time`` (not a schema of its own, so titled as Foxglove does)."""

    model_config = ConfigDict(title="time")
    SCHEMA_NAME: ClassVar[str] = "foxglove.Time"
    sec: NonNegativeInt
    nsec: Annotated[int, Field(ge=0, lt=1_000_000_000)]

    @classmethod
    def from_ns(cls, stamp_ns: int) -> "Time":
        return cls(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)

    def to_ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nsec


class Vector3(WireModel):
    """A vector in metres (or unitless for scale)."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.Vector3"
    x: float
    y: float
    z: float


class Vector2(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.Vector2"
    x: float
    y: float


class Quaternion(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.Quaternion"
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


class Pose(WireModel):
    """A position in metres and an orientation, in the parent frame."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.Pose"
    position: Vector3
    orientation: Quaternion


class Color(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.Color"
    r: Annotated[float, Field(ge=0.0, le=1.0)]
    g: Annotated[float, Field(ge=0.0, le=1.0)]
    b: Annotated[float, Field(ge=0.0, le=1.0)]
    a: Annotated[float, Field(ge=0.0, le=1.0)] = 1.0


class CompressedImage(WireModel):
    """An encoded image; ``format`` is "png" here (16-bit PNG for depth in millimetres)."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.CompressedImage"
    timestamp: Time
    frame_id: str
    data: Base64Bytes
    format: Literal["png", "jpeg", "webp"]


class CameraCalibration(WireModel):
    """Pinhole intrinsics: K row-major 3x3 in pixels; P the 3x4 projection; no distortion."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.CameraCalibration"
    timestamp: Time
    frame_id: str
    width: Annotated[int, Field(ge=1, le=16384)]
    height: Annotated[int, Field(ge=1, le=16384)]
    distortion_model: str = ""
    D: list[float] = []
    K: Annotated[list[float], Field(min_length=9, max_length=9)]
    R: Annotated[list[float], Field(min_length=9, max_length=9)] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    P: Annotated[list[float], Field(min_length=12, max_length=12)]


class NumericType(WireIntEnum):
    """Foxglove's numeric type of a packed field."""

    __schema_name__ = "foxglove.NumericType"
    UNKNOWN = 0
    UINT8 = 1
    INT8 = 2
    UINT16 = 3
    INT16 = 4
    UINT32 = 5
    INT32 = 6
    FLOAT32 = 7
    FLOAT64 = 8


class PackedElementField(WireModel):
    """One field of a packed binary element, ``offset`` bytes into the element."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.PackedElementField"
    name: str
    offset: NonNegativeInt
    type: NumericType


class Grid(WireModel):
    """A 2-D grid of packed cells (cost maps), little-endian; cell (0, 0) at ``pose``."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.Grid"
    timestamp: Time
    frame_id: str
    pose: Pose
    column_count: Annotated[int, Field(ge=1)]
    cell_size: Vector2
    row_stride: Annotated[int, Field(ge=1)]
    cell_stride: Annotated[int, Field(ge=1)]
    fields: list[PackedElementField]
    data: Base64Bytes


class PointCloud(WireModel):
    """Packed points (x, y, z float32 and optional colour), little-endian, in ``frame_id``."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.PointCloud"
    timestamp: Time
    frame_id: str
    pose: Pose
    point_stride: Annotated[int, Field(ge=1)]
    fields: list[PackedElementField]
    data: Base64Bytes


class LogLevel(WireIntEnum):
    __schema_name__ = "foxglove.LogLevel"
    UNKNOWN = 0
    DEBUG = 1
    INFO = 2
    WARNING = 3
    ERROR = 4
    FATAL = 5


class Log(WireModel):
    """A log line of one process (``name``)."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.Log"
    timestamp: Time
    level: LogLevel
    message: str
    name: str
    file: str = ""
    line: NonNegativeInt = 0


class FrameTransform(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.FrameTransform"
    timestamp: Time
    parent_frame_id: str
    child_frame_id: str
    translation: Vector3
    rotation: Quaternion


class FrameTransforms(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.FrameTransforms"
    transforms: list[FrameTransform]


class Duration(WireModel):
    """Foxglove's built-in ``duration``."""

    model_config = ConfigDict(title="duration")
    SCHEMA_NAME: ClassVar[str] = "foxglove.Duration"
    sec: int
    nsec: Annotated[int, Field(ge=0, lt=1_000_000_000)]


class ArrowPrimitive(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.ArrowPrimitive"
    pose: Pose
    shaft_length: Annotated[float, Field(ge=0.0)]
    shaft_diameter: Annotated[float, Field(ge=0.0)]
    head_length: Annotated[float, Field(ge=0.0)]
    head_diameter: Annotated[float, Field(ge=0.0)]
    color: Color


class CubePrimitive(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.CubePrimitive"
    pose: Pose
    size: Vector3
    color: Color


class SpherePrimitive(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.SpherePrimitive"
    pose: Pose
    size: Vector3
    color: Color


class CylinderPrimitive(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.CylinderPrimitive"
    pose: Pose
    size: Vector3
    bottom_scale: Annotated[float, Field(ge=0.0)] = 1.0
    top_scale: Annotated[float, Field(ge=0.0)] = 1.0
    color: Color


class LineType(WireIntEnum):
    __schema_name__ = "foxglove.LineType"
    LINE_STRIP = 0
    LINE_LOOP = 1
    LINE_LIST = 2


class LinePrimitive(WireModel):
    """``points`` are Foxglove's foxglove.Point3, which has the fields of Vector3."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.LinePrimitive"
    type: LineType
    pose: Pose
    thickness: Annotated[float, Field(ge=0.0)]
    scale_invariant: bool = False
    points: list[Vector3]
    color: Color
    colors: list[Color] = []
    indices: list[NonNegativeInt] = []


class TriangleListPrimitive(WireModel):
    """Triangles, three ``points`` each (or three ``indices`` into them each)."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.TriangleListPrimitive"
    pose: Pose
    points: list[Vector3]
    color: Color
    colors: list[Color] = []
    indices: list[NonNegativeInt] = []


class ModelPrimitive(WireModel):
    """A 3-D model from ``url``, or embedded in ``data`` of ``media_type`` (e.g. model/gltf-binary)."""

    SCHEMA_NAME: ClassVar[str] = "foxglove.ModelPrimitive"
    pose: Pose
    scale: Vector3
    color: Color
    override_color: bool = False
    url: str = ""
    media_type: str = ""
    data: Base64Bytes = b""


class TextPrimitive(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.TextPrimitive"
    pose: Pose
    billboard: bool = True
    font_size: Annotated[float, Field(gt=0.0)]
    scale_invariant: bool = True
    color: Color
    text: str


class KeyValuePair(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.KeyValuePair"
    key: str
    value: str


class SceneEntity(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.SceneEntity"
    timestamp: Time
    frame_id: str
    id: str
    lifetime: Duration = Duration(sec=0, nsec=0)
    frame_locked: bool = False
    metadata: list[KeyValuePair] = []
    arrows: list[ArrowPrimitive] = []
    cubes: list[CubePrimitive] = []
    spheres: list[SpherePrimitive] = []
    cylinders: list[CylinderPrimitive] = []
    lines: list[LinePrimitive] = []
    # Foxglove's, added in protocol 1.1: left out when there are none (P-2.7), so a scene
    # without them is the 1.0 message; Foxglove reads an absent list as empty.
    triangles: list[TriangleListPrimitive] | None = None
    texts: list[TextPrimitive] = []
    models: list[ModelPrimitive] | None = None


class SceneEntityDeletionType(WireIntEnum):
    __schema_name__ = "foxglove.SceneEntityDeletionType"
    MATCHING_ID = 0
    ALL = 1


class SceneEntityDeletion(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.SceneEntityDeletion"
    timestamp: Time
    type: SceneEntityDeletionType
    id: str = ""


class SceneUpdate(WireModel):
    SCHEMA_NAME: ClassVar[str] = "foxglove.SceneUpdate"
    deletions: list[SceneEntityDeletion] = []
    entities: list[SceneEntity] = []


FOXGLOVE_TOP_LEVEL: tuple[type[WireModel], ...] = (
    CompressedImage,
    CameraCalibration,
    Grid,
    PointCloud,
    Log,
    FrameTransforms,
    SceneUpdate,
)
"""The Foxglove schemas that are published as messages of their own."""
