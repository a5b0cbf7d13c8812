"""The anchoring dialogue between observer and gesturer (paper Sec. VI; docs/protocol.md, P-5.x).

Every message carries the conversation id in its header; ``round`` counts relocations
(starting at 1) and ``attempt`` counts gestures within a round (1 to 3 by default).
"""

from typing import Annotated, ClassVar, Literal

from pydantic import Field

from protocol.messages.base import Message, Symbol

Round = Annotated[int, Field(ge=1, le=1000)]
Attempt = Annotated[int, Field(ge=1, le=1000)]
Arm = Literal["left", "right"]


class ShowRequest(Message):
    """Observer -> gesturer: please show me the object you call ``symbol``."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ShowRequest"
    kind: Literal["ShowRequest"] = "ShowRequest"
    symbol: Symbol


RefusalReason = Literal["unknown_symbol", "not_found", "busy", "unreachable", "shutting_down"]


class ShowReply(Message):
    """Gesturer -> observer: the request is accepted, or refused with a reason."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ShowReply"
    kind: Literal["ShowReply"] = "ShowReply"
    symbol: Symbol
    accepted: bool
    reason: RefusalReason | None = None
    detail: str = ""


class ReadyToPoint(Message):
    """Gesturer -> observer: I am at my pointing pose and will point with ``arm``."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ReadyToPoint"
    kind: Literal["ReadyToPoint"] = "ReadyToPoint"
    symbol: Symbol
    arm: Arm
    round: Round
    predicted_success: Annotated[float, Field(ge=0.0, le=1.0)] | None = Field(
        default=None,
        description="the gesturer's own estimate that the observer will single out the target from this pose"
        " (P-5.15); informational, null when it has none",
    )


class PleasePoint(Message):
    """Observer -> gesturer: I am watching; point now (attempt ``attempt`` of round ``round``)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PleasePoint"
    kind: Literal["PleasePoint"] = "PleasePoint"
    round: Round
    attempt: Attempt


class GestureStart(Message):
    """Gesturer -> observer: the arm starts moving now; the observer synchronizes on this."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.GestureStart"
    kind: Literal["GestureStart"] = "GestureStart"
    symbol: Symbol
    arm: Arm
    round: Round
    attempt: Attempt
    hold_s: Annotated[float, Field(ge=0.0, le=60.0)] = Field(description="how long the arm holds the pose")


class PointingDone(Message):
    """Gesturer -> observer: the arm is held at the target; this is the symbol of what I point at."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PointingDone"
    kind: Literal["PointingDone"] = "PointingDone"
    symbol: Symbol
    round: Round
    attempt: Attempt


ObservationFailure = Literal["no_gesture_seen", "ambiguous", "target_not_in_view", "timeout"]


class ObservationResult(Message):
    """Observer -> gesturer: whether I found the pointed object; why not when not."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ObservationResult"
    kind: Literal["ObservationResult"] = "ObservationResult"
    round: Round
    attempt: Attempt
    success: bool
    failure_reason: ObservationFailure | None = None


class Replan(Message):
    """Observer -> gesturer: the attempts of a round are used up; both relocate for round ``round``."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.Replan"
    kind: Literal["Replan"] = "Replan"
    round: Round
    reason: str = ""


Outcome = Literal["anchored", "failed", "refused", "aborted"]


class ConversationEnd(Message):
    """Either side: the conversation is over, with its outcome and the reason."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.ConversationEnd"
    kind: Literal["ConversationEnd"] = "ConversationEnd"
    symbol: Symbol
    outcome: Outcome
    reason: str = ""
