"""Operator tasks for the observer ("pick up car") and their results."""

from typing import Annotated, ClassVar, Literal

from pydantic import Field, model_validator

from protocol.identifiers import TASK_ID_PATTERN
from protocol.messages.base import Message, NonNegativeInt, Symbol
from protocol.messages.geometry import Point2D

TaskId = Annotated[str, Field(pattern=TASK_ID_PATTERN)]


TaskAction = Literal["pick_up", "place", "bring"]


class TaskRequest(Message):
    """Operator -> observer: do ``action`` with the object ``symbol`` (P-9.1, P-9.5).

    ``pick_up`` (1.0): pick ``symbol`` up. 1.2 adds ``place``: put what the observer carries
    down at ``at`` (absent: at a free spot it chooses within its reach; ``symbol``, when given,
    must be what it carries), and ``bring``: pick
    ``symbol`` up and put it down at ``at``. ``at`` is a floor point, world frame, metres."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.TaskRequest"
    kind: Literal["TaskRequest"] = "TaskRequest"
    task_id: TaskId
    action: TaskAction
    symbol: Symbol | None = Field(default=None, description="the object; required unless action is place")
    at: Point2D | None = Field(
        default=None,
        description="place and bring: where to put it down (1.2); place without it: a free spot near the observer",
    )

    @model_validator(mode="after")
    def _action_arguments(self) -> "TaskRequest":
        if self.action != "place" and self.symbol is None:
            raise ValueError(f"action {self.action!r} needs a symbol")
        if self.action == "bring" and self.at is None:
            raise ValueError("action 'bring' needs at (a floor point)")
        if self.action == "pick_up" and self.at is not None:
            raise ValueError("action 'pick_up' takes no at")
        return self


TaskOutcome = Literal["succeeded", "failed", "rejected"]


class TaskResult(Message):
    """Observer -> operator: how the task ended. Whether the right object was picked is for truth."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.TaskResult"
    kind: Literal["TaskResult"] = "TaskResult"
    task_id: TaskId
    symbol: Symbol | None = Field(default=None, description="the task's object; absent only for a place of nothing")
    outcome: TaskOutcome
    reason: str = ""
    used_gesture: bool
    attempts: NonNegativeInt = Field(description="gestures asked for (PleasePoint) over every conversation of the task")
    rounds: NonNegativeInt = Field(description="rounds begun over every conversation of the task (P-9.3)")
    sim_time_s: Annotated[float, Field(ge=0.0)]
    picked_body_handle: str | None = None
