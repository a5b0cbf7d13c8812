"""Messages between the world simulator and the agents: clock, lockstep, sensors, commands.

Times are simulation time (the world owns the clock); see docs/protocol.md, "Time and lockstep".
"""

from typing import Annotated, ClassVar, Literal

from pydantic import Field, model_validator

from protocol.messages.base import AgentId, Message, NonNegativeInt, StampNs, Symbol, WireModel
from protocol.messages.foxglove import CameraCalibration, CompressedImage, Pose
from protocol.messages.geometry import PlanarPose, Point2D

CommandId = Annotated[int, Field(ge=0, description="chosen by the commanding agent, increasing")]


class Clock(Message):
    """Published by the world at every tick: the simulation time now."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.Clock"
    kind: Literal["Clock"] = "Clock"
    tick: NonNegativeInt
    sim_time_ns: StampNs
    tick_period_ns: Annotated[int, Field(gt=0)]
    target_rtf: Annotated[float, Field(gt=0.0)] | None = Field(
        default=None, description="requested real-time factor; absent when running as fast as lockstep allows"
    )
    participants: list[AgentId] = Field(default=[], description="agents the world waits for before each tick")


class TickAck(Message):
    """An agent has finished everything it had to do at ``tick`` (lockstep, P-4.x)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.TickAck"
    kind: Literal["TickAck"] = "TickAck"
    tick: NonNegativeInt
    wake_seen: NonNegativeInt = Field(description="wake messages this agent has consumed so far")


class IdleUntil(Message):
    """An agent needs no tick before ``until_ns`` (or, when absent, before its next wake message)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.IdleUntil"
    kind: Literal["IdleUntil"] = "IdleUntil"
    tick: NonNegativeInt = Field(description="the last tick the agent has handled")
    until_ns: StampNs | None = None
    wake_seen: NonNegativeInt


class PositioningPose(Message):
    """The indoor positioning system's noisy estimate of one robot's pose."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PositioningPose"
    kind: Literal["PositioningPose"] = "PositioningPose"
    agent_id: AgentId
    pose: PlanarPose
    sigma_xy_m: Annotated[float, Field(ge=0.0)]
    sigma_yaw_rad: Annotated[float, Field(ge=0.0)]


class CameraRequest(Message):
    """Query payload: render this agent's camera now. Sizes default to the scenario's."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.CameraRequest"
    kind: Literal["CameraRequest"] = "CameraRequest"
    width_px: Annotated[int, Field(ge=16, le=4096)] | None = None
    height_px: Annotated[int, Field(ge=16, le=4096)] | None = None
    include_depth: bool = True


class CameraFrame(Message):
    """One rendered frame: RGB as PNG; depth as 16-bit PNG in ``depth_unit_m`` units (0 = no return)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.CameraFrame"
    kind: Literal["CameraFrame"] = "CameraFrame"
    agent_id: AgentId
    rgb: CompressedImage
    depth: CompressedImage | None = None
    depth_unit_m: Annotated[float, Field(gt=0.0)] = 0.001
    min_range_m: Annotated[float, Field(ge=0.0)] = 0.0
    max_range_m: Annotated[float, Field(gt=0.0)] = 10.0
    calibration: CameraCalibration
    cam2world: Pose = Field(description="camera optical frame (x right, y down, z forward) in the world")


class FollowPath(Message):
    """Drive through the waypoints: turn in place towards each, then straight. Pre-empts any path."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.FollowPath"
    kind: Literal["FollowPath"] = "FollowPath"
    command_id: CommandId
    waypoints: Annotated[list[Point2D], Field(max_length=10_000)]
    final_yaw_rad: float | None = None
    linear_speed_m_s: Annotated[float, Field(gt=0.0, le=5.0)]
    angular_speed_rad_s: Annotated[float, Field(gt=0.0, le=10.0)]
    reverse: bool = Field(
        default=False, description="back towards each waypoint (the rear faces it) instead of driving forwards"
    )
    frame: Literal["base"] | None = Field(
        default=None,
        description=(
            "1.3: absent, the waypoints and final_yaw_rad are in the world frame; 'base', they are relative to the"
            " robot's own pose at the tick the world accepts the command (x forward, y left, metres; yaw from its"
            " heading then), as a base's odometry executes a short move, whatever the positioning's noise (P-6.2)"
        ),
    )


class MoveJoints(Message):
    """Move the named joints to positions over ``duration_s``, linearly interpolated."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.MoveJoints"
    kind: Literal["MoveJoints"] = "MoveJoints"
    command_id: CommandId
    joint_names: Annotated[list[str], Field(min_length=1, max_length=64)]
    positions_rad: Annotated[list[float], Field(min_length=1, max_length=64)]
    duration_s: Annotated[float, Field(ge=0.0, le=600.0)]

    @model_validator(mode="after")
    def _same_length(self) -> "MoveJoints":
        if len(self.joint_names) != len(self.positions_rad):
            raise ValueError("positions_rad: one position per joint name")
        return self


MotionStatus = Literal["accepted", "moving", "arrived", "blocked", "preempted", "rejected"]


class MotionState(Message):
    """Progress of a FollowPath command. Terminal states: arrived, blocked, preempted, rejected."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.MotionState"
    kind: Literal["MotionState"] = "MotionState"
    command_id: CommandId
    status: MotionStatus
    progress: Annotated[float, Field(ge=0.0, le=1.0)]
    distance_remaining_m: Annotated[float, Field(ge=0.0)]
    reason: str = ""
    contact: Point2D | None = Field(
        default=None, description="blocked: where the base touched what it met, world frame (a bumper)"
    )


JointStatus = Literal["idle", "moving", "done", "rejected"]


class JointState(Message):
    """Joint positions of one robot, and the status of the last MoveJoints command."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.JointState"
    kind: Literal["JointState"] = "JointState"
    command_id: CommandId | None = None
    status: JointStatus
    joint_names: list[str]
    positions_rad: list[float]
    reason: str = ""


class PickRequest(Message):
    """Query payload: pick up the object in front of the robot, within reach."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PickRequest"
    kind: Literal["PickRequest"] = "PickRequest"
    command_id: CommandId


class PickResult(Message):
    """Reply to PickRequest. ``body_handle`` is opaque: what object it is goes only to truth."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PickResult"
    kind: Literal["PickResult"] = "PickResult"
    command_id: CommandId
    success: bool
    body_handle: str | None = None
    reason: str = ""


class PlaceRequest(Message):
    """Query payload (1.2, P-6.10): put the carried object down on the floor at ``at`` (world
    frame, metres), or in front of the robot when ``at`` is absent. The point must be within the
    gripper's reach and half-angle, like a pick (P-6.4)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PlaceRequest"
    kind: Literal["PlaceRequest"] = "PlaceRequest"
    command_id: CommandId
    at: Point2D | None = Field(default=None, description="floor point (world frame); absent: in front of the robot")


class PlaceResult(Message):
    """Reply to PlaceRequest (1.2). ``at``: where the object's centre landed, on success."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PlaceResult"
    kind: Literal["PlaceResult"] = "PlaceResult"
    command_id: CommandId
    success: bool
    body_handle: str | None = None
    reason: str = Field(description="placed, not_carrying, out_of_reach, occupied or outside_workspace")
    at: Point2D | None = None
    detail: str = ""


class TruthBody(WireModel):
    """Exact state of one body (ground truth, for the recorder and evaluation only)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.TruthBody"
    handle: str
    body_kind: Literal["object", "gesturer", "observer"]
    symbol: Symbol | None = None
    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    held_by: AgentId | None = None


class TruthState(Message):
    """Ground truth of every body. Agents never subscribe to it (P-1.6)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.TruthState"
    kind: Literal["TruthState"] = "TruthState"
    bodies: list[TruthBody]
    joint_names: list[str] = []
    joint_positions_rad: list[float] = []


class TruthEvent(Message):
    """A ground-truth event: what was picked or put down (1.2: ``place``, with ``at`` where it
    landed), what the experimenter moved."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.TruthEvent"
    kind: Literal["TruthEvent"] = "TruthEvent"
    event: Literal["pick", "place", "shuffle", "move"]
    agent_id: AgentId | None = None
    body_handle: str | None = None
    symbol: Symbol | None = None
    detail: str = ""
    at: Point2D | None = None


class ObjectPlacement(WireModel):
    SCHEMA_NAME: ClassVar[str] = "anchoring.ObjectPlacement"
    symbol: Symbol
    pose: PlanarPose


class MoveObjects(Message):
    """Experimenter query: put these objects at these poses (the layout must stay valid)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.MoveObjects"
    kind: Literal["MoveObjects"] = "MoveObjects"
    placements: Annotated[list[ObjectPlacement], Field(min_length=1)]


class ShuffleObjects(Message):
    """Experimenter query: move every free object to a new valid layout drawn from ``seed``."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ShuffleObjects"
    kind: Literal["ShuffleObjects"] = "ShuffleObjects"
    seed: int


class ExperimenterResult(Message):
    """Reply to MoveObjects and ShuffleObjects."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ExperimenterResult"
    kind: Literal["ExperimenterResult"] = "ExperimenterResult"
    ok: bool
    reason: str = ""
    placements: list[ObjectPlacement] = []
