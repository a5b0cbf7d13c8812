"""The observer policy's state: limits, the task in progress, the open conversation.

All frozen; ``policy.step`` returns a new state and never mutates the old one, so a node (or
a test, or a replay) can keep any snapshot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

from agents.observer.anchor_model import ModelPayload
from agents.observer.policy_io import UnseenSpot
from agents.observer.tasks.planner import PlanStep, domain_pddl
from agents.observer.tasks.problem import Fact
from agents.runtime.sequence import SeqFilter
from protocol import timing
from protocol.messages import Arm, ObservationFailure, TaskRequest

if TYPE_CHECKING:
    from agents.observer.activities.base import Activity

NS_PER_S = 1_000_000_000


class Phase(Enum):
    """What the observer waits for (docs/protocol.md, "State machine of the observer")."""

    IDLE = "idle"
    REQUESTING = "requesting"  # ShowRequest sent, waiting for ShowReply
    WAITING_READY = "waiting_ready"  # accepted or Replan sent, waiting for ReadyToPoint
    RELOCATING = "relocating"  # driving to the observation pose
    AWAITING_GESTURE = "awaiting_gesture"  # PleasePoint sent, waiting for GestureStart
    OBSERVING = "observing"  # GestureStart seen, waiting for PointingDone and perception
    DETECTING = "detecting"  # detecting the symbol with the stored model
    PICKING = "picking"  # driving to the object and picking it
    PLACING = "placing"  # driving to a place and putting the carried object down


@dataclass(frozen=True)
class DialogueLimits:
    """Attempts, rounds and deadlines (simulation seconds) of docs/protocol.md Section 5, plus
    the observer's own local deadlines."""

    attempts_per_round: int = timing.ATTEMPTS_PER_ROUND
    max_rounds: int = timing.ROUNDS
    show_reply_timeout_s: float = timing.SHOW_REPLY_S
    ready_timeout_s: float = timing.READY_TO_POINT_S
    gesture_start_timeout_s: float = timing.GESTURE_START_S
    pointing_done_timeout_s: float = timing.POINTING_DONE_S
    perception_timeout_s: float = 60.0
    relocation_timeout_s: float = 600.0
    detection_timeout_s: float = 120.0
    pick_timeout_s: float = 600.0
    place_timeout_s: float = 600.0
    max_task_replans: int = 3

    def __post_init__(self) -> None:
        if self.attempts_per_round < 1 or self.max_rounds < 1 or self.max_task_replans < 0:
            raise ValueError("attempts_per_round and max_rounds must be >= 1, max_task_replans >= 0")
        for name, value in vars(self).items():
            if name.endswith("_s") and not value > 0:
                raise ValueError(f"{name} must be > 0 s, got {value}")


def seconds_ns(seconds: float) -> int:
    return round(seconds * NS_PER_S)


@dataclass(frozen=True)
class Seen:
    """Perception saw the gesture and the object it points at: the object's model, and its
    floor position (world frame, metres) from the observer's own cloud when it has one."""

    model: ModelPayload
    object_xy_m: tuple[float, float] | None = None


@dataclass(frozen=True)
class Unseen:
    """The attempt's observation failed, and why (the ObservationResult's ``failure_reason``)."""

    failure: ObservationFailure


Verdict = Seen | Unseen
"""How an attempt went: a model to anchor, or the reason there is none."""


@dataclass(frozen=True)
class Conversation:
    """The open anchoring dialogue with one gesturer. It carries out the plan's steps from the
    task's current one up to ``dialogue_end``, the ``point`` step (execution.interpret).
    ``verdict`` is perception's on the current attempt, None until it comes."""

    conversation_id: str
    gesturer_id: str
    symbol: str
    dialogue_end: int
    round: int = 1
    attempt: int = 1
    arm: Arm | None = None
    pointing_done: bool = False
    verdict: Verdict | None = None
    spot: UnseenSpot | None = None  # where this round watches from, once there
    arm_seen: bool = False  # some attempt of this round saw the arm
    ambiguous_seen: bool = False  # some attempt of this round was ambiguous
    unseen_from: tuple[UnseenSpot, ...] = ()  # earlier rounds' spots where no attempt saw it


@dataclass(frozen=True)
class TaskProgress:
    """The task being executed: its plan, where execution is, and what it has cost so far.
    ``used_gesture``: a gesture of the task was watched (a PointingDone of the conversation came
    while the observer observed), not merely asked for."""

    request: TaskRequest
    started_ns: int
    symbol: str = ""  # the task's object: the request's symbol, or for a place what is carried
    plan: tuple[PlanStep, ...] = ()
    step_index: int = 0
    refuted: frozenset[Fact] = frozenset()
    replans: int = 0
    used_gesture: bool = False
    attempts: int = 0
    rounds: int = 0
    object_xy_m: tuple[float, float] | None = None
    picked_body_handle: str | None = None
    last_failure: str = ""
    # where (world x, y, metres) this task put down objects other than its own, to free the
    # gripper: what stands there is not what the task looks for (policy_io.DetectByModel)
    put_down_xy_m: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Pending:
    """The one request the policy waits for an answer to (its intent's ``request_id``), and the
    activity carrying it out (agents/observer/activities; the node keeps it here, the policy
    never looks at it). A new request or the end of the step replaces the record, and with it
    the activity: an activity cannot outlive the request it answers. ``command_id`` is the
    FollowPath whose end the activity waits for, if any."""

    request_id: int
    activity: Activity | None = field(default=None, compare=False, repr=False)
    command_id: int | None = None


@dataclass(frozen=True)
class ObserverState:
    """Everything the observer policy knows; build the first one with ``initial_state``."""

    agent_id: str
    limits: DialogueLimits
    domain_text: str = field(repr=False)
    anchored_symbols: frozenset[str] = frozenset()
    gesturers: tuple[tuple[str, frozenset[str] | None], ...] = ()
    carrying: str | None = None  # the symbol in the gripper (what it picked and has not put down)
    carried_handle: str | None = None
    phase: Phase = Phase.IDLE
    deadline_ns: int | None = None
    task: TaskProgress | None = None
    conversation: Conversation | None = None
    conversations_started: int = 0
    requests_issued: int = 0
    pending: Pending | None = None
    last_seq: SeqFilter = field(default_factory=SeqFilter)
    recent_task_ids: tuple[str, ...] = ()

    def seq_of(self, sender: str) -> int | None:
        return self.last_seq.last_of(sender)

    @property
    def pending_request_id(self) -> int | None:
        return None if self.pending is None else self.pending.request_id

    @property
    def busy(self) -> bool:
        return self.task is not None


def initial_state(
    agent_id: str,
    limits: DialogueLimits | None = None,
    anchored_symbols: frozenset[str] | set[str] = frozenset(),
    gesturers: dict[str, frozenset[str] | None] | None = None,
    domain_text: str | None = None,
) -> ObserverState:
    """A fresh, idle observer; ``anchored_symbols`` from the anchor store, ``gesturers`` those
    present in order of preference (id -> symbols they can show, None when unknown). Reads the shipped PDDL domain
    when ``domain_text`` is not given (the only file read; ``step`` itself does no I/O)."""
    return ObserverState(
        agent_id=agent_id,
        limits=limits or DialogueLimits(),
        domain_text=domain_text if domain_text is not None else domain_pddl(),
        anchored_symbols=frozenset(anchored_symbols),
        gesturers=tuple((gesturers or {}).items()),
    )
