"""Operator tasks for the observer ("pick up car") and their results."""

from typing import Annotated, ClassVar, Literal

from pydantic import Field

from protocol.identifiers import TASK_ID_PATTERN
from protocol.messages.base import Message, NonNegativeInt, Symbol

TaskId = Annotated[str, Field(pattern=TASK_ID_PATTERN)]


class TaskRequest(Message):
    """Operator -> observer: do ``action`` with the object ``symbol``."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.TaskRequest"
    kind: Literal["TaskRequest"] = "TaskRequest"
    task_id: TaskId
    action: Literal["pick_up"]
    symbol: Symbol


class TaskResult(Message):
    """Observer -> operator: how the task ended. Whether the right object was picked is for truth."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.TaskResult"
    kind: Literal["TaskResult"] = "TaskResult"
    task_id: TaskId
    symbol: Symbol
    outcome: Literal["succeeded", "failed", "rejected"]
    reason: str = ""
    used_gesture: bool
    attempts: NonNegativeInt = Field(description="gestures asked for (PleasePoint) over every conversation of the task")
    rounds: NonNegativeInt = Field(description="rounds begun over every conversation of the task (P-9.3)")
    sim_time_s: Annotated[float, Field(ge=0.0)]
    picked_body_handle: str | None = None
