"""The observer's task and dialogue policy as a pure state machine (docs/protocol.md Section 5
and 9, paper Sec. VI and Figs. 10-11).

``step(state, event, now_ns) -> (new_state, intents)``: no I/O, no clock, no randomness. A
task is planned in PDDL (agents/observer/tasks/) from what the observer knows; the plan is
executed step by step: the gesturer's steps through the anchoring dialogue, the observer's
own (detect by model, pick up) through intents whose results come back as events. A failed
step refutes the belief it rested on and the task is replanned, a bounded number of times.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

from agents.observer import policy_io as io
from agents.observer.policy_state import (
    Conversation,
    ObserverState,
    Pending,
    Phase,
    Seen,
    TaskProgress,
    Unseen,
    Verdict,
    seconds_ns,
)
from agents.observer.tasks.execution import StepKind, interpret
from agents.observer.tasks.planner import PlanStep, plan_task
from agents.observer.tasks.problem import Fact, Knowledge
from agents.runtime.logs import LogLevel
from protocol.messages import (
    ConversationEnd,
    GestureStart,
    Header,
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
from protocol.messages.link import Outcome as ConversationOutcome
from protocol.messages.tasks import TaskOutcome

Outcome = tuple[ObserverState, list[io.Intent]]
DEBUG, INFO, WARNING, ERROR = LogLevel.DEBUG, LogLevel.INFO, LogLevel.WARNING, LogLevel.ERROR
RECENT_TASKS = 16  # finished task ids remembered so a repeated TaskRequest is not run twice
DIALOGUE_PHASES = frozenset(
    {Phase.REQUESTING, Phase.WAITING_READY, Phase.RELOCATING, Phase.AWAITING_GESTURE, Phase.OBSERVING}
)
OWN_STEP_PHASES = frozenset({Phase.DETECTING, Phase.PICKING, Phase.PLACING})

_Answer = io.ObservationPoseReached | io.GestureObserved | io.DetectionDone | io.PickDone | io.PutDownDone


def step(state: ObserverState, event: io.Event, now_ns: int) -> Outcome:
    """Advance the observer by one event at simulation time ``now_ns``."""
    match event:
        case io.TaskRequested():
            return _on_task(state, event, now_ns)
        case io.LinkReceived():
            return _on_link(state, event.message, now_ns)
        case io.TimerFired():
            return _on_timer(state, now_ns)
        case io.ObservationPoseReached():
            return _on_pose_reached(state, event, now_ns)
        case io.GestureObserved():
            return _on_gesture_observed(state, event, now_ns)
        case io.DetectionDone():
            return _on_detection(state, event, now_ns)
        case io.PickDone():
            return _on_pick(state, event, now_ns)
        case io.PutDownDone():
            return _on_put_down(state, event, now_ns)
        case io.PeerPresent():
            gesturers = dict(state.gesturers) | {event.agent_id: event.symbols}  # a newcomer is least preferred
            return replace(state, gesturers=tuple(gesturers.items())), []
        case io.PeerLost():
            return _on_peer_lost(state, event.agent_id, now_ns)
        case io.TaskAborted():
            return _on_task_aborted(state, event, now_ns)
        case io.WorldLost():
            return _abandon_task(state, now_ns, "world_lost: the world's liveliness token is gone")
        case io.StoreFailed():
            return _abandon_task(state, now_ns, f"store_error: {event.detail}")
        case _:
            raise TypeError(f"not an observer policy event: {event!r}")


# ----------------------------------------------------------------------------- helpers
#
# ``state.task`` and ``state.conversation`` are Optional; what is set follows from the phase
# (a task in every phase but idle, a conversation in the dialogue's phases, and never a
# conversation without its task). Each handler reads them once, where it takes its event, and
# passes them on: the helpers take the task and the conversation as arguments, never read them
# from the state, and store in the state they return whatever they change.


class _Dialogue(NamedTuple):
    """The task and its open conversation, read together."""

    task: TaskProgress
    conversation: Conversation


def _dialogue_of(state: ObserverState) -> _Dialogue | None:
    """The open dialogue, or None. A conversation is opened by a step of the task
    (``_execute_next``) and ends no later than the task, so it never stands without one."""
    if state.task is None or state.conversation is None:
        return None
    return _Dialogue(state.task, state.conversation)


def _conversation_id(agent_id: str, number: int, now_ns: int) -> str:
    """A conversation id unique per observer across its restarts (P-5.1): the count of this
    instance's conversations alone starts again at 1 after a restart, and a gesturer that
    remembers the earlier instance's ended ``observer-1`` would take the new one for it. The
    simulated time in ms, which only grows within a world's epoch, tells the instances apart;
    the agent id is shortened when needed to keep within the wire's 64 characters."""
    suffix = f"-{number}-{now_ns // 1_000_000}"
    return f"{agent_id[: 64 - len(suffix)]}{suffix}"


def _header(state: ObserverState, now_ns: int, conversation_id: str = "") -> Header:
    return Header(sender=state.agent_id, conversation_id=conversation_id, seq=0, stamp_ns=now_ns)


def _in_dialogue(state: ObserverState, conversation: Conversation, now_ns: int) -> Header:
    """The header of a message of ``conversation``; send it with ``_to_gesturer``."""
    return _header(state, now_ns, conversation.conversation_id)


def _to_gesturer(conversation: Conversation, message: io.LinkMessage) -> io.SendLink:
    return io.SendLink(conversation.gesturer_id, message)


def _end_conversation(
    state: ObserverState, conversation: Conversation, now_ns: int, outcome: ConversationOutcome, reason: str = ""
) -> io.SendLink:
    end = ConversationEnd(
        header=_in_dialogue(state, conversation, now_ns), symbol=conversation.symbol, outcome=outcome, reason=reason
    )
    return _to_gesturer(conversation, end)


def _log(level: LogLevel, text: str) -> io.LogLine:
    return io.LogLine(level, text)


def _wait(state: ObserverState, phase: Phase, now_ns: int, timeout_s: float | None, **changes: object) -> ObserverState:
    deadline = None if timeout_s is None else now_ns + seconds_ns(timeout_s)
    return replace(state, phase=phase, deadline_ns=deadline, **changes)


def _request(state: ObserverState) -> tuple[ObserverState, int]:
    """A new request id for an intent the node answers; only its answer is awaited (whatever
    was pending before, and the activity carrying it out, is dropped)."""
    request_id = state.requests_issued + 1
    return replace(state, requests_issued=request_id, pending=Pending(request_id)), request_id


def _answers_pending(state: ObserverState, event: _Answer, phase: Phase) -> bool:
    return state.phase is phase and event.request_id == state.pending_request_id


def _finish_task(
    state: ObserverState, task: TaskProgress, now_ns: int, outcome: TaskOutcome, reason: str = ""
) -> Outcome:
    result = TaskResult(
        header=_header(state, now_ns),
        task_id=task.request.task_id,
        symbol=task.symbol or None,
        outcome=outcome,
        reason=reason,
        used_gesture=task.used_gesture,
        attempts=task.attempts,
        rounds=task.rounds,
        sim_time_s=max(0, now_ns - task.started_ns) / 1e9,
        picked_body_handle=task.picked_body_handle if outcome == "succeeded" else None,
    )
    level = INFO if outcome == "succeeded" else WARNING
    new_state = replace(
        state,
        task=None,
        conversation=None,
        phase=Phase.IDLE,
        deadline_ns=None,
        pending=None,
        recent_task_ids=(*state.recent_task_ids, task.request.task_id)[-RECENT_TASKS:],
    )
    return new_state, [
        io.SendTaskResult(result),
        _log(level, f"task {task.request.task_id} {outcome} {reason}".strip()),
    ]


# ----------------------------------------------------------------------------- tasks


def _on_task(state: ObserverState, event: io.TaskRequested, now_ns: int) -> Outcome:
    """Tasks are told apart by ``task_id``, not by seq: every ``anchoring task`` command is a
    new operator process whose seq starts at 0 again (P-2.2)."""
    request = event.request
    running = state.task.request.task_id if state.task is not None else None
    if request.task_id == running or request.task_id in state.recent_task_ids:
        return state, [_log(DEBUG, f"ignored repeated TaskRequest {request.task_id}")]
    refusal = _refusal(state, request)
    if refusal is not None:
        rejection = TaskResult(
            header=_header(state, now_ns),
            task_id=request.task_id,
            symbol=request.symbol,
            outcome="rejected",
            reason=refusal,
            used_gesture=False,
            attempts=0,
            rounds=0,
            sim_time_s=0.0,
        )
        return state, [io.SendTaskResult(rejection)]
    symbol = request.symbol if request.symbol is not None else state.carrying
    return _replan(state, TaskProgress(request=request, started_ns=now_ns, symbol=symbol or ""), now_ns, first=True)


def _refusal(state: ObserverState, request: TaskRequest) -> str | None:
    """Why the observer cannot take ``request`` now, or None (P-9.1, P-9.5): busy, or a place
    of nothing or of another object than the one it carries."""
    if state.task is not None:
        return f"busy with task {state.task.request.task_id}"
    if request.action == "place" and state.carrying is None:
        return "not_carrying: the gripper is empty, there is nothing to place"
    if request.action == "place" and request.symbol not in (None, state.carrying):
        return f"not_carrying: the gripper holds {state.carrying!r}, not {request.symbol!r}"
    return None


def _knowledge(state: ObserverState, task: TaskProgress) -> Knowledge:
    return Knowledge(
        observer_id=state.agent_id,
        symbol=task.symbol,
        anchored_symbols=state.anchored_symbols,
        gesturers=state.gesturers,
        refuted=task.refuted,
        carrying=_believed_carrying(state, task),
        deliver=task.request.action in ("place", "bring"),
    )


def _believed_carrying(state: ObserverState, task: TaskProgress) -> str | None:
    """What the planner takes the gripper to hold. The belief comes from the observer's own
    picks and put-downs only: the experimenter may have taken the object away since (a move
    releases it, P-6.4). So a pick-up of the very symbol it believes it holds plans as if the
    gripper were empty (a pick then tells: ``already_carrying``), and a put-down that finds the
    gripper empty (``not_carrying``) corrects the belief."""
    if task.request.action == "pick_up" and state.carrying == task.symbol:
        return None
    return state.carrying


def _replan(state: ObserverState, task: TaskProgress, now_ns: int, first: bool = False) -> Outcome:
    try:
        plan = plan_task(_knowledge(state, task), state.domain_text)
    except ValueError as error:
        return _finish_task(state, task, now_ns, "rejected" if first else "failed", str(error))
    if not plan.found:
        reason = task.last_failure or f"no plan: {task.symbol!r} is not anchored and no gesturer can show it"
        return _finish_task(state, task, now_ns, "failed", reason)
    steps = _put_down_first(plan.steps, state.agent_id)
    state, intents = _execute_next(state, replace(task, plan=steps, step_index=0), now_ns)
    shown = "\n".join(step.pddl() for step in steps) or "(goal holds)"
    return state, [_log(INFO, f"plan for {task.request.task_id}: {shown}"), *intents]


def _put_down_first(steps: tuple[PlanStep, ...], observer_id: str) -> tuple[PlanStep, ...]:
    """The observer's put-downs moved to the front of the plan. The planner may order one
    anywhere before the pick-up, even inside the steps one dialogue carries out together
    (execution.interpret), which would skip it. Moving it first keeps the plan valid: its only
    precondition, holding the object, is true from the start, and the only step that needs its
    effect (the empty gripper) is a pick-up, which comes later."""
    first = tuple(s for s in steps if s.action == "put-down" and s.args[1:] == (observer_id,))
    return first + tuple(s for s in steps if s not in first)


def _step_failed(state: ObserverState, task: TaskProgress, now_ns: int, refutes: Fact | None, reason: str) -> Outcome:
    refuted = task.refuted | {refutes} if refutes is not None else task.refuted
    task = replace(task, refuted=refuted, replans=task.replans + 1, last_failure=reason, object_xy_m=None)
    state = replace(state, task=task, conversation=None, phase=Phase.IDLE, deadline_ns=None, pending=None)
    if task.replans > state.limits.max_task_replans:
        return _finish_task(
            state, task, now_ns, "failed", f"{reason} (replanned {state.limits.max_task_replans} times)"
        )
    new_state, intents = _replan(state, task, now_ns)
    return new_state, [_log(WARNING, f"step failed: {reason}; replanning"), *intents]


def _execute_next(state: ObserverState, task: TaskProgress, now_ns: int) -> Outcome:
    """Start the plan step ``task`` is at (``task`` becomes the state's), or end the task when
    the plan is done."""
    state = replace(state, task=task)
    if task.step_index >= len(task.plan):
        return _finish_task(state, task, now_ns, "succeeded")
    meaning = interpret(task.plan, task.step_index, state.agent_id)
    limits = state.limits
    if meaning.kind is StepKind.DETECT_BY_MODEL:
        state, request_id = _request(state)
        return (
            _wait(state, Phase.DETECTING, now_ns, limits.detection_timeout_s),
            [io.DetectByModel(request_id, meaning.symbol, task.put_down_xy_m)],
        )
    if meaning.kind is StepKind.PICK_UP:
        state, request_id = _request(state)
        return (
            _wait(state, Phase.PICKING, now_ns, limits.pick_timeout_s),
            [io.PickUp(request_id, meaning.symbol, task.object_xy_m)],
        )
    if meaning.kind in (StepKind.PUT_DOWN, StepKind.PLACE):
        at = None
        if meaning.kind is StepKind.PLACE and task.request.at is not None:
            at = (task.request.at.x_m, task.request.at.y_m)
        state, request_id = _request(state)
        return (
            _wait(state, Phase.PLACING, now_ns, limits.place_timeout_s),
            [io.PutDown(request_id, meaning.symbol, at)],
        )
    gesturer_id, dialogue_end = meaning.gesturer_id, meaning.dialogue_end  # set for ASK_GESTURER
    if meaning.kind is StepKind.ASK_GESTURER and gesturer_id is not None and dialogue_end is not None:
        number = state.conversations_started + 1
        conversation = Conversation(
            _conversation_id(state.agent_id, number, now_ns), gesturer_id, meaning.symbol, dialogue_end
        )
        state = _wait(
            state,
            Phase.REQUESTING,
            now_ns,
            limits.show_reply_timeout_s,
            conversation=conversation,
            conversations_started=number,
            task=replace(task, rounds=task.rounds + 1),
        )
        request = ShowRequest(header=_in_dialogue(state, conversation, now_ns), symbol=meaning.symbol)
        return state, [_to_gesturer(conversation, request)]
    return _step_failed(state, task, now_ns, None, f"cannot execute plan step {task.plan[task.step_index].pddl()}")


def _dialogue_refutes(conversation: Conversation) -> Fact:
    return Fact("object-anchored", conversation.symbol, conversation.gesturer_id)


def _dialogue_failed(
    state: ObserverState,
    task: TaskProgress,
    conversation: Conversation,
    now_ns: int,
    reason: str,
    notify: ConversationOutcome | None,
) -> Outcome:
    """End the conversation (with ConversationEnd(``notify``) unless None) and replan."""
    intents: list[io.Intent] = [_end_conversation(state, conversation, now_ns, notify, reason)] if notify else []
    new_state, more = _step_failed(state, task, now_ns, _dialogue_refutes(conversation), reason)
    return new_state, intents + more


# ----------------------------------------------------------------------------- link


def _accept_seq(state: ObserverState, sender: str, seq: int) -> tuple[bool, ObserverState]:
    """P-5.11: a seq not above the last accepted one from that sender is a duplicate."""
    taken, seqs = state.last_seq.take(sender, seq)
    return taken, (replace(state, last_seq=seqs) if taken else state)


def _out_of_order(state: ObserverState, message: io.LinkMessage, now_ns: int, why: str) -> Outcome:
    """P-5.12: answer with ProtocolError(out_of_order) and otherwise ignore."""
    error = ProtocolError(
        header=_header(state, now_ns, message.header.conversation_id),
        code="out_of_order",
        detail=f"{message.kind} not expected: {why}",
        field_path="kind",
        in_reply_to_schema=message.SCHEMA_NAME,
        in_reply_to_seq=message.header.seq,
    )
    return state, [io.SendLink(message.header.sender, error)]


def _on_link(state: ObserverState, message: io.LinkMessage, now_ns: int) -> Outcome:
    accepted, state = _accept_seq(state, message.header.sender, message.header.seq)
    if not accepted:
        return state, [
            _log(DEBUG, f"ignored duplicate {message.kind} seq {message.header.seq} from {message.header.sender}")
        ]
    if isinstance(message, ProtocolError):  # P-7.3: never answered
        return state, [_log(WARNING, f"{message.header.sender} reported {message.code}: {message.detail}")]
    if isinstance(message, ShowRequest):  # an observer shows nothing
        reply = ShowReply(
            header=_header(state, now_ns, message.header.conversation_id),
            symbol=message.symbol,
            accepted=False,
            reason="unknown_symbol",
            detail="an observer does not show objects",
        )
        return state, [io.SendLink(message.header.sender, reply)]
    dialogue = _dialogue_of(state)
    if (
        dialogue is None
        or message.header.conversation_id != dialogue.conversation.conversation_id
        or message.header.sender != dialogue.conversation.gesturer_id
    ):
        return state, [_log(DEBUG, f"ignored {message.kind} of conversation {message.header.conversation_id!r}")]
    task, conversation = dialogue
    if _is_stale(state.phase, conversation, message):
        return state, [_log(DEBUG, f"ignored stale {message.kind} of an older round or attempt")]
    if isinstance(message, ConversationEnd):
        reason = f"gesturer ended the conversation: {message.outcome} {message.reason}".strip()
        cancel: list[io.Intent] = [io.CancelMotion()] if state.phase is Phase.RELOCATING else []
        new_state, intents = _step_failed(state, task, now_ns, _dialogue_refutes(conversation), reason)
        return new_state, cancel + intents
    handled = _expected(state, task, conversation, message, now_ns) if _is_current(conversation, message) else None
    if handled is None:
        return _out_of_order(
            state,
            message,
            now_ns,
            f"observer is {state.phase.value} in round {conversation.round}, attempt {conversation.attempt}",
        )
    return handled


def _is_stale(phase: Phase, conversation: Conversation, message: io.LinkMessage) -> bool:
    """P-5.11: of an older round or attempt, or of a step of this one already acted on."""
    if isinstance(message, ReadyToPoint):
        return message.round < conversation.round or (
            message.round == conversation.round and phase is not Phase.WAITING_READY
        )
    if isinstance(message, (GestureStart, PointingDone)):
        position = (message.round, message.attempt)
        current = (conversation.round, conversation.attempt)
        if position == current and isinstance(message, GestureStart):
            return phase is Phase.OBSERVING
        if position == current:
            return conversation.pointing_done
        return position < current
    return False


def _is_current(conversation: Conversation, message: io.LinkMessage) -> bool:
    if isinstance(message, ReadyToPoint):
        return message.round == conversation.round and message.symbol == conversation.symbol
    if isinstance(message, (GestureStart, PointingDone)):
        return (message.round, message.attempt) == (conversation.round, conversation.attempt)
    if isinstance(message, ShowReply):
        return message.symbol == conversation.symbol
    return True


def _expected(
    state: ObserverState, task: TaskProgress, conversation: Conversation, message: io.LinkMessage, now_ns: int
) -> Outcome | None:
    """What ``message`` does in the phase that waits for it; None when the phase waits for
    another message (or none comes this way: an observer's own kinds)."""
    phase = state.phase
    match message:
        case ShowReply() if phase is Phase.REQUESTING:
            return _on_show_reply(state, task, conversation, message, now_ns)
        case ReadyToPoint() if phase is Phase.WAITING_READY:
            return _on_ready(state, conversation, message, now_ns)
        case GestureStart() if phase is Phase.AWAITING_GESTURE:
            return _on_gesture_start(state, task, conversation, message, now_ns)
        case PointingDone() if phase is Phase.OBSERVING:
            return _on_pointing_done(state, task, conversation, message, now_ns)
        case _:
            return None


def _on_show_reply(
    state: ObserverState, task: TaskProgress, conversation: Conversation, message: ShowReply, now_ns: int
) -> Outcome:
    if message.accepted:
        return _wait(state, Phase.WAITING_READY, now_ns, state.limits.ready_timeout_s), []
    reason = f"gesturer {message.header.sender} refused {message.symbol!r}: {message.reason} {message.detail}".strip()
    return _step_failed(state, task, now_ns, _dialogue_refutes(conversation), reason)


def _on_ready(state: ObserverState, conversation: Conversation, message: ReadyToPoint, now_ns: int) -> Outcome:
    conversation = replace(conversation, arm=message.arm, attempt=1)
    state, request_id = _request(state)
    state = _wait(state, Phase.RELOCATING, now_ns, state.limits.relocation_timeout_s, conversation=conversation)
    return state, [
        io.PlanObservation(
            request_id,
            conversation.gesturer_id,
            conversation.symbol,
            message.arm,
            message.round,
            conversation.unseen_from,
        )
    ]


def _on_gesture_start(
    state: ObserverState, task: TaskProgress, conversation: Conversation, message: GestureStart, now_ns: int
) -> Outcome:
    state, request_id = _request(state)
    state = _wait(state, Phase.OBSERVING, now_ns, state.limits.pointing_done_timeout_s)
    return state, [
        io.ObserveGesture(
            request_id,
            conversation.gesturer_id,
            conversation.symbol,
            message.arm,
            message.round,
            message.attempt,
            message.hold_s,
            task.put_down_xy_m,
            after_ambiguous=conversation.ambiguous_seen,
        )
    ]


def _on_pointing_done(
    state: ObserverState, task: TaskProgress, conversation: Conversation, message: PointingDone, now_ns: int
) -> Outcome:
    if message.symbol != conversation.symbol:  # it points at something else: not our object
        conversation = replace(conversation, pointing_done=True)
        return _conclude_attempt(state, task, conversation, Unseen("ambiguous"), now_ns)
    # an arm moved (the gesturer holds it at its pointing pose) while the observer watched:
    # only this makes a task one that used a gesture (P-9.3, issue 15 item 7)
    task, conversation = replace(task, used_gesture=True), replace(conversation, pointing_done=True)
    if conversation.verdict is not None:
        return _conclude_attempt(state, task, conversation, conversation.verdict, now_ns)
    state = replace(state, task=task, conversation=conversation)
    return _wait(state, Phase.OBSERVING, now_ns, state.limits.perception_timeout_s), []


# ----------------------------------------------------------------------------- attempts


def _conclude_attempt(
    state: ObserverState, task: TaskProgress, conversation: Conversation, verdict: Verdict, now_ns: int
) -> Outcome:
    """Send ObservationResult and go on: anchored, next attempt, next round, or failed."""
    failure = verdict.failure if isinstance(verdict, Unseen) else None
    result = ObservationResult(
        header=_in_dialogue(state, conversation, now_ns),
        round=conversation.round,
        attempt=conversation.attempt,
        success=failure is None,
        failure_reason=failure,
    )
    intents: list[io.Intent] = [_to_gesturer(conversation, result)]
    if failure != "no_gesture_seen":
        conversation = replace(conversation, arm_seen=True)
    if failure == "ambiguous":
        conversation = replace(conversation, ambiguous_seen=True)
    if isinstance(verdict, Seen):
        return _anchored(state, task, conversation, verdict, now_ns, intents)
    intents.append(
        _log(WARNING, f"attempt {conversation.attempt} of round {conversation.round} failed: {verdict.failure}")
    )
    return _next_attempt(state, task, conversation, now_ns, verdict.failure, intents)


def _anchored(
    state: ObserverState,
    task: TaskProgress,
    conversation: Conversation,
    seen: Seen,
    now_ns: int,
    intents: list[io.Intent],
) -> Outcome:
    """Store the model, end the conversation, and go on with the plan after its ``point``."""
    intents = [
        *intents,
        io.StoreModel(conversation.symbol, seen.model, conversation.gesturer_id, now_ns),
        _end_conversation(state, conversation, now_ns, "anchored"),
    ]
    own_anchor = Fact("object-anchored", conversation.symbol, state.agent_id)  # a new model: usable again
    state = replace(state, conversation=None, anchored_symbols=state.anchored_symbols | {conversation.symbol})
    task = replace(
        task,
        step_index=conversation.dialogue_end + 1,
        object_xy_m=seen.object_xy_m,
        refuted=task.refuted - {own_anchor},
    )
    state, more = _execute_next(state, task, now_ns)
    return state, intents + more


def _next_attempt(
    state: ObserverState,
    task: TaskProgress,
    conversation: Conversation,
    now_ns: int,
    failure: str,
    intents: list[io.Intent],
) -> Outcome:
    limits = state.limits
    if conversation.attempt < limits.attempts_per_round:
        return _please_point(state, task, replace(conversation, attempt=conversation.attempt + 1), now_ns, intents)
    if conversation.round < limits.max_rounds:
        unseen = conversation.spot is not None and not conversation.arm_seen
        conversation = replace(
            _fresh_attempt(conversation),
            round=conversation.round + 1,
            attempt=1,
            arm=None,
            spot=None,
            arm_seen=False,
            ambiguous_seen=False,
            unseen_from=(*conversation.unseen_from, conversation.spot) if unseen else conversation.unseen_from,
        )
        state = _wait(
            state,
            Phase.WAITING_READY,
            now_ns,
            limits.ready_timeout_s,
            conversation=conversation,
            task=replace(task, rounds=task.rounds + 1),
        )
        replan = Replan(
            header=_in_dialogue(state, conversation, now_ns),
            round=conversation.round,
            reason=f"{limits.attempts_per_round} attempts failed, last: {failure}",
        )
        return state, [*intents, _to_gesturer(conversation, replan)]
    reason = f"no successful observation in {limits.max_rounds} rounds (last: {failure})"
    new_state, more = _dialogue_failed(state, task, conversation, now_ns, reason, notify="failed")
    return new_state, intents + more


def _fresh_attempt(conversation: Conversation) -> Conversation:
    return replace(conversation, pointing_done=False, verdict=None)


def _please_point(
    state: ObserverState, task: TaskProgress, conversation: Conversation, now_ns: int, intents: list[io.Intent]
) -> Outcome:
    conversation = _fresh_attempt(conversation)
    state = _wait(
        state,
        Phase.AWAITING_GESTURE,
        now_ns,
        state.limits.gesture_start_timeout_s,
        conversation=conversation,
        task=replace(task, attempts=task.attempts + 1),
    )
    please = PleasePoint(
        header=_in_dialogue(state, conversation, now_ns), round=conversation.round, attempt=conversation.attempt
    )
    return state, [*intents, _to_gesturer(conversation, please)]


# ----------------------------------------------------------------------------- local results


def _on_pose_reached(state: ObserverState, event: io.ObservationPoseReached, now_ns: int) -> Outcome:
    dialogue = _dialogue_of(state)
    if dialogue is None or not _answers_pending(state, event, Phase.RELOCATING):
        return state, [_log(DEBUG, f"ignored ObservationPoseReached of request {event.request_id}")]
    task, conversation = dialogue
    if event.success:
        return _please_point(state, task, replace(conversation, spot=event.spot), now_ns, [])
    return _round_lost(state, task, conversation, now_ns, f"observation pose not reached: {event.reason}")


def _round_lost(
    state: ObserverState, task: TaskProgress, conversation: Conversation, now_ns: int, reason: str
) -> Outcome:
    """No attempt is possible from here: a new round (both relocate), or the dialogue fails."""
    conversation = replace(conversation, attempt=state.limits.attempts_per_round)
    return _next_attempt(state, task, conversation, now_ns, reason, [_log(WARNING, reason)])


def _on_gesture_observed(state: ObserverState, event: io.GestureObserved, now_ns: int) -> Outcome:
    dialogue = _dialogue_of(state)
    if (
        dialogue is None
        or not _answers_pending(state, event, Phase.OBSERVING)
        or dialogue.conversation.verdict is not None
    ):
        return state, [_log(DEBUG, f"ignored perception result of request {event.request_id}")]
    task, conversation = dialogue
    verdict: Verdict = (
        Seen(event.model, event.object_xy_m)
        if event.success and event.model is not None
        else Unseen(event.failure_reason or "no_gesture_seen")
    )
    conversation = replace(conversation, verdict=verdict)
    if conversation.pointing_done:
        return _conclude_attempt(state, task, conversation, verdict, now_ns)
    return replace(state, conversation=conversation), []


def _on_detection(state: ObserverState, event: io.DetectionDone, now_ns: int) -> Outcome:
    task = state.task
    if task is None or not _answers_pending(state, event, Phase.DETECTING):
        return state, [_log(DEBUG, f"ignored DetectionDone of request {event.request_id}")]
    meaning = interpret(task.plan, task.step_index, state.agent_id)
    if not event.found:
        return _step_failed(
            state, task, now_ns, meaning.refutes, f"stored model did not find {meaning.symbol!r} {event.detail}".strip()
        )
    task = replace(task, step_index=task.step_index + 1, object_xy_m=event.object_xy_m)
    new_state, intents = _execute_next(state, task, now_ns)
    return new_state, [io.RecordMatch(meaning.symbol, event.model_index, now_ns), *intents]


def _on_pick(state: ObserverState, event: io.PickDone, now_ns: int) -> Outcome:
    task = state.task
    if task is None or not _answers_pending(state, event, Phase.PICKING):
        return state, [_log(DEBUG, f"ignored PickDone of request {event.request_id}")]
    if not event.success:
        return _step_failed(state, task, now_ns, None, f"pick-up failed: {event.reason}")
    symbol = interpret(task.plan, task.step_index, state.agent_id).symbol
    state = replace(state, carrying=symbol, carried_handle=event.body_handle)
    task = replace(task, step_index=task.step_index + 1, picked_body_handle=event.body_handle)
    return _execute_next(state, task, now_ns)


def _on_put_down(state: ObserverState, event: io.PutDownDone, now_ns: int) -> Outcome:
    """The gripper is free again; the task's own object (place, bring) keeps its body handle in
    the result, an object put down to free the gripper does not."""
    task = state.task
    if task is None or not _answers_pending(state, event, Phase.PLACING):
        return state, [_log(DEBUG, f"ignored PutDownDone of request {event.request_id}")]
    if not event.success and event.reason.startswith("not_carrying"):
        # the experimenter took the object away: the gripper is free, which a put-down wants
        state = replace(state, carrying=None, carried_handle=None)
        if interpret(task.plan, task.step_index, state.agent_id).kind is StepKind.PUT_DOWN:
            new_state, intents = _execute_next(state, replace(task, step_index=task.step_index + 1), now_ns)
            return new_state, [_log(INFO, "the gripper was empty already (the object was taken away)"), *intents]
    if not event.success:
        return _step_failed(state, task, now_ns, None, f"put-down failed: {event.reason}")
    placed = state.carried_handle if task.symbol == state.carrying else task.picked_body_handle
    where = "" if event.at_xy_m is None else f" at ({event.at_xy_m[0]:.2f}, {event.at_xy_m[1]:.2f})"
    if state.carrying != task.symbol and event.at_xy_m is not None:  # another object, put aside
        task = replace(task, put_down_xy_m=(*task.put_down_xy_m, event.at_xy_m))
    state = replace(state, carrying=None, carried_handle=None)
    put = task.plan[task.step_index]
    new_state, intents = _execute_next(
        state, replace(task, step_index=task.step_index + 1, picked_body_handle=placed), now_ns
    )
    return new_state, [_log(INFO, f"put {put.args[0]!r} down{where}"), *intents]


# ----------------------------------------------------------------------------- time and peers


def _on_timer(state: ObserverState, now_ns: int) -> Outcome:
    if state.deadline_ns is None or now_ns < state.deadline_ns:
        return state, []
    dialogue, task = _dialogue_of(state), state.task
    if dialogue is not None and state.phase in DIALOGUE_PHASES:
        return _dialogue_timed_out(state, dialogue.task, dialogue.conversation, now_ns)
    if task is not None and state.phase in OWN_STEP_PHASES:
        return _own_step_timed_out(state, task, now_ns)
    if task is not None:  # a dialogue phase without its conversation: never left to hang
        return _abandon_task(replace(state, deadline_ns=None), now_ns, "deadline passed without an open dialogue")
    return replace(state, deadline_ns=None), []


def _dialogue_timed_out(state: ObserverState, task: TaskProgress, conversation: Conversation, now_ns: int) -> Outcome:
    phase, limits = state.phase, state.limits
    if phase is Phase.REQUESTING:
        reason = f"no ShowReply within {limits.show_reply_timeout_s:g} s"
        return _dialogue_failed(state, task, conversation, now_ns, reason, "aborted")
    if phase is Phase.WAITING_READY:
        reason = f"no ReadyToPoint within {limits.ready_timeout_s:g} s"
        return _dialogue_failed(state, task, conversation, now_ns, reason, "aborted")
    if phase is Phase.RELOCATING:
        reason = f"observation pose not reached within {limits.relocation_timeout_s:g} s"
        new_state, intents = _round_lost(state, task, conversation, now_ns, reason)
        return new_state, [io.CancelMotion(), *intents]
    # AWAITING_GESTURE or OBSERVING, P-5.10: the attempt failed with timeout
    return _conclude_attempt(state, task, conversation, Unseen("timeout"), now_ns)


def _own_step_timed_out(state: ObserverState, task: TaskProgress, now_ns: int) -> Outcome:
    phase, limits = state.phase, state.limits
    if phase is Phase.DETECTING:
        meaning = interpret(task.plan, task.step_index, state.agent_id)
        return _step_failed(
            state, task, now_ns, meaning.refutes, f"detection took over {limits.detection_timeout_s:g} s"
        )
    if phase is Phase.PICKING:
        return _step_failed(state, task, now_ns, None, f"pick-up took over {limits.pick_timeout_s:g} s")
    return _step_failed(state, task, now_ns, None, f"put-down took over {limits.place_timeout_s:g} s")  # PLACING


def _abandon_task(state: ObserverState, now_ns: int, reason: str) -> Outcome:
    """The task cannot go on (the world is gone, P-3.4; the store failed): it fails with
    ``reason``, and an open dialogue is ended for the gesturer."""
    task, conversation = state.task, state.conversation
    if task is None:
        return state, [_log(WARNING, reason)]
    reason = f"{reason} ({state.phase.value})"
    notify: list[io.Intent] = []
    if conversation is not None:
        notify = [_end_conversation(state, conversation, now_ns, "aborted", reason)]
    new_state, more = _finish_task(state, task, now_ns, "failed", reason)
    return new_state, notify + more


def _on_peer_lost(state: ObserverState, agent_id: str, now_ns: int) -> Outcome:
    """P-5.13: the conversation ends locally as aborted, nothing is sent, the task fails."""
    gesturers = tuple((g, s) for g, s in state.gesturers if g != agent_id)
    # a peer that comes back is a new process whose seq starts at 0 again (P-2.2)
    state = replace(state, gesturers=gesturers, last_seq=state.last_seq.forget(agent_id))
    dialogue = _dialogue_of(state)
    if dialogue is None or dialogue.conversation.gesturer_id != agent_id:
        return state, []
    intents: list[io.Intent] = [io.CancelMotion()] if state.phase is Phase.RELOCATING else []
    new_state, more = _finish_task(
        state,
        dialogue.task,
        now_ns,
        "failed",
        f"gesturer {agent_id} lost during the dialogue ({state.phase.value}, round {dialogue.conversation.round})",
    )
    return new_state, intents + more


def _on_task_aborted(state: ObserverState, event: io.TaskAborted, now_ns: int) -> Outcome:
    """The node failed while carrying out the task: end the conversation (aborted, P-5.8), stop
    any drive, and end the task failed with the reason; the observer then serves the next. A
    request that failed while being taken gets its failed TaskResult too."""
    reason = event.reason
    task, conversation = state.task, state.conversation
    if task is None and event.request is not None and event.request.task_id not in state.recent_task_ids:
        task = TaskProgress(request=event.request, started_ns=now_ns)
    if task is None:
        return replace(state, conversation=None, phase=Phase.IDLE, deadline_ns=None, pending=None), [
            _log(ERROR, f"internal error while idle: {reason}")
        ]
    intents: list[io.Intent] = [io.CancelMotion()]
    if conversation is not None:
        intents.append(_end_conversation(state, conversation, now_ns, "aborted", reason))
    new_state, more = _finish_task(state, task, now_ns, "failed", f"internal error: {reason}")
    return new_state, intents + more
