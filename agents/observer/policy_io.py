"""Typed inputs (events) and outputs (intents) of the observer's dialogue policy.

A node turns what it receives into events, calls ``policy.step`` and carries out the intents
in order. Messages inside intents are complete wire models whose ``header.seq`` is 0: the
node's outbox assigns the real sequence number (P-2.2 counts every message of the sender on
any key, lockstep acknowledgements included, which the policy does not see) when it publishes
them (``AgentShell.send``).

Every intent the node answers with an event carries a ``request_id`` that the event must
echo, so a late answer to an abandoned request (a drive of a round given up) is recognised
and ignored. Units: simulation time in ns, lengths in metres, world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

from agents.observer.anchor_model import ModelPayload
from agents.runtime.logs import LogLevel
from agents.runtime.sequence import with_seq
from protocol.messages import (
    Arm,
    ConversationEnd,
    GestureStart,
    ObservationFailure,
    ObservationResult,
    PleasePoint,
    PointingDone,
    ProtocolError,
    ReadyToPoint,
    Replan,
    ShowReply,
    ShowRequest,
    TaskRequest,
    TaskResult,
)

LinkMessage = (
    ShowRequest
    | ShowReply
    | ReadyToPoint
    | PleasePoint
    | GestureStart
    | PointingDone
    | ObservationResult
    | Replan
    | ConversationEnd
    | ProtocolError
)


# ----------------------------------------------------------------------------- events


@dataclass(frozen=True)
class TaskRequested:
    """An operator's TaskRequest, decoded from ``{r}/tasks/{oa}``."""

    request: TaskRequest


@dataclass(frozen=True)
class LinkReceived:
    """A decoded message from ``{r}/link/{oa}``; its sender is ``message.header.sender``."""

    message: LinkMessage


@dataclass(frozen=True)
class TimerFired:
    """Simulation time moved on; the node sends it when ``now_ns >= state.deadline_ns`` (or
    at every tick: it is harmless before the deadline)."""


@dataclass(frozen=True)
class UnseenSpot:
    """Where the observer stood (``observer_xy_m``) watching the gesturer stand at
    ``gesturer_xy_m`` (metres, world frame) through a round in which no attempt saw the arm."""

    observer_xy_m: tuple[float, float]
    gesturer_xy_m: tuple[float, float]


@dataclass(frozen=True)
class ObservationPoseReached:
    """The observation pose was planned and driven to (``success``), or not, and why.
    ``spot``: on arrival, where the observer and the gesturer stood (positioning, metres)."""

    request_id: int
    success: bool
    reason: str = ""
    spot: UnseenSpot | None = None


@dataclass(frozen=True)
class GestureObserved:
    """Perception's verdict on the gesture of (round, attempt).

    On success ``model`` is the pointed object's model and ``object_xy_m`` its floor position
    (world frame, metres) from the observer's own cloud; on failure ``failure_reason`` says why.
    """

    request_id: int
    success: bool
    failure_reason: ObservationFailure | None = None
    model: ModelPayload | None = None
    object_xy_m: tuple[float, float] | None = None
    detail: str = ""


@dataclass(frozen=True)
class DetectionDone:
    """Result of detecting ``symbol`` with the stored models (paper Fig. 11): ``found`` with the
    object's floor position and which stored model matched, or not."""

    request_id: int
    found: bool
    object_xy_m: tuple[float, float] | None = None
    model_index: int | None = None
    distance: float | None = None
    detail: str = ""


@dataclass(frozen=True)
class PickDone:
    """Result of driving to the object and asking the world to pick it (P-6.4)."""

    request_id: int
    success: bool
    body_handle: str | None = None
    reason: str = ""


@dataclass(frozen=True)
class PutDownDone:
    """Result of putting the carried object down (P-6.10): ``at_xy_m`` where it landed (world,
    metres) on success, else ``reason`` says why not."""

    request_id: int
    success: bool
    at_xy_m: tuple[float, float] | None = None
    reason: str = ""


@dataclass(frozen=True)
class PeerPresent:
    """A gesturer's liveliness token appeared (or its AgentInfo arrived): ``symbols`` it can
    show, None when not known yet."""

    agent_id: str
    symbols: frozenset[str] | None = None


@dataclass(frozen=True)
class PeerLost:
    """An agent's liveliness token disappeared (P-3.2)."""

    agent_id: str


@dataclass(frozen=True)
class TaskAborted:
    """The node could not go on with the current task (an unexpected exception while carrying
    it out: a bug, reported and survived); ``reason`` says what failed. ``request``: the
    TaskRequest whose taking failed (the policy had not yet made it its task), else None."""

    reason: str
    request: TaskRequest | None = None


@dataclass(frozen=True)
class WorldLost:
    """The world's liveliness token disappeared (P-3.4): the task and its dialogue are over."""


@dataclass(frozen=True)
class StoreFailed:
    """The anchor store refused a write (changed under the observer, unreadable): the task
    fails with ``detail``, the process goes on (issue 18, finding 7)."""

    detail: str


Event = (
    TaskRequested
    | LinkReceived
    | TimerFired
    | ObservationPoseReached
    | GestureObserved
    | DetectionDone
    | PickDone
    | PutDownDone
    | PeerPresent
    | PeerLost
    | TaskAborted
    | WorldLost
    | StoreFailed
)


# ----------------------------------------------------------------------------- intents


@dataclass(frozen=True)
class SendLink:
    """Publish ``message`` on ``{r}/link/{to_agent_id}`` with the node's next seq."""

    to_agent_id: str
    message: LinkMessage

    def stamped(self, seq: int) -> LinkMessage:
        return with_seq(self.message, seq)


@dataclass(frozen=True)
class SendTaskResult:
    """Publish ``result`` on ``{r}/tasks/{oa}/result`` with the node's next seq."""

    result: TaskResult

    def stamped(self, seq: int) -> TaskResult:
        return with_seq(self.result, seq)


@dataclass(frozen=True)
class PlanObservation:
    """Plan the observation pose for the gesture of ``gesturer_id`` with ``arm`` (GA pose from
    the positioning system, eq 13), drive there, face the gesturer; then report
    ObservationPoseReached. ``unseen_from``: where earlier rounds of the dialogue watched
    every attempt without seeing the arm (not to be planned again while the GA stands there)."""

    request_id: int
    gesturer_id: str
    symbol: str
    arm: Arm
    round: int
    unseen_from: tuple[UnseenSpot, ...] = ()


@dataclass(frozen=True)
class ObserveGesture:
    """Observe the gesture that starts now (GestureStart) and is held ``hold_s``; then report
    GestureObserved for (round, attempt). ``set_aside_xy_m`` as DetectByModel's.
    ``after_ambiguous``: an earlier attempt of this round (the same pointing pose) was
    ambiguous, so a pick needs ActivityParams.decisive_probability."""

    request_id: int
    gesturer_id: str
    symbol: str
    arm: Arm
    round: int
    attempt: int
    hold_s: float
    set_aside_xy_m: tuple[tuple[float, float], ...] = ()
    after_ambiguous: bool = False


@dataclass(frozen=True)
class CancelMotion:
    """Stop any drive in progress (the conversation that needed it is over)."""


@dataclass(frozen=True)
class StoreModel:
    """Add ``model`` to the anchor store under ``symbol`` (atomically, before anything else
    relies on it)."""

    symbol: str
    model: ModelPayload
    anchored_from: str
    anchored_at_ns: int


@dataclass(frozen=True)
class RecordMatch:
    """Count one successful detection of ``symbol`` by its stored model ``model_index``."""

    symbol: str
    model_index: int | None
    matched_at_ns: int


@dataclass(frozen=True)
class DetectByModel:
    """Find ``symbol`` in the observer's own cloud with its stored models; report DetectionDone.
    ``set_aside_xy_m``: where (world x, y, metres) this task put other objects down; what
    stands there is not ``symbol``."""

    request_id: int
    symbol: str
    set_aside_xy_m: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class PickUp:
    """Drive to the object at ``object_xy_m`` (world, metres) and ask the world to pick it;
    report PickDone."""

    request_id: int
    symbol: str
    object_xy_m: tuple[float, float] | None


@dataclass(frozen=True)
class PutDown:
    """Put the carried ``symbol`` down: at ``at_xy_m`` (world, metres; driving to reach it), or
    at a free floor spot the activity chooses when None (to free the gripper); report
    PutDownDone."""

    request_id: int
    symbol: str
    at_xy_m: tuple[float, float] | None


@dataclass(frozen=True)
class LogLine:
    """A log record for ``{r}/{oa}/log``."""

    level: LogLevel
    text: str


Intent = (
    SendLink
    | SendTaskResult
    | PlanObservation
    | ObserveGesture
    | CancelMotion
    | StoreModel
    | RecordMatch
    | DetectByModel
    | PickUp
    | PutDown
    | LogLine
)
