"""Introspection an agent publishes about its own decisions, for replay and analysis."""

from typing import Annotated, ClassVar, Literal

from pydantic import Field

from protocol.messages.base import Message, Symbol
from protocol.messages.geometry import PlanarPose, Point2D
from protocol.messages.world import CameraFrame


class PlanSummary(Message):
    """The outcome of one pointing or observation plan (the maps go out as foxglove.Grid)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PlanSummary"
    kind: Literal["PlanSummary"] = "PlanSummary"
    planner: Literal["pointing", "observation"]
    symbol: Symbol
    round: Annotated[int, Field(ge=1)]
    start: PlanarPose
    goal: PlanarPose
    path: list[Point2D]
    predicted_success: Annotated[float, Field(ge=0.0, le=1.0)]
    t_total_s: Annotated[float, Field(ge=0.0)]
    t_motion_s: Annotated[float, Field(ge=0.0)]
    max_success_goal: PlanarPose | None = None
    max_success: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    plan_time_ms: Annotated[float, Field(ge=0.0)] = 0.0


class PerceptionInput(Message):
    """What one perception decision of the observer ran on and what it decided, so that
    `anchoring evaluate` can re-run the pure perception on it offline (camera replies are
    query answers, which the recorder does not see).

    ``step`` "gesture": ``frames_before`` the reference frames (taken at GestureStart),
    ``frames_during`` the frames taken once the arm was held (PointingDone). ``step``
    "detection": one look for ``symbol`` by its stored models, the frame in ``frames_during``.
    ``ga_pose`` is the gesturer's positioning pose perception was given (None when unknown);
    ``decision`` the observer's outcome (an ObservationOutcome value, or "found" / "not_found")
    and ``selected_xy_m`` the centre of the object it chose, if any. (1.4) ``set_aside_xy_m``:
    places of objects perception was told are not ``symbol`` (the observer put them down
    during this task), which it passed over; left out when there are none (P-2.7).
    """

    SCHEMA_NAME: ClassVar[str] = "anchoring.PerceptionInput"
    kind: Literal["PerceptionInput"] = "PerceptionInput"
    step: Literal["gesture", "detection"]
    symbol: Symbol
    round: Annotated[int, Field(ge=1)] | None = None
    attempt: Annotated[int, Field(ge=1)] | None = None
    ga_pose: PlanarPose | None = None
    frames_before: Annotated[list[CameraFrame], Field(max_length=16)] = []
    frames_during: Annotated[list[CameraFrame], Field(min_length=1, max_length=16)]
    decision: Annotated[str, Field(max_length=64)]
    selected_xy_m: Point2D | None = None
    set_aside_xy_m: Annotated[list[Point2D], Field(min_length=1, max_length=64)] | None = None
