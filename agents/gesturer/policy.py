"""The gesturer's side of the anchoring dialogue as a pure state machine (docs/protocol.md §5).

``GesturerPolicy(config).step(state, event, now_ns) -> (state, intents)`` is the whole
behaviour: no bus, no clock, no I/O. A node feeds it events (agents/gesturer/policy_types.py)
and executes the intents it returns, in order; the same code runs on MemoryBus in tests, on
Zenoh live, and offline from a recording.

States follow the spec's gesturer state machine, with "preparing" split into its steps:

    idle -> locating [-> search_turning -> locating]* -> planning -> driving -> locating (confirm)
         -> ready -> raising -> holding -> retracting -> ready -> ... -> idle

Rules and the statements they implement:

- ShowRequest: refused ``unknown_symbol`` for a symbol without a model, ``busy`` while another
  conversation is open, ``shutting_down`` while stopping; otherwise the GA looks once and
  accepts (P-5.2). A target neither in view nor in its object memory (agents/gesturer/memory.py)
  it then searches for (agents/gesturer/search.py: a full circle, then next-best views over
  the prior map), ending with ConversationEnd(failed, "not_found ...") once the reachable room
  is covered (P-5.3). ``not_found`` as a refusal is left for a first look that overruns the
  reply budget.
- A bump (MotionState.contact) is an obstacle from then on; the GA backs straight away from
  it and plans again. Nearer the target than its camera sees the floor, it moves back first.
- Accepted: plan the pointing pose from what was seen, drive, re-detect there; re-plan if
  the target moved or was not confirmed; then ReadyToPoint with the arm on the target's side,
  or ConversationEnd(failed) with the reason (P-5.3).
- PleasePoint: GestureStart, raise the arm, hold ``hold_s``, PointingDone, retract (P-5.5);
  the next attempt's PleasePoint or a Replan that comes during the retract waits for it.
- ObservationResult is recorded; the observer drives repeats (P-5.7) and Replan(round + 1)
  relocates the GA for a new round (P-5.8). ConversationEnd from the peer ends it (P-5.9).
- Deadlines in simulation time, per step of the spec's table (P-5.10): the GA ends the
  conversation with ConversationEnd(aborted) naming the step it waited for, or (failed) when
  its own preparation overran.
- Duplicates (``header.seq`` not above the last one taken in from that sender, whatever was
  done with it), other conversations and older (round, attempt) are ignored without an
  answer (P-5.11). A ShowRequest with a new seq of the conversation already open is a
  request whose reply was missed: the ShowReply is repeated (P-5.2), nothing restarts.
- A message of the open conversation not expected now gets ProtocolError(out_of_order) and
  is otherwise ignored (P-5.12). A ProtocolError is never answered (P-7.3).
- Peer lost: retract, stop, idle, nothing sent (P-5.13). One conversation at a time (P-5.14).
- World lost (P-3.4): the open conversation ends as aborted, told to the peer. What was sent
  to the world or answered by it around the loss may be gone (a router restarted or paused
  drops it: a stop, a retract, the MotionState that says the base arrived), so once the world
  is back (WorldBack, P-4.17) the GA stops its base and sends the arm that may be out to rest:
  a node that counts its standing still from its last command's end then has one again.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from agents.gesturer.ik import ArmSolution, arm_move_duration_s, solve_pointing
from agents.gesturer.memory import Detection, ObjectMemory, Remembered, remember
from agents.gesturer.perception.floor_obstacles import FloorView
from agents.gesturer.policy_types import (
    PREPARING_PHASES,
    ArmFinished,
    CaptureAndLocate,
    Conversation,
    ConversationClosed,
    Drive,
    Event,
    GesturerState,
    Intent,
    LinkReceived,
    Located,
    LocatePurpose,
    LogLine,
    MotionFinished,
    MoveArm,
    PeerLost,
    Phase,
    PlanComputed,
    PlanPointingPose,
    PolicyConfig,
    SearchProgress,
    SendLink,
    ShowSearch,
    ShutdownRequested,
    Sighting,
    StopMotion,
    Tick,
    TurnInPlace,
    WorldBack,
    WorldLost,
)
from agents.gesturer.rivals import rival_view, shows_all
from agents.gesturer.search import (
    SearchMap,
    after_look,
    circle_headings,
    covered_fraction,
    fresh_coverage,
    next_view,
    seen_cells,
    uncovered_near,
    view_template,
)
from agents.gesturer.unknown_obstacles import obstacles_after_look
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams
from agents.runtime.logs import LogLevel
from protocol.messages import (
    ConversationEnd,
    GestureStart,
    Header,
    Message,
    ObservationResult,
    PleasePoint,
    PointingDone,
    ProtocolError,
    ReadyToPoint,
    RefusalReason,
    Replan,
    ShowReply,
    ShowRequest,
)
from protocol.messages.geometry import PlanarPose

NS_PER_S = 1_000_000_000

DEBUG, INFO, WARNING = LogLevel.DEBUG, LogLevel.INFO, LogLevel.WARNING


def _ns(seconds: float) -> int:
    return round(seconds * NS_PER_S)


class _Step:
    """One call of ``step``: the state being rewritten and the intents emitted so far."""

    def __init__(self, config: PolicyConfig, state: GesturerState, now_ns: int) -> None:
        self.config = config
        self.state = state
        self.now_ns = now_ns
        self.intents: list[Intent] = []

    # -- small builders -------------------------------------------------------------------------
    def set(self, **changes: object) -> None:
        self.state = replace(self.state, **changes)

    def conv(self, **changes: object) -> None:
        assert self.state.conversation is not None
        self.state = replace(self.state, conversation=replace(self.state.conversation, **changes))

    def new_id(self) -> int:
        value = self.state.next_id
        self.set(next_id=value + 1)
        return value

    def log(self, level: LogLevel, text: str) -> None:
        self.intents.append(LogLine(level, text))

    def header(self, conversation_id: str) -> Header:
        return Header(sender=self.config.agent_id, conversation_id=conversation_id, seq=0, stamp_ns=self.now_ns)

    def send(self, receiver_id: str, message: Message) -> None:
        self.intents.append(SendLink(receiver_id, message))

    def send_peer(self, cls: type[Message], **fields: object) -> None:
        conv = self.state.conversation
        assert conv is not None
        self.send(conv.peer_id, cls(header=self.header(conv.conversation_id), **fields))

    def deadline(self, seconds: float, step: str) -> None:
        self.set(deadline_ns=self.now_ns + _ns(seconds), deadline_step=step)

    def out_of_order(self, message: Message, detail: str, field_path: str = "kind") -> None:
        """P-5.12: answer, and otherwise ignore; ``field_path`` "round" or "attempt" when only
        the numbers are wrong."""
        self.send(
            message.header.sender,
            ProtocolError(
                header=self.header(message.header.conversation_id),
                code="out_of_order",
                detail=detail,
                field_path=field_path,
                in_reply_to_schema=message.SCHEMA_NAME,
                in_reply_to_seq=message.header.seq,
            ),
        )
        self.log(WARNING, f"out of order from {message.header.sender}: {_kind(message)}: {detail}")

    # -- arm and base ---------------------------------------------------------------------------
    def retract(self) -> None:
        """Send the arm to rest if it may be out (P-5.5, P-5.13)."""
        if not self.state.arm_out or self.state.retract_id is not None:
            return
        conv = self.state.conversation
        solution = conv.solution if conv is not None else None
        side = solution.arm if solution is not None else self.config.preferred_arm
        arm = self.config.body.arm(side)
        start = solution.positions_rad if solution is not None else arm.rest_joints_rad
        # Interrupted mid-raise, the arm is between rest and the solution: this is the longest move.
        duration_s = arm_move_duration_s(arm, start, arm.rest_joints_rad, self.config.arm_speed_rad_s)
        command_id = self.new_id()
        self.intents.append(
            MoveArm(command_id, side, arm.joint_names, tuple(arm.rest_joints_rad), duration_s, "retract")
        )
        self.set(
            retract_id=command_id,
            retract_deadline_ns=self.now_ns + _ns(duration_s + self.config.timeouts.retract_margin_s),
        )

    def stop_if_moving(self) -> None:
        if self.state.phase in (Phase.SEARCH_TURNING, Phase.DRIVING):
            self.intents.append(StopMotion(self.new_id()))

    def locate(self, purpose: LocatePurpose) -> None:
        conv = self.state.conversation
        assert conv is not None
        request_id = self.new_id()
        self.intents.append(CaptureAndLocate(request_id, conv.symbol, purpose))
        self.set(phase=Phase.LOCATING, pending_id=request_id, locate_purpose=purpose)

    # -- ending ---------------------------------------------------------------------------------
    def close(self, outcome: str, reason: str, send_end: bool) -> None:
        """End the open conversation here: stop, retract, optionally tell the peer, go idle."""
        conv = self.state.conversation
        assert conv is not None
        self.stop_if_moving()
        self.retract()
        if send_end:
            self.send_peer(ConversationEnd, symbol=conv.symbol, outcome=outcome, reason=reason)
        self.intents.append(ConversationClosed(conv.peer_id, conv.conversation_id, conv.symbol, outcome, reason))  # type: ignore[arg-type]
        if outcome == "anchored" and conv.sighting is not None:
            x, y, z = (float(v) for v in conv.sighting.target_xyz_m[:3])
            xyz = (x, y, z)
            others = tuple(entry for entry in self.state.anchored if entry[0] != conv.symbol)
            self.set(anchored=(*others, (conv.symbol, xyz)))
        self.log(INFO, f"conversation {conv.conversation_id} with {conv.peer_id} ended: {outcome} {reason}".rstrip())
        self.set(
            phase=Phase.IDLE,
            conversation=None,
            pending_id=None,
            deadline_ns=None,
            deadline_step="",
            hold_until_ns=None,
        )

    def refuse_open(self, reason: str, detail: str) -> None:
        """Refuse the open conversation's own ShowRequest (not_found after the search)."""
        conv = self.state.conversation
        assert conv is not None
        self.send_peer(ShowReply, symbol=conv.symbol, accepted=False, reason=reason, detail=detail)
        self.conv(replied=True)
        self.stop_if_moving()
        self.intents.append(
            ConversationClosed(conv.peer_id, conv.conversation_id, conv.symbol, "refused", f"{reason}: {detail}")
        )
        self.log(INFO, f"refused {conv.symbol!r} to {conv.peer_id}: {reason}: {detail}")
        self.set(phase=Phase.IDLE, conversation=None, pending_id=None, deadline_ns=None, deadline_step="")


class GesturerPolicy:
    """The pure dialogue policy of a gesturer with ``config``; see the module docstring."""

    def __init__(self, config: PolicyConfig) -> None:
        if config.max_attempts < 1 or config.max_rounds < 1:
            raise ValueError("max_attempts and max_rounds must be at least 1")
        if not 0.0 < config.timeouts.show_reply_budget_s <= config.timeouts.show_reply_s:
            raise ValueError("timeouts.show_reply_budget_s must be in (0, show_reply_s]")
        if not config.hold_s < config.timeouts.pointing_done_s:
            raise ValueError("hold_s must be shorter than timeouts.pointing_done_s")
        if not 0.0 < config.search_budget_s < config.timeouts.ready_to_point_s:
            raise ValueError("search_budget_s must be in (0, timeouts.ready_to_point_s)")
        self.config = config
        self.view = view_template(config.body, config.search.reach_m)
        self.motion = MotionParams(config.linear_speed_m_s, config.angular_speed_rad_s)

    def initial_state(self) -> GesturerState:
        return GesturerState()

    def next_wake_ns(self, state: GesturerState) -> int | None:
        """The earliest simulation time at which the policy needs a Tick without any message
        (for IdleUntil, P-4.7); None when only a message or a command result can wake it.
        A deadline fires strictly after its time, so the wake is one nanosecond later."""
        times = [t + 1 for t in (state.deadline_ns, state.retract_deadline_ns) if t is not None]
        if state.hold_until_ns is not None:
            times.append(state.hold_until_ns)
        return min(times) if times else None

    def step(self, state: GesturerState, event: Event, now_ns: int) -> tuple[GesturerState, tuple[Intent, ...]]:
        """Advance by one event at simulation time ``now_ns``; return the new state and intents."""
        s = _Step(self.config, state, now_ns)
        self._timers(s)
        if isinstance(event, LinkReceived):
            self._on_link(s, event.message)
        elif isinstance(event, Located):
            self._on_located(s, event)
        elif isinstance(event, PlanComputed):
            self._on_plan(s, event)
        elif isinstance(event, MotionFinished):
            self._on_motion(s, event)
        elif isinstance(event, ArmFinished):
            self._on_arm(s, event)
        elif isinstance(event, PeerLost):
            self._on_peer_lost(s, event.agent_id)
        elif isinstance(event, WorldLost):
            self._on_world_lost(s)
        elif isinstance(event, WorldBack):
            self._on_world_back(s)
        elif isinstance(event, ShutdownRequested):
            s.set(shutting_down=True)
            if s.state.conversation is not None:
                s.close("aborted", "gesturer shutting down", send_end=True)
        elif not isinstance(event, Tick):  # pyright: ignore[reportUnnecessaryIsInstance] - callers are not all type-checked
            raise TypeError(f"not a gesturer policy event: {event!r}")
        self._timers(s)
        return s.state, tuple(s.intents)

    # -- time -----------------------------------------------------------------------------------
    def _timers(self, s: _Step) -> None:
        """Hold end, retract watchdog and dialogue deadlines (P-5.10), in simulation time."""
        st = s.state
        if st.retract_deadline_ns is not None and s.now_ns > st.retract_deadline_ns:
            s.log(WARNING, "arm retract not confirmed in time; treating the arm as at rest")
            s.set(retract_id=None, retract_deadline_ns=None, arm_out=False)
            self._after_retract(s)
        if s.state.phase is Phase.HOLDING and s.state.hold_until_ns is not None and s.now_ns >= s.state.hold_until_ns:
            self._finish_hold(s)
        st = s.state
        if st.conversation is not None and st.deadline_ns is not None and s.now_ns > st.deadline_ns:
            self._on_deadline(s, st.deadline_step)

    def _on_deadline(self, s: _Step, step: str) -> None:
        t = s.config.timeouts
        if step == "show_reply":
            s.refuse_open("not_found", f"target not seen within {t.show_reply_budget_s:g} s of looking")
        elif step == "ready_to_point":
            s.close(
                "failed",
                f"no pointing pose reached within {t.ready_to_point_s:g} s (ReadyToPoint, step 3)",
                send_end=True,
            )
        elif step == "pointing_done":
            s.close(
                "aborted",
                f"arm did not reach the pointing pose in time (PointingDone, step 6, {t.pointing_done_s:g} s)",
                send_end=True,
            )
        elif step == "please_point":
            s.close("aborted", f"no PleasePoint within {t.please_point_s:g} s of ReadyToPoint (step 4)", send_end=True)
        elif step == "observation_result":
            s.close(
                "aborted",
                f"no ObservationResult within {t.observation_result_s:g} s of PointingDone (step 7)",
                send_end=True,
            )
        else:
            s.close(
                "aborted",
                f"no PleasePoint, Replan or ConversationEnd within {t.after_result_s:g} s of ObservationResult"
                " (step 7)",
                send_end=True,
            )

    # -- link messages --------------------------------------------------------------------------
    def _on_link(self, s: _Step, message: Message) -> None:
        sender = message.header.sender
        last = s.state.seq_of(sender)
        taken, seqs = s.state.last_seq.take(sender, message.header.seq)
        if not taken:
            s.log(DEBUG, f"duplicate {_kind(message)} from {sender} (seq {message.header.seq} <= {last}) ignored")
            return
        # Every message taken in counts, answered out of order or ignored as stale alike, so a
        # repeated copy of it is never answered twice.
        s.set(last_seq=seqs)
        if isinstance(message, ProtocolError):
            s.log(WARNING, f"ProtocolError from {sender}: {message.code}: {message.detail}")  # P-7.3: never answered
            return
        if isinstance(message, ShowRequest):
            self._on_show_request(s, message)
            return
        conv = s.state.conversation
        if conv is None or sender != conv.peer_id or message.header.conversation_id != conv.conversation_id:
            s.log(
                DEBUG,
                f"{_kind(message)} of another conversation ({sender}, {message.header.conversation_id!r}) ignored",
            )
            return
        if isinstance(message, ConversationEnd):
            s.close(message.outcome, f"peer: {message.reason}".rstrip(": "), send_end=False)
        elif isinstance(message, PleasePoint):
            self._on_please_point(s, message)
        elif isinstance(message, ObservationResult):
            self._on_observation(s, message)
        elif isinstance(message, Replan):
            self._on_replan(s, message)
        else:
            s.out_of_order(message, f"{_kind(message)} is not a message a gesturer takes")

    def _on_show_request(self, s: _Step, message: ShowRequest) -> None:
        """P-5.2, P-5.14."""
        sender, cid = message.header.sender, message.header.conversation_id
        conv = s.state.conversation
        if conv is not None and conv.peer_id == sender and conv.conversation_id == cid:
            # A new request (its seq is new) of the open conversation: the observer missed the
            # reply. Every ShowRequest gets a ShowReply (P-5.2): repeat it if it went out; if
            # not, the one still to come answers both.
            if conv.replied:
                s.send_peer(ShowReply, symbol=conv.symbol, accepted=True)
            s.log(INFO, f"repeated ShowRequest of {cid} from {sender}")
            return
        if not cid:
            s.send(
                sender,
                ProtocolError(
                    header=s.header(""),
                    code="invalid",
                    detail="a ShowRequest needs a conversation id (P-5.1)",
                    field_path="header.conversation_id",
                    in_reply_to_schema=message.SCHEMA_NAME,
                    in_reply_to_seq=message.header.seq,
                ),
            )
            return

        def refuse(reason: RefusalReason, detail: str) -> None:
            s.send(
                sender,
                ShowReply(header=s.header(cid), symbol=message.symbol, accepted=False, reason=reason, detail=detail),
            )
            s.log(INFO, f"refused {message.symbol!r} to {sender} ({cid}): {reason}")

        if s.state.shutting_down:
            refuse("shutting_down", "the gesturer is stopping")
        elif message.symbol not in s.config.known_symbols:
            refuse(
                "unknown_symbol", f"no model for {message.symbol!r}; known: {', '.join(sorted(s.config.known_symbols))}"
            )
        elif conv is not None:
            refuse("busy", f"in conversation {conv.conversation_id} with {conv.peer_id}")
        else:
            s.set(
                conversation=Conversation(
                    peer_id=sender,
                    conversation_id=cid,
                    symbol=message.symbol,
                    request_seq=message.header.seq,
                    opened_ns=s.now_ns,
                )
            )
            s.deadline(s.config.timeouts.show_reply_budget_s, "show_reply")
            s.log(INFO, f"ShowRequest {message.symbol!r} from {sender} ({cid}): looking")
            s.locate("find")

    def _on_please_point(self, s: _Step, message: PleasePoint) -> None:
        conv = s.state.conversation
        assert conv is not None
        phase = s.state.phase
        if message.round < conv.round or (message.round == conv.round and message.attempt <= conv.attempt):
            s.log(DEBUG, f"stale PleasePoint round {message.round} attempt {message.attempt} ignored")  # P-5.11
            return
        if phase in PREPARING_PHASES:
            s.out_of_order(message, f"PleasePoint before ReadyToPoint of round {conv.round}")
        elif message.round > conv.round:
            s.out_of_order(
                message, f"PleasePoint for round {message.round}; the current round is {conv.round}", "round"
            )
        elif message.attempt != conv.attempt + 1 or message.attempt > s.config.max_attempts:
            s.out_of_order(
                message,
                f"PleasePoint attempt {message.attempt}; expected {conv.attempt + 1}"
                f" of at most {s.config.max_attempts} (P-5.7)",
                "attempt",
            )
        elif phase in (Phase.RAISING, Phase.HOLDING):
            s.out_of_order(message, f"PleasePoint while attempt {conv.attempt} is still being pointed")
        elif phase is Phase.RETRACTING or s.state.retract_id is not None:
            self._defer(s, message)
        else:
            self._point(s, message)

    def _point(self, s: _Step, message: PleasePoint) -> None:
        """P-5.5: GestureStart, then the arm."""
        conv = s.state.conversation
        assert conv is not None and conv.solution is not None
        solution = conv.solution
        arm = s.config.body.arm(solution.arm)
        s.conv(attempt=message.attempt, result_seen=False, last_success=None, deferred=None)
        s.send_peer(
            GestureStart,
            symbol=conv.symbol,
            arm=solution.arm,
            round=conv.round,
            attempt=message.attempt,
            hold_s=s.config.hold_s,
        )
        duration_s = arm_move_duration_s(arm, arm.rest_joints_rad, solution.positions_rad, s.config.arm_speed_rad_s)
        command_id = s.new_id()
        s.intents.append(
            MoveArm(command_id, solution.arm, solution.joint_names, solution.positions_rad, duration_s, "point")
        )
        s.set(phase=Phase.RAISING, pending_id=command_id, arm_out=True, raised=(solution.arm, duration_s))
        s.deadline(s.config.timeouts.pointing_done_s - s.config.hold_s, "pointing_done")

    def _finish_hold(self, s: _Step) -> None:
        """P-5.5: PointingDone after the hold, then retract."""
        conv = s.state.conversation
        assert conv is not None
        s.send_peer(PointingDone, symbol=conv.symbol, round=conv.round, attempt=conv.attempt)
        s.set(phase=Phase.RETRACTING, hold_until_ns=None, pending_id=None)
        s.deadline(s.config.timeouts.observation_result_s, "observation_result")
        s.retract()

    def _on_observation(self, s: _Step, message: ObservationResult) -> None:
        conv = s.state.conversation
        assert conv is not None
        key, current = (message.round, message.attempt), (conv.round, conv.attempt)
        if key < current or (key == current and conv.result_seen):
            s.log(DEBUG, f"stale ObservationResult round {message.round} attempt {message.attempt} ignored")
            return
        if key > current or s.state.phase not in (Phase.RETRACTING, Phase.READY) or conv.attempt == 0:
            s.out_of_order(
                message,
                f"ObservationResult for round {message.round} attempt {message.attempt} before its PointingDone",
            )
            return
        s.conv(result_seen=True, last_success=message.success)
        outcome = "success" if message.success else f"failed ({message.failure_reason})"
        s.log(INFO, f"observation round {message.round} attempt {message.attempt}: {outcome}")
        s.deadline(s.config.timeouts.after_result_s, "after_result")

    def _on_replan(self, s: _Step, message: Replan) -> None:
        conv = s.state.conversation
        assert conv is not None
        if message.round <= conv.round:
            s.log(DEBUG, f"stale Replan round {message.round} ignored")
            return
        if message.round != conv.round + 1 or message.round > s.config.max_rounds:
            s.out_of_order(
                message,
                f"Replan to round {message.round}; expected {conv.round + 1} of at most {s.config.max_rounds} (P-5.8)",
                "round",
            )
        elif s.state.phase is Phase.RETRACTING:
            self._defer(s, message)
        elif s.state.phase is Phase.READY:
            self._replan(s, message)
        else:
            s.out_of_order(message, f"Replan while {s.state.phase.value}")

    def _replan(self, s: _Step, message: Replan) -> None:
        """P-5.8: a new round; look again and relocate, avoiding the pose that failed."""
        conv = s.state.conversation
        assert conv is not None
        avoid = conv.avoid + ((conv.base,) if conv.base is not None else ())
        s.conv(
            round=message.round,
            attempt=0,
            result_seen=False,
            last_success=None,
            replans=0,
            bumps=0,
            retreats=0,
            avoid=avoid,
            solution=None,
            deferred=None,
        )
        s.log(INFO, f"Replan: round {message.round} ({message.reason})".replace(" ()", ""))
        s.deadline(s.config.timeouts.ready_to_point_s, "ready_to_point")
        s.locate("find")

    def _on_peer_lost(self, s: _Step, agent_id: str) -> None:
        """P-5.13: end locally, send nothing. A restarted peer starts its seq anew."""
        s.set(last_seq=s.state.last_seq.forget(agent_id))
        conv = s.state.conversation
        if conv is not None and conv.peer_id == agent_id:
            s.close("aborted", f"peer {agent_id} lost", send_end=False)

    def _on_world_lost(self, s: _Step) -> None:
        """P-3.4: what depends on the world is over; what to make sure of once it is back."""
        st = s.state
        arm = st.raised if st.arm_out else st.resync_arm
        if st.conversation is not None:
            s.close("aborted", "world_lost: the world's liveliness token is gone", send_end=True)
        s.set(resync=True, resync_arm=arm)

    def _on_world_back(self, s: _Step) -> None:
        """P-4.17: the world is back; stop the base and rest the arm, whatever was lost."""
        if not s.state.resync:
            return
        s.intents.append(StopMotion(s.new_id()))
        arm = s.state.resync_arm
        if arm is not None:
            side, duration_s = arm
            body_arm = s.config.body.arm(side)
            command_id = s.new_id()
            s.intents.append(
                MoveArm(command_id, side, body_arm.joint_names, tuple(body_arm.rest_joints_rad), duration_s, "retract")
            )
            s.set(
                arm_out=True,
                retract_id=command_id,
                retract_deadline_ns=s.now_ns + _ns(duration_s + s.config.timeouts.retract_margin_s),
            )
        s.log(INFO, "the world is back: base stopped" + (f", {arm[0]} arm to rest" if arm is not None else ""))
        s.set(resync=False, resync_arm=None)

    # -- command results ------------------------------------------------------------------------
    def _expected(self, s: _Step, phase: Phase, answer_id: int, what: str) -> bool:
        if s.state.phase is phase and s.state.pending_id == answer_id and s.state.conversation is not None:
            return True
        s.log(DEBUG, f"{what} {answer_id} not awaited (phase {s.state.phase.value}) ignored")
        return False

    def _on_located(self, s: _Step, event: Located) -> None:
        if not self._expected(s, Phase.LOCATING, event.request_id, "Located"):
            return
        conv = s.state.conversation
        assert conv is not None
        s.conv(base=event.base, robots_xy_m=event.robots_xy_m)
        purpose = s.state.locate_purpose
        self._remember(s, event)
        remembered = s.state.memory.of(conv.symbol)
        if conv.escape_from is not None and purpose != "confirm":
            s.conv(escape_from=None)
            if self._escape(s, event.base, conv.escape_from):
                return
        if purpose == "confirm":
            self._confirm(s, event)
        elif remembered is not None and not remembered.credible:
            places = ", ".join(_xy(e.xyz_m) for e in s.state.memory.hypotheses(conv.symbol))
            s.log(INFO, f"{conv.symbol!r} seen only where it looks like a look-alike ({places}): searching on")
            self._search(s, event, fallback=remembered)
        elif remembered is not None and self._circle_first(s, event):
            return
        elif remembered is not None:
            self._plan_on_memory(s, event, remembered)
        else:
            self._search(s, event)

    def _plan_on_memory(self, s: _Step, event: Located, remembered: Remembered) -> None:
        """Plan on the symbol's likeliest place ``remembered``, or on what this look saw of it."""
        conv = s.state.conversation
        assert conv is not None
        if event.sighting is None:
            s.log(INFO, f"{conv.symbol!r} not in view; planning from memory (seen at {_xy(remembered.xyz_m)})")
            target = remembered
        else:
            # What this look saw is the target (the class's detection, by shape): what the
            # memory holds from before may have been moved since (a shuffle between tasks);
            # unless it lies on an object of another kind (not a hypothesis of the symbol).
            # Not when what it saw is a rival seen before with clearly less shape evidence
            # than the likeliest, whose place this look may not show (similar-colour seed
            # 30: in round 3 the GA stood 0.36 m from the car, too near to see it, and
            # re-planned on the look-alike the look found instead).
            seen = _entry_at(s.state.memory, conv.symbol, event.sighting.target_xyz_m, s.config.memory.gate_m)
            target = remembered
            if (
                seen is not None
                and seen in s.state.memory.hypotheses(conv.symbol)
                and (seen.credible or not remembered.credible)
                and not _outweighed(seen, remembered, s.config.shape_switch_margin)
            ):
                target = seen
        anchored = _anchored_entry(s.state, conv.symbol, event, s.config.memory.gate_m)
        if anchored is not None and anchored != target:
            was = f"the one anchored before, still at {_xy(anchored.xyz_m)}"
            s.log(INFO, f"{conv.symbol!r}: {was}, not {_xy(target.xyz_m)}")
            target = anchored
        sighting = _planning_sighting(s.state.memory, event, conv.symbol, target)
        if not conv.replied:
            s.send_peer(ShowReply, symbol=conv.symbol, accepted=True)
            s.conv(replied=True)
            s.deadline(s.config.timeouts.ready_to_point_s, "ready_to_point")
            s.log(INFO, f"accepted {conv.symbol!r}: target at {_xy(sighting.target_xyz_m)}")
        if event.sighting is not None and self._look_from_further_back(s, event.base, sighting, event.robots_xy_m):
            return
        if self._compare_rivals(s, event):
            return
        self._plan(s, event.base, sighting)

    # -- memory and search ----------------------------------------------------------------------
    def _remember(self, s: _Step, event: Located) -> None:
        """Every look updates the one object memory (agents/gesturer/memory.py) and, while a
        search runs and the target was not seen (or only where it looks like a look-alike),
        its coverage."""
        conv = s.state.conversation
        assert conv is not None
        config = s.config
        seen: set[int] = set()
        if config.search_map is not None:
            cells, _ = seen_cells(config.search_map, self.view, event.base, config.search)
            seen = {int(c) for c in cells}

        def in_view(x_m: float, y_m: float) -> bool:
            spec = config.search_map.spec if config.search_map is not None else None
            if spec is None:
                return False
            iy, ix, inside = spec.cells_of(np.asarray(x_m), np.asarray(y_m))
            return bool(inside) and int(iy) * spec.nx + int(ix) in seen

        memory, dropped = remember(
            s.state.memory, _detections(event, conv.symbol), event.base, s.now_ns, in_view, config.memory
        )
        s.set(memory=memory)
        if event.floor is not None:
            self._remember_floor(s, event.floor, event.robots_xy_m)
        for entry in dropped:
            s.log(INFO, f"forgot {entry.symbol or 'an object'} at {_xy(entry.xyz_m)}: looks at its place missed it")
        search = conv.search
        likeliest = memory.of(conv.symbol)
        found = event.sighting is not None and likeliest is not None and likeliest.credible
        if search is not None and search.coverage is not None and not found:
            coverage = after_look(search.coverage, _search_map(config), self.view, event.base, config.search)
            s.conv(search=replace(search, coverage=coverage))

    def _remember_floor(self, s: _Step, floor: FloorView, robots_xy_m: tuple[tuple[float, float], ...]) -> None:
        """What the look shows standing on the floor that it cannot recognise becomes obstacles
        (agents/gesturer/unknown_obstacles.py); what it shows free is dropped."""
        search_map = s.config.search_map

        def inside_map(x_m: float, y_m: float) -> bool:
            if search_map is None:
                return True
            return bool(search_map.spec.cells_of(np.asarray(x_m), np.asarray(y_m))[2])

        robots = tuple(Disc(x, y, ROBOT_RADIUS_M + 0.1) for x, y in robots_xy_m)
        obstacles, added, dropped = obstacles_after_look(
            s.state.seen_obstacles, floor, inside_map, robots, s.config.seen_obstacles
        )
        s.set(seen_obstacles=obstacles)
        if added or dropped:
            s.log(DEBUG, f"camera: {added} unknown obstacle discs seen, {dropped} seen gone; {len(obstacles)} kept")

    def _search(self, s: _Step, event: Located, fallback: Remembered | None = None) -> None:
        """Look for a target not (or no longer) in view: accept first (P-5.3), turn through a
        full circle, then drive to next-best views until found or the reachable room is
        covered; then ConversationEnd(failed, "not_found ...") with where it looked. With a
        ``fallback`` (the likeliest of places seen that look like look-alikes of the symbol),
        a search that ends plans on that place instead: the shape stage may be wrong, and a
        place of the symbol's colour and kind beats none."""
        conv = s.state.conversation
        assert conv is not None
        config = s.config

        def give_up(why: str) -> None:
            if fallback is None:
                self._not_found(s, why)
                return
            s.log(INFO, f"{why}; of {conv.symbol!r} only look-alikes seen: planning on the likeliest")
            self._plan_on_memory(s, event, fallback)

        search = conv.search
        if search is None:
            coverage = None
            if config.search_map is not None:
                coverage = after_look(
                    fresh_coverage(config.search_map), config.search_map, self.view, event.base, config.search
                )
            circle = circle_headings(event.base.yaw_rad, config.body.camera.hfov_rad, config.search.circle_overlap)
            search = SearchProgress(coverage, circle, 1, ((event.base.x_m, event.base.y_m),), s.now_ns)
            where = "not in view" if fallback is None else "not yet seen where it does not look like a look-alike"
            s.log(INFO, f"{conv.symbol!r} {where}: searching (a circle of {len(circle) + 1} views first)")
        else:
            search = replace(search, views=search.views + 1)
            place = (event.base.x_m, event.base.y_m)
            if min(math.dist(place, p) for p in search.places) > 0.2:
                search = replace(search, places=search.places + (place,))
        s.conv(search=search)
        if not conv.replied:
            s.send_peer(ShowReply, symbol=conv.symbol, accepted=True)
            s.conv(replied=True)
            s.deadline(s.config.timeouts.ready_to_point_s, "ready_to_point")
            s.log(INFO, f"accepted {conv.symbol!r}, not yet in view: searching within the ReadyToPoint deadline")
        if search.coverage is not None:
            s.intents.append(ShowSearch(conv.symbol, _search_map(config).spec, search.coverage))
        elapsed_s = (s.now_ns - search.started_ns) / NS_PER_S
        if search.views >= config.search.max_views or elapsed_s >= config.search_budget_s:
            give_up(f"the search's budget ran out ({search.views} views, {elapsed_s:.0f} s)")
            return
        if search.circle:
            yaw = search.circle[0]
            s.conv(search=replace(search, circle=search.circle[1:]))
            self._search_motion(s, (), yaw)
            return
        if search.coverage is None:
            give_up("no prior map to search beyond the full circle")
            return
        search_map = _search_map(config)
        obstacles = _known_obstacles(s.state, event)
        move = next_view(search.coverage, search_map, self.view, event.base, config.search, self.motion, obstacles)
        if move is None and search.passes < config.search_passes:
            # Covered, yet not found: what it cannot recognise (a low wall, a box) may have hidden
            # the target, and the detector may have missed it. Look again from new places.
            s.log(INFO, f"the reachable room is covered without {conv.symbol!r}: searching it once more")
            coverage = fresh_coverage(search_map)
            search = replace(search, coverage=coverage, passes=search.passes + 1)
            s.conv(search=search)
            move = next_view(coverage, search_map, self.view, event.base, config.search, self.motion, obstacles)
        if move is None:
            give_up(f"the reachable room is covered ({search.passes} passes)")
            return
        s.log(
            DEBUG,
            f"search view {search.views + 1}: to {_xy(move.waypoints_xy_m[-1]) if move.waypoints_xy_m else 'here'}"
            f" facing {move.yaw_rad:.2f} rad, {move.gain_cells:.0f} cells new, {move.t_s:.1f} s",
        )
        self._search_motion(s, move.waypoints_xy_m, move.yaw_rad)

    def _escape(self, s: _Step, base: PlanarPose, contact: tuple[float, float]) -> bool:
        """Get clear of what a drive touched, without turning: back straight up when it is
        ahead, drive straight on when it is behind; False when it is already clear."""
        dx, dy = contact[0] - base.x_m, contact[1] - base.y_m
        if math.hypot(dx, dy) > s.config.body.base.footprint_radius_m + s.config.contact_radius_m + 0.05:
            return False
        ahead = dx * math.cos(base.yaw_rad) + dy * math.sin(base.yaw_rad) >= 0.0
        sign = -1.0 if ahead else 1.0
        step = s.config.back_away_m
        to = (base.x_m + sign * step * math.cos(base.yaw_rad), base.y_m + sign * step * math.sin(base.yaw_rad))
        room = s.config.search_map
        if room is not None:
            margin = s.config.body.base.footprint_radius_m
            spec = room.spec
            if not (
                spec.x_min_m + margin <= to[0] <= spec.x_max_m - margin
                and spec.y_min_m + margin <= to[1] <= spec.y_max_m - margin
            ):
                return False  # no room: plan from here
        command_id = s.new_id()
        s.intents.append(
            Drive(
                command_id,
                (to,),
                base.yaw_rad,
                s.config.linear_speed_m_s,
                s.config.angular_speed_rad_s,
                reverse=ahead,
            )
        )
        s.log(INFO, f"{'backing' if ahead else 'driving'} {step:.2f} m straight away from what it touched")
        s.set(phase=Phase.SEARCH_TURNING, pending_id=command_id)
        return True

    def _retreat(self, s: _Step, base: PlanarPose, sighting: Sighting) -> bool:
        """Standing nearer the target than the camera sees the floor, the planner could keep
        it there, where the confirm look cannot see it: first move away from the target to a
        little beyond that distance, facing it (backing up when it is ahead), then look and
        plan from there. Straight away from the target when there is room; else the nearest
        bearing round the target (``_retreat_point``) whose spot is inside the room, off its
        structure and clear of the objects seen (a GA that had pointed from a corner at one
        object stands there too close to its neighbour). False when it stands far enough (or
        no bearing has room)."""
        tx, ty = (float(v) for v in sighting.target_xyz_m[:2])
        near_m = float(self.view.distance_m.min())
        dx, dy = base.x_m - tx, base.y_m - ty
        distance_m = math.hypot(dx, dy)
        if distance_m >= near_m + 0.1 or distance_m < 1e-6:
            return False
        conv = s.state.conversation
        robots = () if conv is None else conv.robots_xy_m
        to = _retreat_point(s.config, base, sighting, near_m + 0.35, s.state.unknown_obstacles, robots)
        if to is None:
            return False
        ahead = (to[0] - base.x_m) * math.cos(base.yaw_rad) + (to[1] - base.y_m) * math.sin(base.yaw_rad) < 0.0
        command_id = s.new_id()
        s.intents.append(
            Drive(
                command_id,
                (to,),
                math.atan2(ty - to[1], tx - to[0]),
                s.config.linear_speed_m_s,
                s.config.angular_speed_rad_s,
                reverse=ahead,
            )
        )
        conv = s.state.conversation
        assert conv is not None  # a retreat only happens within a conversation
        s.conv(retreats=conv.retreats + 1)
        s.log(INFO, f"{distance_m:.2f} m from the target, nearer than the camera sees: moving back to {_xy(to)}")
        s.set(phase=Phase.SEARCH_TURNING, pending_id=command_id)
        return True

    def _look_from_further_back(
        self, s: _Step, base: PlanarPose, sighting: Sighting, robots_xy_m: tuple[tuple[float, float], ...]
    ) -> bool:
        """A search found the target, yet floor round the GA under its camera's near limit was
        never seen: the target may stand there and what was found be an object that looks like
        it (similar-colour seed 22: the car 0.53 m from the GA's start, never in view; a red
        cylinder 0.89 m away, the only "car" the circle saw, was pointed at). So, once per
        conversation, it backs straight away from what it found, on the line through its place,
        far enough that the whole ring under the near limit fits in the field of view (near
        limit over the sine of half the field of view; less, down to the near limit, where the
        floor ends sooner), looks back at its place and plans on
        what that look finds, as after any look. Not when the found object would then lie
        beyond the search's reach; not when that straight drive leaves the map's free floor or
        passes within a footprint of an object seen, a bump or another robot (a spot on another
        bearing was a drive across the room into the other robot's way: clutter seed 19); not
        once it has driven to a view of the search (those had the floor round it in sight).
        False when it plans from here."""
        conv = s.state.conversation
        assert conv is not None  # a search only runs within a conversation
        search = conv.search
        if conv.looked_from_further_back or search is None or search.coverage is None:
            return False
        start_xy_m = search.places[0]
        if len(search.places) > 1 or math.dist((base.x_m, base.y_m), start_xy_m) > 0.2:
            return False  # it drove to a view: the next-best views had the floor round it in sight
        config = s.config
        near_m = float(self.view.distance_m.min())
        back_m = near_m / math.sin(0.5 * config.body.camera.hfov_rad)
        tx, ty = (float(v) for v in sighting.target_xyz_m[:2])
        distance_m = math.hypot(base.x_m - tx, base.y_m - ty)
        if distance_m < 1e-6 or distance_m + back_m > config.search.reach_m:
            return False
        inner_m = config.body.base.footprint_radius_m + 0.05
        if not uncovered_near(
            search.coverage, _search_map(config), (base.x_m, base.y_m), inner_m, near_m, config.search
        ):
            return False
        ux, uy = (base.x_m - tx) / distance_m, (base.y_m - ty) / distance_m
        discs = [(d.x_m, d.y_m, d.radius_m) for d in s.state.unknown_obstacles]
        discs += [(float(p[0]), float(p[1]), 0.1) for p in sighting.objects_xyz_m]
        discs += [(x, y, ROBOT_RADIUS_M) for x, y in robots_xy_m]
        footprint_m = config.body.base.footprint_radius_m
        # As far back as the floor allows, down to the near limit (then the ring's side
        # towards the found object is in view): similar-colour seed 22 had 1 m of room.
        for step_m in np.linspace(back_m, near_m, 7):
            to = (base.x_m + float(step_m) * ux, base.y_m + float(step_m) * uy)
            if _straight_clear(_search_map(config), (base.x_m, base.y_m), to, discs, footprint_m):
                break
        else:
            return False
        behind = ux * math.cos(base.yaw_rad) + uy * math.sin(base.yaw_rad) < 0.0
        command_id = s.new_id()
        s.intents.append(
            Drive(
                command_id,
                (to,),
                math.atan2(base.y_m - to[1], base.x_m - to[0]),
                config.linear_speed_m_s,
                config.angular_speed_rad_s,
                reverse=behind,
            )
        )
        s.conv(looked_from_further_back=True)
        s.log(
            INFO,
            f"found {conv.symbol!r} at {_xy(sighting.target_xyz_m)} with the floor within {near_m:.2f} m unseen:"
            f" looking back from {_xy(to)}",
        )
        s.set(phase=Phase.SEARCH_TURNING, pending_id=command_id)
        return True

    def _circle_first(self, s: _Step, event: Located) -> bool:
        """While the first circle of a search runs and the symbol has two or more places that
        look alike, turn on through the rest of the circle before choosing: the first
        objects of the kind a circle meets may all be look-alikes (similar-colour seed 47:
        the circle stopped at the view of two yellow look-alikes, the duck lay in the next
        view and was never seen). True when it turned on."""
        conv = s.state.conversation
        assert conv is not None
        search = conv.search
        places = len(s.state.memory.hypotheses(conv.symbol))
        if search is None or not search.circle or places < 2:
            return False
        s.log(INFO, f"{places} places of {conv.symbol!r} look alike: turning through the rest of the circle first")
        self._search(s, event)
        return True

    def _compare_rivals(self, s: _Step, event: Located) -> bool:
        """Once per conversation, before planning, when the symbol has two or more places
        that look alike and the last look did not show them all near: drive to the pose
        soonest reached whose one look shows them side by side, near (agents/gesturer/
        rivals.py), and look; the class's detection in that look is the target, as after any
        look. The likeliest ``max_rivals`` places, or the two likeliest when no view holds
        them all. When that look could not tell its two best apart (their scores within
        ``shape_switch_margin``), once more, the two likeliest only and within the preferred
        range (similar-colour seed 48: three mugs compared from 1.1-1.5 m scored -0.06, -0.10
        and -0.38, and the GA pointed at a look-alike). False when it plans from here
        (nothing to compare, done, no such pose)."""
        conv = s.state.conversation
        assert conv is not None
        config = s.config
        rivals = s.state.memory.hypotheses(conv.symbol)[: config.rivals.max_rivals]
        nearer = replace(config.rivals, max_range_m=config.rivals.preferred_range_m)
        if config.search_map is None or len(rivals) < 2:
            return False
        if conv.compared_rivals:
            if conv.compared_closer or not _indecisive(event, conv.symbol, config.shape_switch_margin):
                return False
            s.conv(compared_closer=True)
            rivals, params = rivals[:2], nearer
        else:
            s.conv(compared_rivals=True)
            params = config.rivals
        base = event.base
        near_m = float(self.view.distance_m.min())
        hfov_rad = config.body.camera.hfov_rad
        places = [(float(e.xyz_m[0]), float(e.xyz_m[1])) for e in rivals]
        here = (base.x_m, base.y_m)
        if shows_all(here, base.yaw_rad, places, hfov_rad, near_m, params):
            return False  # this look compared them, near
        obstacles = _known_obstacles(s.state, event)
        search_map = _search_map(config)
        move = None
        for count in range(len(places), 1, -1):
            move = rival_view(places[:count], search_map, base, hfov_rad, near_m, self.motion, obstacles, params)
            if move is not None:
                places = places[:count]
                break
        if move is None:
            s.log(INFO, f"{len(rivals)} places of {conv.symbol!r} look alike; no pose shows two of them near")
            return False
        to = move.waypoints_xy_m[-1] if move.waypoints_xy_m else (base.x_m, base.y_m)
        s.log(
            INFO,
            f"{len(rivals)} places of {conv.symbol!r} look alike ({', '.join(_xy(p) for p in places)}):"
            f" comparing them{' again, nearer,' if params is nearer else ''} from {_xy(to)}",
        )
        self._search_motion(s, move.waypoints_xy_m, move.yaw_rad)
        return True

    def _search_motion(self, s: _Step, waypoints: tuple[tuple[float, float], ...], yaw_rad: float) -> None:
        command_id = s.new_id()
        if waypoints:
            s.intents.append(
                Drive(command_id, waypoints, yaw_rad, s.config.linear_speed_m_s, s.config.angular_speed_rad_s)
            )
        else:
            s.intents.append(TurnInPlace(command_id, yaw_rad, s.config.angular_speed_rad_s, s.config.linear_speed_m_s))
        s.set(phase=Phase.SEARCH_TURNING, pending_id=command_id)

    def _not_found(self, s: _Step, why: str) -> None:
        conv = s.state.conversation
        assert conv is not None
        search = conv.search
        where = ""
        if search is not None:
            places = ", ".join(_xy(p) for p in search.places)
            where = f"; {search.views} views from {len(search.places)} places ({places})"
            if search.coverage is not None:
                covered = covered_fraction(search.coverage, _search_map(s.config), s.config.search)
                where += f", {100 * covered:.0f} % of the floor covered"
        s.close("failed", f"not_found: {conv.symbol!r} not seen: {why}{where}", send_end=True)

    def _confirm(self, s: _Step, event: Located) -> None:
        """Re-detection at the pointing pose: point, or re-plan if the target moved or is gone.

        Objects stand still during a conversation, and look-alikes clear the detector like the
        target, so a re-detection at another place is not simply followed. When this look
        found the planned object too (above the threshold, not the class's detection), or
        found it on another place of the symbol that earlier looks found too (a rival: the
        planned place may lie too near to see or outside the view), the two are compared by
        their shape evidence over every look, this one included (agents/gesturer/memory.py):
        the GA re-plans towards the other one only when its evidence leads the planned one's
        by more than ``shape_switch_margin``, else points at the planned one; with the
        re-plans used up it points at the likeliest hypothesis (memory.ObjectMemory.of) instead of
        giving up. Before, this one look's HOG scores decided; from 0.8 to 1 m they flipped
        the choice made by a nearer comparing look, and then again (similar-colour seed 35,
        sixth pass). A re-detection on an object of
        another kind it remembers (as the block model once fired on the car at close range)
        keeps the planned one; one at a new place with the planned one not found is the
        target having moved: re-plan; unless a look of this conversation saw the planned
        place (objects stand still during one): then the two places are compared near first
        (``_compare_rivals``). Before, every re-detection 0.15 m or more from the plan
        was a re-plan, and the estimate jumping between the target and a look-alike used up
        the re-plans (similar-colour seeds 0, 1 and 7 on main). A target no look confirms is
        re-planned on away from the pose; with the re-plans used up on a place remembered
        from before this conversation, that place is forgotten and the room searched.
        """
        conv = s.state.conversation
        assert conv is not None and conv.sighting is not None
        memory = s.state.memory
        if event.sighting is None:
            if memory.of(conv.symbol) is None:
                s.log(INFO, f"{conv.symbol!r} is not where it was seen (looks at its place missed it): searching")
                s.conv(sighting=None, plan=None)
                self._search(s, event)
                return
            planned_entry = _entry_at(memory, conv.symbol, conv.sighting.target_xyz_m, s.config.memory.gate_m)
            remaining = memory.of(conv.symbol)
            if planned_entry is None and remaining is not None:
                # Looks at the planned place missed it and it is forgotten: plan on the place of
                # the symbol still remembered, not again on the forgotten one.
                self._replan_locally(
                    s,
                    event.base,
                    _planning_sighting(memory, event, conv.symbol, remaining),
                    f"target not confirmed at the pointing pose and forgotten there; "
                    f"remembered at {_xy(remaining.xyz_m)}",
                )
                return
            assert planned_entry is not None  # the returns above leave none else
            if conv.replans >= s.config.max_replans_per_round and planned_entry.seen_ns < conv.opened_ns:
                # Its re-plans used up on a place remembered from before this conversation
                # (a shuffle may have moved the object since) that no look confirms: search
                # the room rather than give up (multi-task seed 2, task 4: the duck stood
                # 0.29 m from the GA's start, too near to see; the GA planned on two places a
                # task before had seen it at, confirmed neither, and gave up). Once per such
                # place: it is forgotten, and what the search finds is seen in this one.
                s.log(
                    INFO,
                    f"{conv.symbol!r} not confirmed at {_xy(planned_entry.xyz_m)}, remembered from before this "
                    f"request, from {conv.replans + 1} pointing poses: forgotten there; searching the room for it",
                )
                s.set(memory=memory.without(planned_entry))
                s.conv(sighting=None, plan=None, replans=0, avoid=conv.avoid + (event.base,), search=None)
                self._search(s, event)
                return
            # Not from here again: the look from here did not show it (multi-task seed 9: the
            # block hid the mug, and the two re-plans chose this pose again and again).
            self._replan_locally(
                s, event.base, conv.sighting, "target not confirmed at the pointing pose", avoid_here=True
            )
            return
        planned = conv.sighting.target_xyz_m
        moved_m = _dist_m(event.sighting.target_xyz_m, planned)
        sighting = event.sighting
        planned_entry = _entry_at(memory, conv.symbol, planned, s.config.memory.gate_m)
        if (
            moved_m <= s.config.confirm_tolerance_m
            and planned_entry is not None
            and not planned_entry.credible
            and not conv.doubted_at_pointing_pose
        ):
            # Looked at from the pointing pose, nearer than before, the planned place now
            # looks like a look-alike (memory.Remembered.credible): search on from here, and
            # plan on it again only when the search finds nothing better (mixed seed 6: the
            # duck's look-alike, taken for it from 2.4 m, was pointed at from 0.8 m although
            # that look judged it a look-alike; the duck stood 35 deg outside the view).
            s.conv(doubted_at_pointing_pose=True)
            doubted = (
                f"from the pointing pose the {conv.symbol!r} at {_xy(planned_entry.xyz_m)} looks like a look-alike"
            )
            likeliest = memory.of(conv.symbol)
            if likeliest is not None and likeliest.credible:
                self._replan_locally(
                    s,
                    event.base,
                    _planning_sighting(memory, event, conv.symbol, likeliest),
                    f"{doubted}; it is seen at {_xy(likeliest.xyz_m)} too",
                )
                return
            s.log(INFO, f"{doubted}: looking for it elsewhere")
            s.conv(sighting=None, plan=None, search=None)  # a fresh circle from here, its own budget
            self._search(s, event, fallback=planned_entry)
            return
        if moved_m > s.config.confirm_tolerance_m:
            hypotheses = memory.hypotheses(conv.symbol)
            near = [h for h in hypotheses if _dist_m(h.xyz_m, planned) <= s.config.memory.gate_m]
            incumbent = min(near, key=lambda h: _dist_m(h.xyz_m, planned)) if near else None
            best = hypotheses[0] if hypotheses else None
            found = [d for d in _detections(event, conv.symbol) if d.symbol == conv.symbol]
            event_shape = max((d.shape for d in found if d.shape is not None), default=0.0)
            redetected = (
                None
                if incumbent is None
                else max(
                    (
                        d.shape if d.shape is not None else event_shape
                        for d in found
                        if _dist_m(d.xyz_m, incumbent.xyz_m) <= s.config.memory.gate_m
                    ),
                    default=None,
                )
            )
            other = _entry_at(memory, conv.symbol, event.sighting.target_xyz_m, s.config.memory.gate_m)
            on_other = any(
                e.symbol != conv.symbol
                and _dist_m(e.xyz_m, event.sighting.target_xyz_m) <= s.config.confirm_tolerance_m
                for e in memory.entries
            )
            if incumbent is not None and on_other:
                s.log(
                    WARNING,
                    f"the re-detection of {conv.symbol!r} fell {moved_m:.2f} m from the target, on another object "
                    f"seen before; pointing at the one planned on at {_xy(incumbent.xyz_m)}",
                )
                sighting = _planning_sighting(memory, event, conv.symbol, incumbent)
            elif incumbent is None or best is None or (redetected is None and not _seen_before(other, incumbent)):
                # The planned place seen in this conversation cannot have been left (objects
                # stand still during one): the new place is a look-alike of it, or it of the
                # new one. Compare the two near, as before planning, rather than follow the
                # new one (similar-colour seed 93: the first look's mug was a sphere, the
                # confirm's a cylinder 0.59 m away; the GA re-planned on the cylinder,
                # pointed at it, and never looked at the mug between them).
                if (
                    incumbent is not None
                    and incumbent.seen_ns >= conv.opened_ns
                    and not conv.compared_rivals
                    and self._compare_rivals(s, event)
                ):
                    return
                self._replan_locally(s, event.base, event.sighting, f"target {moved_m:.2f} m from where it was planned")
                return
            else:
                lead = (0.0 if other is None else other.shape_evidence) - incumbent.shape_evidence
                if lead <= s.config.shape_switch_margin:
                    s.log(
                        WARNING,
                        f"the re-detection of {conv.symbol!r} fell {moved_m:.2f} m from the target, on a look-alike "
                        f"with no more shape evidence ({lead:+.2f}); pointing at the one planned on at "
                        f"{_xy(incumbent.xyz_m)}",
                    )
                    sighting = _planning_sighting(memory, event, conv.symbol, incumbent)
                elif conv.replans < s.config.max_replans_per_round:
                    self._replan_locally(
                        s,
                        event.base,
                        event.sighting,
                        f"from the pointing pose the {conv.symbol!r} at {_xy(event.sighting.target_xyz_m)} has more "
                        f"shape evidence ({lead:+.2f}), {moved_m:.2f} m from where it was planned",
                    )
                    return
                else:
                    s.log(
                        WARNING,
                        f"re-plans used up between {len(hypotheses)} objects that look like {conv.symbol!r}: pointing "
                        f"at the likeliest, at {_xy(best.xyz_m)} (shape evidence {best.shape_evidence:+.2f})",
                    )
                    sighting = _planning_sighting(memory, event, conv.symbol, best)
        solution = solve_pointing(
            s.config.body, event.base, sighting.target_xyz_m, s.config.preferred_arm, s.config.arm_side_tie_m
        )
        if not isinstance(solution, ArmSolution):
            self._replan_locally(s, event.base, sighting, f"unreachable: {solution.detail}", avoid_here=True)
            return
        predicted = None if conv.plan is None else min(1.0, max(0.0, conv.plan.predicted_success))
        s.conv(sighting=sighting, solution=solution)
        s.send_peer(ReadyToPoint, symbol=conv.symbol, arm=solution.arm, round=conv.round, predicted_success=predicted)
        s.set(phase=Phase.READY, pending_id=None)
        s.deadline(s.config.timeouts.please_point_s, "please_point")
        s.log(
            INFO,
            f"ReadyToPoint round {conv.round} with the {solution.arm} arm, joints "
            f"{[round(math.degrees(q), 1) for q in solution.positions_rad]} deg",
        )

    def _replan_locally(
        self, s: _Step, base: PlanarPose, sighting: Sighting, why: str, avoid_here: bool = False
    ) -> None:
        """Within a round, up to ``max_replans_per_round`` times per place planned on; then give
        up (P-5.3). A re-plan onto a place of the target other than the one whose re-plans
        are used up (and than those before it) starts that place's own count, for at most
        ``MAX_BUDGETED_PLACES`` places: after a shuffle the GA planned on where a task
        before had seen the ball, the two looks from pointing poses showed nothing there,
        and when the third found the ball 1.27 m away it gave up (multi-task seed 71)."""
        conv = s.state.conversation
        assert conv is not None
        planned = conv.sighting.target_xyz_m if conv.sighting is not None else None
        new = sighting.objects_xyz_m[sighting.target_index]
        gate_m = s.config.memory.gate_m
        if (
            conv.replans >= s.config.max_replans_per_round
            and planned is not None
            and len(conv.spent_places) < MAX_BUDGETED_PLACES - 1
            and all(_dist_m(new, p) > gate_m for p in (*conv.spent_places, (float(planned[0]), float(planned[1]))))
        ):
            s.conv(replans=0, spent_places=(*conv.spent_places, (float(planned[0]), float(planned[1]))))
            conv = s.state.conversation
            assert conv is not None
        if conv.replans >= s.config.max_replans_per_round:
            s.close("failed", f"{why}; gave up after {conv.replans} re-plans", send_end=True)
            return
        s.log(INFO, f"re-planning: {why}")
        s.conv(replans=conv.replans + 1, avoid=conv.avoid + ((base,) if avoid_here else ()))
        self._plan(s, base, sighting)

    def _plan(self, s: _Step, base: PlanarPose, sighting: Sighting) -> None:
        conv = s.state.conversation
        assert conv is not None
        if conv.retreats < 2 and self._retreat(s, base, sighting):
            return
        request_id = s.new_id()
        s.conv(sighting=sighting)
        s.intents.append(
            PlanPointingPose(
                request_id,
                conv.symbol,
                conv.round,
                base,
                sighting,
                conv.avoid,
                s.state.unknown_obstacles,
                s.state.seen_obstacles,
            )
        )
        s.set(phase=Phase.PLANNING, pending_id=request_id)

    def _on_plan(self, s: _Step, event: PlanComputed) -> None:
        if not self._expected(s, Phase.PLANNING, event.request_id, "PlanComputed"):
            return
        if event.plan is None:
            s.close("failed", f"no pointing pose: {event.reason}", send_end=True)  # P-5.3
            return
        s.conv(plan=event.plan)
        command_id = s.new_id()
        s.intents.append(
            Drive(
                command_id,
                event.plan.waypoints_xy_m,
                event.plan.goal.yaw_rad,
                s.config.linear_speed_m_s,
                s.config.angular_speed_rad_s,
            )
        )
        s.set(phase=Phase.DRIVING, pending_id=command_id)

    def _on_motion(self, s: _Step, event: MotionFinished) -> None:
        phase = s.state.phase
        expected = phase in (Phase.SEARCH_TURNING, Phase.DRIVING) and self._expected(
            s, phase, event.command_id, "MotionFinished"
        )
        if expected and event.status == "blocked" and event.contact_xy_m is not None and "robot" not in event.reason:
            disc = Disc(float(event.contact_xy_m[0]), float(event.contact_xy_m[1]), s.config.contact_radius_m)
            s.set(contacts=s.state.contacts + (disc,))
            s.log(INFO, f"bumped into something at {_xy(event.contact_xy_m)}: an obstacle from now on")
            conv = s.state.conversation
            assert conv is not None
            if conv.bumps >= s.config.max_bumps_per_round:
                s.close("failed", f"path blocked: {event.reason}; gave up after {conv.bumps} bumps", send_end=True)
                return
            s.conv(bumps=conv.bumps + 1, escape_from=(disc.x_m, disc.y_m))
            s.locate("search")  # where it stands, then away from the contact
            return
        if phase is Phase.SEARCH_TURNING and expected:
            s.locate("search")
        elif phase is Phase.DRIVING and expected:
            if event.status == "arrived":
                s.locate("confirm")
                return
            conv = s.state.conversation
            assert conv is not None
            if conv.replans >= s.config.max_replans_per_round:
                s.close(
                    "failed",
                    f"path {event.status}: {event.reason}; gave up after {conv.replans} re-plans",
                    send_end=True,
                )
                return
            s.log(INFO, f"path {event.status} ({event.reason}); looking again to re-plan")
            s.conv(replans=conv.replans + 1)
            s.locate("find")
        elif phase not in (Phase.SEARCH_TURNING, Phase.DRIVING):
            s.log(DEBUG, f"MotionFinished {event.command_id} not awaited (phase {phase.value}) ignored")

    def _on_arm(self, s: _Step, event: ArmFinished) -> None:
        if event.command_id == s.state.retract_id:
            if event.status == "rejected":
                s.log(WARNING, f"arm retract rejected: {event.reason}")
            s.set(retract_id=None, retract_deadline_ns=None, arm_out=event.status == "rejected")
            self._after_retract(s)
            return
        if not self._expected(s, Phase.RAISING, event.command_id, "ArmFinished"):
            return
        if event.status == "rejected":
            s.close("failed", f"pointing arm motion rejected: {event.reason}", send_end=True)
            return
        # The hold's end is known, so no deadline runs while holding.
        s.set(
            phase=Phase.HOLDING,
            pending_id=None,
            hold_until_ns=s.now_ns + _ns(s.config.hold_s),
            deadline_ns=None,
            deadline_step="",
        )

    def _defer(self, s: _Step, message: Message) -> None:
        """Act on ``message`` once the arm is at rest, soon enough that GestureStart still
        goes out within its deadline (P-5.5, table step 4) even if the retract is never
        confirmed."""
        s.conv(deferred=message)
        latest_ns = s.now_ns + _ns(s.config.timeouts.gesture_start_s / 2.0)
        current = s.state.retract_deadline_ns
        s.set(retract_deadline_ns=latest_ns if current is None else min(current, latest_ns))

    def _after_retract(self, s: _Step) -> None:
        """pointing --arm retracted--> ready; then act on what waited for the retract."""
        if s.state.phase is Phase.RETRACTING:
            s.set(phase=Phase.READY)
        conv = s.state.conversation
        if s.state.phase is not Phase.READY or conv is None:
            return
        deferred = conv.deferred
        if isinstance(deferred, PleasePoint):
            self._point(s, deferred)
        elif isinstance(deferred, Replan):
            self._replan(s, deferred)


def _xy(xyz: object) -> str:
    """A position as "(x, y)" in metres, two decimals."""
    x, y = (float(v) for v in list(xyz)[:2])  # type: ignore[call-overload]
    return f"({x:.2f}, {y:.2f})"


MAX_BUDGETED_PLACES = 3
"""Places of the target a round re-plans on, each with its own re-plan count (_replan_locally)."""


def _indecisive(event: Located, symbol: str, margin: float) -> bool:
    """Whether the look found two or more places of ``symbol`` whose best two HOG scores lie
    within ``margin`` of each other."""
    scores = sorted(d.shape for d in _detections(event, symbol) if d.symbol == symbol and d.shape is not None)
    return len(scores) >= 2 and scores[-1] - scores[-2] <= margin


def _detections(event: Located, symbol: str) -> tuple[Detection, ...]:
    """What the look found, with symbols; from the sighting alone when the node gave no more
    (its target is ``symbol``, its other objects unnamed)."""
    if event.detections is not None:
        return event.detections
    if event.sighting is None:
        return ()
    return tuple(
        Detection(symbol if i == event.sighting.target_index else "", tuple(float(v) for v in xyz))  # type: ignore[arg-type]
        for i, xyz in enumerate(event.sighting.objects_xyz_m)
    )


def _known_obstacles(state: GesturerState, event: Located) -> tuple[Disc, ...]:
    """What the GA's base must keep off when it drives to a view: what it bumped into or saw
    and cannot recognise, every object it remembers (a 0.1 m disc) and the other robots at the last look."""
    remembered = tuple(Disc(float(e.xyz_m[0]), float(e.xyz_m[1]), 0.1) for e in state.memory.entries)
    robots = tuple(Disc(x, y, ROBOT_RADIUS_M) for x, y in event.robots_xy_m)
    return state.unknown_obstacles + remembered + robots


def _seen_before(entry: Remembered | None, incumbent: Remembered) -> bool:
    """Whether ``entry`` (the memory's entry at a confirm look's re-detection) is a place of
    the symbol other than ``incumbent`` that earlier looks found too: a rival, not the target
    having moved there."""
    return entry is not None and entry != incumbent and entry.looks > 1


def _outweighed(seen: Remembered, likeliest: Remembered, margin: float) -> bool:
    """Whether ``seen`` (a look's detection of the symbol) is a rival seen before whose shape
    evidence trails ``likeliest``'s by more than ``margin``."""
    return _seen_before(seen, likeliest) and likeliest.shape_evidence - seen.shape_evidence > margin


def _dist_m(a: object, b: object) -> float:
    """Floor distance (m) between two positions (x, y, ...)."""
    ax, ay = (float(v) for v in list(a)[:2])  # type: ignore[call-overload]
    bx, by = (float(v) for v in list(b)[:2])  # type: ignore[call-overload]
    return math.hypot(ax - bx, ay - by)


def _anchored_entry(state: GesturerState, symbol: str, event: Located, gate_m: float) -> Remembered | None:
    """The memory's entry of ``symbol`` where a conversation about it ended anchored, when this
    look saw something of the kind there again, or saw nothing of the kind at all: the peer
    knows that object by the name, so a later request for it is about it, whatever a look now
    scores higher (similar-colour seed 9: after the observer's pick failed, the second
    conversation pointed at a look-alike scored +0.02 better). A look that shows the place
    without it (a shuffle) leaves the choice to the look."""
    xyz = state.anchored_at(symbol)
    entry = None if xyz is None else _entry_at(state.memory, symbol, xyz, gate_m)
    if entry is None or event.sighting is None:
        return entry
    if event.detections is None:
        return None
    again = any(d.symbol == symbol and _dist_m(d.xyz_m, entry.xyz_m) <= gate_m for d in event.detections)
    return entry if again else None


def _entry_at(memory: ObjectMemory, symbol: str, xyz_m: object, gate_m: float) -> Remembered | None:
    """The memory's entry of ``symbol`` nearest ``xyz_m`` within ``gate_m``, None if none."""
    near = [e for e in memory.entries if e.symbol == symbol and _dist_m(e.xyz_m, xyz_m) <= gate_m]
    return min(near, key=lambda e: _dist_m(e.xyz_m, xyz_m)) if near else None


def _planning_sighting(memory: ObjectMemory, event: Located, symbol: str, target: Remembered) -> Sighting:
    """What the planner counts (eq 3) with ``target`` (a memory entry of ``symbol``) as the
    target: every object of this look (look-alikes included) and every other hypothesis of
    ``symbol``; when the look saw nothing, every remembered object. A point within 0.15 m of
    one already counted is that object."""
    if event.detections is not None and event.detections:
        seen = [d.xyz_m for d in event.detections]
    elif event.sighting is not None:
        seen = [tuple(float(v) for v in xyz) for xyz in event.sighting.objects_xyz_m]
    else:
        seen = [e.xyz_m for e in memory.entries]
    points: list[tuple[float, ...]] = [tuple(float(v) for v in target.xyz_m)]
    for xyz in seen + [h.xyz_m for h in memory.hypotheses(symbol)]:
        if all(_dist_m(xyz, p) > 0.15 for p in points):
            points.append(tuple(float(v) for v in xyz))
    return Sighting(np.array(points, dtype=np.float64).reshape(-1, 3), 0)


RETREAT_STEP_RAD = math.radians(20.0)
"""Bearings round the target tried for a retreat, this far apart, nearest the straight-away one first."""


def _retreat_point(
    config: PolicyConfig,
    base: PlanarPose,
    sighting: Sighting,
    reach_m: float,
    contacts: tuple[Disc, ...],
    robots_xy_m: tuple[tuple[float, float], ...] = (),
) -> tuple[float, float] | None:
    """Where to stand ``reach_m`` from the target of ``sighting``: on the bearing from the
    target nearest the GA's own, among those whose spot is inside the prior map's free floor
    (``SearchMap.blocked``: bounds and structure grown by the footprint), at least a footprint
    radius plus 0.1 m from the sighting's other objects and the bumps, and as far plus
    ROBOT_RADIUS_M from the other robots (``robots_xy_m``; multi-task seed 11: the GA backed
    from the block to 0.40 m of the observer, and every plan from there hit it); None when
    none is. Without a map only the straight-away spot is tried."""
    tx, ty = (float(v) for v in sighting.target_xyz_m[:2])
    distance_m = max(math.hypot(base.x_m - tx, base.y_m - ty), 1e-9)
    ux, uy = (base.x_m - tx) / distance_m, (base.y_m - ty) / distance_m
    room = config.search_map
    steps = int(math.pi / RETREAT_STEP_RAD) if room is not None else 0
    others = [
        (float(p[0]), float(p[1])) for i, p in enumerate(sighting.objects_xyz_m) if i != sighting.target_index
    ] + [(d.x_m, d.y_m) for d in contacts]
    clear_m = config.body.base.footprint_radius_m + 0.1
    for k in range(2 * steps + 1):
        turn_rad = (k + 1) // 2 * RETREAT_STEP_RAD * (1 if k % 2 else -1)
        c, si = math.cos(turn_rad), math.sin(turn_rad)
        to = (tx + reach_m * (c * ux - si * uy), ty + reach_m * (si * ux + c * uy))
        if room is not None:
            iy, ix, inside = room.spec.cells_of(np.asarray(to[0]), np.asarray(to[1]))
            if not bool(inside) or bool(room.blocked[int(iy), int(ix)]):
                continue
        if k and any(math.dist(to, o) < clear_m for o in others):
            continue
        if any(math.dist(to, r) < clear_m + ROBOT_RADIUS_M for r in robots_xy_m):
            continue
        return to
    return None


ROBOT_RADIUS_M = 0.35
"""Another robot as an obstacle disc (m): for the search's next views and the look from further back."""


def _straight_clear(
    room: SearchMap,
    start: tuple[float, float],
    end: tuple[float, float],
    discs: list[tuple[float, float, float]],
    footprint_m: float,
    step_m: float = 0.05,
) -> bool:
    """Whether the straight drive from ``start`` to ``end`` (m) stays on the prior map's free
    floor (``SearchMap.blocked``: bounds and structure grown by the footprint) and more than
    ``footprint_m`` from every disc (x, y, radius) m."""
    n = max(1, math.ceil(math.dist(start, end) / step_m))
    t = np.linspace(0.0, 1.0, n + 1)
    xs, ys = start[0] + t * (end[0] - start[0]), start[1] + t * (end[1] - start[1])
    iy, ix, inside = room.spec.cells_of(xs, ys)
    if not bool(inside.all()) or bool(room.blocked[iy, ix].any()):
        return False
    return all(float(np.min(np.hypot(xs - x, ys - y))) > r + footprint_m for x, y, r in discs)


def _kind(message: Message) -> str:
    """A message's ``kind`` as on the wire: its schema name without ``anchoring.`` (the codec
    rejects a message whose kind says otherwise)."""
    return message.SCHEMA_NAME.removeprefix("anchoring.")


def _search_map(config: PolicyConfig) -> SearchMap:
    """The prior map a search's coverage grid was made from: a search has coverage only when
    the configuration has a map."""
    assert config.search_map is not None
    return config.search_map
