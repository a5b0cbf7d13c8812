"""Typed inputs and outputs of the gesturer's dialogue policy (agents/gesturer/policy.py).

Events are what a node feeds the policy (a decoded link message, a timer tick, perception,
planning, motion and arm results, peer loss); intents are what the policy asks the node to do
(send a link message, capture and locate, plan, drive, move the arm, stop, log). Every intent
that the node answers carries the ``command_id`` or ``request_id`` its answering event must
echo, so a late answer to an old request is recognised and ignored.

Units: simulation time in nanoseconds (``_ns``), durations in seconds (``_s``), lengths in
metres, angles in radians, world frame (z up, yaw counter-clockwise from +x).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from agents.gesturer.ik import ArmSolution
from agents.gesturer.memory import Detection, MemoryParams, ObjectMemory
from agents.gesturer.perception.floor_obstacles import FloorView
from agents.gesturer.rivals import RivalViewParams
from agents.gesturer.search import SearchMap, SearchParams
from agents.gesturer.unknown_obstacles import SeenObstacleParams
from agents.planning.grid import Disc, GridSpec
from agents.runtime.logs import LogLevel
from agents.runtime.sequence import SeqFilter, with_seq
from protocol import timing
from protocol.kinematics import RobotBody
from protocol.messages import Message
from protocol.messages.geometry import PlanarPose

# -- configuration -----------------------------------------------------------------------------


@dataclass(frozen=True)
class DialogueTimeouts:
    """Deadlines in simulation seconds (docs/protocol.md Section 5 table, P-5.10).

    The protocol's values come from protocol/timing.py (the table of docs/protocol.md).
    ``show_reply_budget_s`` is how long the GA may look (and turn to search) before it must
    answer a ShowRequest; it is below ``show_reply_s`` (10 s, P-5.2) so the reply is in time.
    ``after_result_s`` is the wait for the observer's next step after an ObservationResult
    (PleasePoint, Replan or ConversationEnd: step 7 of the table).
    ``retract_margin_s`` bounds how long a retract may run beyond its commanded duration
    before the GA proceeds as if it were done (a lost JointState must not wedge it).
    """

    show_reply_s: float = timing.SHOW_REPLY_S
    show_reply_budget_s: float = 8.0
    ready_to_point_s: float = timing.READY_TO_POINT_S
    please_point_s: float = timing.PLEASE_POINT_S
    gesture_start_s: float = timing.GESTURE_START_S
    pointing_done_s: float = timing.POINTING_DONE_S
    observation_result_s: float = timing.OBSERVATION_RESULT_S
    after_result_s: float = timing.NEXT_STEP_S
    retract_margin_s: float = 30.0


@dataclass(frozen=True)
class PolicyConfig:
    """Everything the policy needs to know besides its state. Built from GesturerSettings and
    the robot's body, from its RobotDescription (P-6.7).

    ``search_map`` is the room from the prior map (P-6.8) for the active search
    (agents/gesturer/search.py); without one the GA only turns on the spot through a full
    circle (its step from the camera's field of view). ``search_passes``: how often the room
    is covered before not_found (what it cannot recognise may hide the target).
    ``search_budget_s``: simulation seconds a search may take after accepting (below the
    900 s of ReadyToPoint, P-5.3). ``contact_radius_m``:
    the footprint given to an unknown obstacle learnt from a bump (MotionState.contact);
    after a bump the GA backs (or drives) ``back_away_m`` straight away from it, without
    turning (a turn would sweep a corner into it), and plans again, up to
    ``max_bumps_per_round`` times (bumps are not counted as re-plans: each teaches it an
    obstacle). ``shape_switch_margin``: at the pointing pose, how far
    the shape evidence of the class's detection (the memory's, over every look) must lead that
    of the planned object before the GA re-plans towards it: a little hysteresis (the HOG
    scores of the target and its best look-alike lay within 0.05 of each other in 17 of 134
    views measured offline on similar-colour scenes), so that two objects scored alike do not
    use up the re-plans. ``rivals``: the comparing look at a symbol's places that look alike, once per
    conversation before it plans (agents/gesturer/rivals.py). ``seen_obstacles``: how what
    its camera shows of unknown things becomes obstacle discs (agents/gesturer/unknown_obstacles.py).
    """

    agent_id: str
    known_symbols: frozenset[str]
    body: RobotBody
    hold_s: float = 3.0
    arm_speed_rad_s: float = 1.0
    preferred_arm: str = "right"
    arm_side_tie_m: float = 0.02
    linear_speed_m_s: float = 0.4
    angular_speed_rad_s: float = 0.5
    max_attempts: int = timing.ATTEMPTS_PER_ROUND
    max_rounds: int = timing.ROUNDS
    max_replans_per_round: int = 2
    max_bumps_per_round: int = 6
    back_away_m: float = 0.2
    confirm_tolerance_m: float = 0.15
    shape_switch_margin: float = 0.05
    timeouts: DialogueTimeouts = field(default_factory=DialogueTimeouts)
    search_map: SearchMap | None = None
    search: SearchParams = field(default_factory=SearchParams)
    search_budget_s: float = 400.0
    search_passes: int = 2
    memory: MemoryParams = field(default_factory=MemoryParams)
    contact_radius_m: float = 0.1
    rivals: RivalViewParams = field(default_factory=RivalViewParams)
    seen_obstacles: SeenObstacleParams = field(default_factory=SeenObstacleParams)


# -- what perception and planning hand back ----------------------------------------------------


@dataclass(frozen=True)
class Sighting:
    """The target as the GA saw it: all detected object centroids (n, 3) in the world, metres,
    ``target_index`` the one that is the requested symbol."""

    objects_xyz_m: np.ndarray
    target_index: int

    @property
    def target_xyz_m(self) -> np.ndarray:
        return self.objects_xyz_m[self.target_index]


@dataclass(frozen=True)
class PlannedPose:
    """A pointing plan (Planning core, expected-time objective): the path and where it ends."""

    waypoints_xy_m: tuple[tuple[float, float], ...]
    goal: PlanarPose
    predicted_success: float
    t_total_s: float


# -- events ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinkReceived:
    """A decoded message from ``{r}/link/{me}``; the sender is ``message.header.sender``."""

    message: Message


@dataclass(frozen=True)
class Tick:
    """Simulation time moved on (a Clock); deadlines are checked against ``now_ns``."""


@dataclass(frozen=True)
class Located:
    """Answer to CaptureAndLocate: the GA's pose at capture (positioning system) and the
    target's sighting, or None when the target was not in view.

    ``detections``: every known object found in the frame with its symbol, for the object
    memory (None: only ``sighting`` is known, its other objects are remembered without a
    symbol); ``robots_xy_m``: where the other robots stood (positioning system, P-6.5), so a
    search does not drive into them; ``floor``: where the frame shows things it cannot
    recognise standing, and the floor free (agents/gesturer/perception/floor_obstacles.py).

    ``base`` is what IK points from at the confirm step: its yaw error goes straight into the
    pointing direction (2 deg sigma in the demo), so a node should average a few positioning
    readings taken while standing still rather than use one.
    """

    request_id: int
    base: PlanarPose
    sighting: Sighting | None
    detections: tuple[Detection, ...] | None = None
    robots_xy_m: tuple[tuple[float, float], ...] = ()
    floor: FloorView | None = None


@dataclass(frozen=True)
class PlanComputed:
    """Answer to PlanPointingPose: the plan, or None with ``reason``."""

    request_id: int
    plan: PlannedPose | None
    reason: str = ""


MotionStatus = Literal["arrived", "blocked", "preempted", "rejected"]


@dataclass(frozen=True)
class MotionFinished:
    """The terminal MotionState of a Drive or TurnInPlace command; ``contact_xy_m`` where the
    base touched what blocked it (MotionState.contact, world frame)."""

    command_id: int
    status: MotionStatus
    reason: str = ""
    contact_xy_m: tuple[float, float] | None = None


@dataclass(frozen=True)
class ArmFinished:
    """The terminal JointState of a MoveArm command ("done" or "rejected")."""

    command_id: int
    status: Literal["done", "rejected"]
    reason: str = ""


@dataclass(frozen=True)
class PeerLost:
    """A liveliness token disappeared (P-3.2)."""

    agent_id: str


@dataclass(frozen=True)
class WorldLost:
    """The world's liveliness token disappeared (P-3.4): what the GA sent it or it answered
    around the loss may never arrive (a router restarted or paused drops it)."""


@dataclass(frozen=True)
class WorldBack:
    """After a WorldLost, the world's token is back and its Clock came again (P-4.17)."""


@dataclass(frozen=True)
class ShutdownRequested:
    """The node is stopping (SIGINT/SIGTERM): refuse new requests, end the open conversation."""


Event = (
    LinkReceived
    | Tick
    | Located
    | PlanComputed
    | MotionFinished
    | ArmFinished
    | PeerLost
    | WorldLost
    | WorldBack
    | ShutdownRequested
)

# -- intents -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SendLink:
    """Publish ``message`` on ``{r}/link/{receiver_id}``.

    Its header has the right sender, conversation id and stamp but ``seq = 0``: the node owns
    the per-sender sequence counter (P-2.2, shared with its lockstep and command messages) and
    publishes it with the next seq (``AgentShell.send``).
    """

    receiver_id: str
    message: Message

    def stamped(self, seq: int) -> Message:
        return with_seq(self.message, seq)


LocatePurpose = Literal["find", "search", "confirm"]


@dataclass(frozen=True)
class CaptureAndLocate:
    """Capture the GA camera, detect and localize the known objects, answer with Located.

    ``purpose``: "find" on a request, "search" after a search turn, "confirm" at the pointing pose.
    """

    request_id: int
    symbol: str
    purpose: LocatePurpose


@dataclass(frozen=True)
class TurnInPlace:
    """FollowPath with no waypoints and ``final_yaw_rad``; answer with MotionFinished."""

    command_id: int
    final_yaw_rad: float
    angular_speed_rad_s: float
    linear_speed_m_s: float


@dataclass(frozen=True)
class PlanPointingPose:
    """Plan where to point from (Planning core) from ``sighting`` seen at ``base``; answer with
    PlanComputed. ``avoid`` are pointing poses of earlier rounds that failed: the planner
    should not return to them (a new round relocates, P-5.8). ``obstacles``: what the GA
    cannot recognise and must plan round (bumps and what its camera saw); ``seen``: those of
    them its camera saw, whose object-sized groups are distractors too (a bump is one disc,
    mostly on a wall or a box, and tells nothing of its size)."""

    request_id: int
    symbol: str
    round: int
    base: PlanarPose
    sighting: Sighting
    avoid: tuple[PlanarPose, ...]
    obstacles: tuple[Disc, ...] = ()
    seen: tuple[Disc, ...] = ()


@dataclass(frozen=True)
class Drive:
    """FollowPath through ``waypoints_xy_m`` ending at ``final_yaw_rad``; answer with MotionFinished.
    ``reverse``: back to the waypoints (FollowPath.reverse), to get clear of what it touched."""

    command_id: int
    waypoints_xy_m: tuple[tuple[float, float], ...]
    final_yaw_rad: float
    linear_speed_m_s: float
    angular_speed_rad_s: float
    reverse: bool = False


@dataclass(frozen=True)
class StopMotion:
    """Pre-empt any running path: FollowPath with no waypoints and no final yaw; no answer awaited."""

    command_id: int


ArmPurpose = Literal["point", "retract"]


@dataclass(frozen=True)
class MoveArm:
    """MoveJoints ``joint_names`` to ``positions_rad`` over ``duration_s``; answer with ArmFinished."""

    command_id: int
    arm: str
    joint_names: tuple[str, ...]
    positions_rad: tuple[float, ...]
    duration_s: float
    purpose: ArmPurpose


@dataclass(frozen=True)
class ConversationClosed:
    """The open conversation is over here (sent or received ConversationEnd, deadline, peer lost)."""

    peer_id: str
    conversation_id: str
    symbol: str
    outcome: Literal["anchored", "failed", "refused", "aborted"]
    reason: str


@dataclass(frozen=True)
class ShowSearch:
    """Publish the search's coverage (``{me}/viz/search/coverage``, foxglove.Grid): per cell of
    ``spec`` the probability that a target there was missed by every look (``miss``, (ny, nx))."""

    symbol: str
    spec: GridSpec
    miss: np.ndarray


@dataclass(frozen=True)
class LogLine:
    """A line for the agent's log stream at ``level`` (foxglove.Log's)."""

    level: LogLevel
    text: str


Intent = (
    SendLink
    | CaptureAndLocate
    | TurnInPlace
    | PlanPointingPose
    | Drive
    | StopMotion
    | MoveArm
    | ConversationClosed
    | ShowSearch
    | LogLine
)

# -- state -------------------------------------------------------------------------------------


class Phase(enum.Enum):
    """Where the gesturer is in docs/protocol.md's state machine (sub-steps of "preparing")."""

    IDLE = "idle"
    LOCATING = "locating"  # preparing: capture + detect (find, search or confirm)
    SEARCH_TURNING = "search_turning"  # preparing: turning or driving to the next search view
    PLANNING = "planning"  # preparing: pointing-pose plan requested
    DRIVING = "driving"  # preparing: following the planned path
    READY = "ready"  # ReadyToPoint sent; waiting for PleasePoint / results / Replan / end
    RAISING = "raising"  # pointing: GestureStart sent, arm moving to the target
    HOLDING = "holding"  # pointing: arm held at the target for hold_s
    RETRACTING = "retracting"  # pointing: PointingDone sent, arm returning to rest


PREPARING_PHASES = frozenset({Phase.LOCATING, Phase.SEARCH_TURNING, Phase.PLANNING, Phase.DRIVING})
POINTING_PHASES = frozenset({Phase.RAISING, Phase.HOLDING, Phase.RETRACTING})


@dataclass(frozen=True)
class SearchProgress:
    """An active search (agents/gesturer/search.py): the coverage grid (miss probability per
    cell, (ny, nx); replaced, never written in place), the circle headings still to look at,
    the looks and places so far, when it started (simulation ns), which pass over the room."""

    coverage: np.ndarray | None
    circle: tuple[float, ...]
    views: int
    places: tuple[tuple[float, float], ...]
    started_ns: int
    passes: int = 1


@dataclass(frozen=True)
class Conversation:
    """The one open conversation (P-5.14) and its progress.

    ``attempt`` is the last attempt pointed in ``round`` (0 before the first); ``result_seen``
    whether its ObservationResult arrived. ``replied`` is False until the ShowReply went out.
    ``deferred`` holds a PleasePoint or Replan that arrived while the arm was retracting.
    """

    peer_id: str
    conversation_id: str
    symbol: str
    request_seq: int
    round: int = 1
    attempt: int = 0
    result_seen: bool = False
    last_success: bool | None = None
    replied: bool = False
    replans: int = 0
    base: PlanarPose | None = None
    sighting: Sighting | None = None
    plan: PlannedPose | None = None
    solution: ArmSolution | None = None
    avoid: tuple[PlanarPose, ...] = ()
    deferred: Message | None = None
    search: SearchProgress | None = None
    bumps: int = 0
    retreats: int = 0
    escape_from: tuple[float, float] | None = None
    looked_from_further_back: bool = False
    compared_rivals: bool = False
    doubted_at_pointing_pose: bool = False  # a pointing pose's look doubted the planned place (once per conversation)
    compared_closer: bool = False  # the second comparing look, after one that could not tell them apart
    spent_places: tuple[tuple[float, float], ...] = ()  # planned places whose re-plans were used up
    robots_xy_m: tuple[tuple[float, float], ...] = ()  # the other robots at the last look (Located)
    opened_ns: int = 0  # when the ShowRequest arrived (simulation time): objects stand still since


@dataclass(frozen=True)
class GesturerState:
    """The whole state of the policy: immutable, replaced on every step.

    ``last_seq`` holds per sender the last header.seq accepted from it (P-5.11);
    ``pending_id`` is the request or command id the current phase waits for;
    ``deadline_ns``/``deadline_step`` the next deadline of the current phase (P-5.10);
    ``hold_until_ns`` ends HOLDING; ``locate_purpose`` what the pending CaptureAndLocate is for;
    ``arm_out`` is True while the arm is not known at rest, ``retract_id`` the running retract
    and ``retract_deadline_ns`` when to stop waiting for it, ``raised`` the arm last raised and
    how long its move back to rest takes; ``resync`` is set by a loss of the world (WorldLost)
    until it is back (WorldBack), ``resync_arm`` the arm that may have been out at the loss
    (a ``raised``); ``memory`` every object located
    in the session (agents/gesturer/memory.py) and ``contacts`` the unknown obstacles it
    bumped into: both outlive conversations.
    """

    phase: Phase = Phase.IDLE
    conversation: Conversation | None = None
    last_seq: SeqFilter = field(default_factory=SeqFilter)
    next_id: int = 1
    pending_id: int | None = None
    deadline_ns: int | None = None
    deadline_step: str = ""
    hold_until_ns: int | None = None
    locate_purpose: LocatePurpose = "find"
    arm_out: bool = False
    retract_id: int | None = None
    retract_deadline_ns: int | None = None
    raised: tuple[str, float] | None = None
    resync: bool = False
    resync_arm: tuple[str, float] | None = None
    shutting_down: bool = False
    memory: ObjectMemory = field(default_factory=ObjectMemory)
    contacts: tuple[Disc, ...] = ()
    seen_obstacles: tuple[Disc, ...] = ()
    """What its camera showed standing on the floor that it cannot recognise
    (agents/gesturer/unknown_obstacles.py)."""
    anchored: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    """(symbol, where the target stood, m) of the conversations that ended anchored, the last
    per symbol: what the peer now knows by that name."""

    @property
    def unknown_obstacles(self) -> tuple[Disc, ...]:
        """Everything it must plan round and has no model of: bumps and what its camera saw."""
        return self.contacts + self.seen_obstacles

    def anchored_at(self, symbol: str) -> tuple[float, float, float] | None:
        return next((xyz for name, xyz in self.anchored if name == symbol), None)

    def seq_of(self, sender: str) -> int | None:
        return self.last_seq.last_of(sender)
