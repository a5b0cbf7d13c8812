"""Introspection an agent publishes about its own decisions, for replay and analysis."""

from typing import Annotated, ClassVar, Literal

from pydantic import Field

from protocol.messages.base import Message, Symbol
from protocol.messages.geometry import PlanarPose, Point2D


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
