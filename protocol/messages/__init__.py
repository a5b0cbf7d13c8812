"""Every wire message of protocol 1.1, and the message families a key family may carry.

``MESSAGE_MODELS`` maps each schema name to its model; ``FAMILIES`` says which models are
allowed on which key family, and each family has one discriminated-union adapter that
decodes any of its anchoring messages by their ``kind``.
"""

from dataclasses import dataclass, field
from functools import cached_property
from typing import Annotated, Any, Union, cast

from pydantic import Field, TypeAdapter

from protocol.messages.agents import AgentInfo, InfoRequest, Role
from protocol.messages.base import Base64Bytes, Header, Message, WireModel
from protocol.messages.description import (
    ArmDescription,
    BaseDescription,
    CameraDescription,
    DepthNoise,
    DescriptionRequest,
    GripperDescription,
    JointDescription,
    MapBounds,
    MapRequest,
    PriorMap,
    RobotDescription,
    StaticStructure,
)
from protocol.messages.errors import ErrorCode, ProtocolError
from protocol.messages.foxglove import FOXGLOVE_TOP_LEVEL, CompressedImage, Grid, Log, PointCloud, SceneUpdate
from protocol.messages.geometry import Frame3D, PlanarPose, Point2D, Point3D, Rotation3D, UnitVector3D
from protocol.messages.link import (
    Arm,
    ConversationEnd,
    GestureStart,
    ObservationFailure,
    ObservationResult,
    PleasePoint,
    PointingDone,
    ReadyToPoint,
    RefusalReason,
    Replan,
    ShowReply,
    ShowRequest,
)
from protocol.messages.tasks import TaskRequest, TaskResult
from protocol.messages.viz import PerceptionInput, PlanSummary
from protocol.messages.world import (
    CameraFrame,
    CameraRequest,
    Clock,
    ExperimenterResult,
    FollowPath,
    IdleUntil,
    JointState,
    MotionState,
    MoveJoints,
    MoveObjects,
    ObjectPlacement,
    PickRequest,
    PickResult,
    PlaceRequest,
    PlaceResult,
    PositioningPose,
    ShuffleObjects,
    TickAck,
    TruthBody,
    TruthEvent,
    TruthState,
)


@dataclass(frozen=True)
class Family:
    """The messages one key family may carry (docs/protocol.md, "Keys")."""

    name: str
    models: tuple[type[WireModel], ...]
    description: str = field(default="", compare=False)

    def accepts(self, model: type[WireModel]) -> bool:
        return model in self.models

    @cached_property
    def anchoring_models(self) -> tuple[type[Message], ...]:
        return tuple(m for m in self.models if issubclass(m, Message))

    @cached_property
    def adapter(self) -> TypeAdapter[Message]:
        """One adapter for the family's anchoring messages, discriminated by ``kind``."""
        models = self.anchoring_models
        if len(models) == 1:
            return TypeAdapter(models[0])
        # A union built at run time from the family's models: no static type expression names it
        # (hence the ignore), and every member is a Message, which is what the adapter returns.
        union: Any = Annotated[Union[models], Field(discriminator="kind")]  # noqa: UP007 - Union[tuple] builds the union at run time; X | Y cannot  # pyright: ignore[reportInvalidTypeForm, reportInvalidTypeArguments]
        return cast(TypeAdapter[Message], TypeAdapter(union))


LINK_MODELS: tuple[type[Message], ...] = (
    ShowRequest,
    ShowReply,
    ReadyToPoint,
    PleasePoint,
    GestureStart,
    PointingDone,
    ObservationResult,
    Replan,
    ConversationEnd,
    ProtocolError,
)

FAMILIES: dict[str, Family] = {
    family.name: family
    for family in (
        Family("clock", (Clock,), "world -> all: simulation time at every tick"),
        Family("lockstep", (TickAck, IdleUntil), "agent -> world: lockstep acknowledgements"),
        Family("ips", (PositioningPose,), "world -> all: noisy robot poses"),
        Family("camera", (CameraRequest, CameraFrame, ProtocolError), "queryable on world: render a frame"),
        Family("cmd", (FollowPath, MoveJoints), "agent -> world: motion and joint commands"),
        Family("state", (MotionState, JointState, ProtocolError), "world -> agent: command progress"),
        Family("pick", (PickRequest, PickResult, ProtocolError), "queryable on world: pick up"),
        Family("place", (PlaceRequest, PlaceResult, ProtocolError), "queryable on world: put down (1.2)"),
        Family(
            "description",
            (DescriptionRequest, RobotDescription, ProtocolError),
            "queryable on world: a robot's body (1.1)",
        ),
        Family("map", (MapRequest, PriorMap, ProtocolError), "queryable on world: the room's static structure (1.1)"),
        Family("truth", (TruthState, TruthEvent), "world -> recorder: ground truth"),
        Family(
            "experimenter",
            (MoveObjects, ShuffleObjects, ExperimenterResult, ProtocolError),
            "queryable on world: move objects between tasks",
        ),
        Family("link", LINK_MODELS, "agent -> agent: the anchoring dialogue"),
        Family("tasks", (TaskRequest, TaskResult, ProtocolError), "operator <-> observer: tasks"),
        Family("info", (InfoRequest, AgentInfo, ProtocolError), "queryable on each agent"),
        Family(
            "viz", (PlanSummary, PerceptionInput, *FOXGLOVE_TOP_LEVEL), "agent -> recorder: plans, maps, detections"
        ),
        Family("log", (Log,), "agent -> recorder: log records"),
    )
}

MESSAGE_MODELS: dict[str, type[WireModel]] = {
    model.SCHEMA_NAME: model for family in FAMILIES.values() for model in family.models
}
"""Every top-level wire model by schema name (the name in the Zenoh encoding)."""

__all__ = [
    "FAMILIES",
    "LINK_MODELS",
    "MESSAGE_MODELS",
    "AgentInfo",
    "Arm",
    "ArmDescription",
    "Base64Bytes",
    "BaseDescription",
    "CameraDescription",
    "CameraFrame",
    "CameraRequest",
    "Clock",
    "CompressedImage",
    "ConversationEnd",
    "DepthNoise",
    "DescriptionRequest",
    "ErrorCode",
    "ExperimenterResult",
    "Family",
    "FollowPath",
    "Frame3D",
    "GestureStart",
    "Grid",
    "GripperDescription",
    "Header",
    "IdleUntil",
    "InfoRequest",
    "JointDescription",
    "JointState",
    "Log",
    "MapBounds",
    "MapRequest",
    "Message",
    "MotionState",
    "MoveJoints",
    "MoveObjects",
    "ObjectPlacement",
    "ObservationFailure",
    "ObservationResult",
    "PerceptionInput",
    "PickRequest",
    "PickResult",
    "PlaceRequest",
    "PlaceResult",
    "PlanSummary",
    "PlanarPose",
    "PleasePoint",
    "Point2D",
    "Point3D",
    "PointCloud",
    "PointingDone",
    "PositioningPose",
    "PriorMap",
    "ProtocolError",
    "ReadyToPoint",
    "RefusalReason",
    "Replan",
    "RobotDescription",
    "Role",
    "Rotation3D",
    "SceneUpdate",
    "ShowReply",
    "ShowRequest",
    "ShuffleObjects",
    "StaticStructure",
    "TaskRequest",
    "TaskResult",
    "TickAck",
    "TruthBody",
    "TruthEvent",
    "TruthState",
    "UnitVector3D",
    "WireModel",
]
