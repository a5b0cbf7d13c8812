"""Dialogue helpers for the cases of an observer under test: the kit is the operator that
sends the task (P-9.1) and the gesturer that answers, drives and points (P-5.2 to P-5.5).

Every task a case starts is finished by the case's cleanup: the kit ends the open
conversation (ConversationEnd aborted, P-5.10) and waits for the task's result, so the next
case finds the observer idle whatever happened.
"""

from __future__ import annotations

import math

from conformance.common import expect, from_iut, of_kind
from conformance.kit import NS_PER_S, Participant
from protocol.messages import ConversationEnd, ReadyToPoint, ShowReply, TaskRequest, TaskResult

TASK_TO_SHOW_S = 60.0  # the kit's bound from TaskRequest to ShowRequest (not in the table)
PLEASE_POINT_S = 900.0  # step 3: ReadyToPoint -> PleasePoint
RESULT_S = 60.0  # step 6: the gesturer waits this long after PointingDone for ObservationResult
TASK_RESULT_S = 600.0  # the kit's bound for the rest of a task (a pick-up after anchoring)
CLEANUP_TASK_RESULT_S = 120.0
RESULT_SETTLE_S = 1.0
FAILURE_REASONS = ("no_gesture_seen", "ambiguous", "target_not_in_view", "timeout")
ATTEMPTS, ROUNDS = 3, 3


def fresh_symbol(ctx) -> str:
    """A symbol of the scenario the observer has not anchored in this run (a task for an
    anchored one needs no gesture); a case that anchors one records it."""
    deployment = ctx.deployment
    for symbol in deployment.scenario["gesturer"].get("known_symbols", []):
        if symbol not in deployment.anchored and symbol in deployment.gesturer.objects:
            return symbol
    ctx.fail("every symbol of the scenario is anchored already; restart the observer (the kit does it with --spawn)")
    raise AssertionError  # unreachable


def start_task(ctx, symbol: str) -> str:
    """TaskRequest(pick_up, symbol) from the kit's operator (P-9.1); its cleanup finishes it."""
    operator: Participant = ctx.deployment.operator
    task_id = ctx.cid().replace("conf-", "task-")
    operator.publish(
        ctx.kit.bus.keys.task(ctx.iut_id),
        TaskRequest(header=operator.header(), task_id=task_id, action="pick_up", symbol=symbol),
    )
    ctx.cleanup.append(lambda: finish_task(ctx, task_id))
    return task_id


def await_show(ctx, symbol: str):
    """The observer's ShowRequest for ``symbol`` (P-5.1); its cleanup ends the conversation."""
    peer = ctx.peer
    request = expect(
        ctx, peer, of_kind("ShowRequest", ctx.iut_id), "ShowRequest after the task (P-5.1)", TASK_TO_SHOW_S
    )
    cid = request.header.conversation_id
    ctx.check(bool(cid), "the ShowRequest has an empty conversation id (P-5.1)")
    ctx.check(request.symbol == symbol, f"ShowRequest names {request.symbol!r}, the task {symbol!r}")
    ctx.cleanup.append(lambda: end_conversation(ctx, cid, symbol))
    return request


def task_and_show(ctx):
    """A task for a fresh symbol and the observer's ShowRequest for it:
    (symbol, task_id, the ShowRequest, its conversation id)."""
    symbol = fresh_symbol(ctx)
    task_id = start_task(ctx, symbol)
    request = await_show(ctx, symbol)
    return symbol, task_id, request, request.header.conversation_id


def accept(ctx, request, drive: bool = True, round_: int = 1) -> None:
    """ShowReply(accepted), drive to a pose that singles the object out, ReadyToPoint (P-5.3)."""
    cid = request.header.conversation_id
    if drive:
        with ctx.kit.batch():
            ctx.peer.send(ctx.iut_id, ShowReply, cid, symbol=request.symbol, accepted=True)
            command_id = ctx.deployment.gesturer.start_drive(ctx, request.symbol)
        ctx.deployment.gesturer.await_drive(ctx, command_id)
    else:
        ctx.peer.send(ctx.iut_id, ShowReply, cid, symbol=request.symbol, accepted=True)
    ready(ctx, cid, request.symbol, round_)


def ready(ctx, cid: str, symbol: str, round_: int) -> None:
    ctx.peer.send(ctx.iut_id, ReadyToPoint, cid, symbol=symbol, arm="right", round=round_)


def open_dialogue(ctx, drive: bool = False):
    """A task for a fresh symbol, its ShowRequest accepted, ReadyToPoint(1) sent: (cid, symbol)."""
    symbol, _task_id, request, cid = task_and_show(ctx)
    accept(ctx, request, drive=drive)
    return cid, symbol


def await_please_point(ctx, cid: str, round_: int, attempt: int, statement: str = "P-5.4"):
    message = expect(
        ctx,
        ctx.peer,
        of_kind("PleasePoint", ctx.iut_id, cid),
        f"PleasePoint({round_}, {attempt}) ({statement})",
        PLEASE_POINT_S,
        wall_s=300.0,
    )
    ctx.check(
        (message.round, message.attempt) == (round_, attempt),
        f"PleasePoint({message.round}, {message.attempt}); expected ({round_}, {attempt}) ({statement})",
    )
    return message


def first_please_point(ctx, cid: str, symbol: str, round_: int = 1, statement: str = "P-5.4"):
    """PleasePoint(round, 1) after ReadyToPoint. A Replan(round + 1) instead (the observer
    could not reach its observation pose; the spec does not say what it does then) is
    INFORMATIONAL and answered with ReadyToPoint(round + 1). Its round is the message's."""
    kinds = ("PleasePoint", "Replan")
    while True:
        message = expect(
            ctx,
            ctx.peer,
            lambda e: from_iut(ctx)(e) and e.kind in kinds and e.conversation_id == cid,
            f"PleasePoint({round_}, 1) ({statement})",
            PLEASE_POINT_S,
            wall_s=300.0,
        )
        if message.kind == "Replan" and message.round == round_ + 1 <= ROUNDS:
            ctx.informational(f"Replan({message.round}) instead of PleasePoint({round_}, 1): {message.reason}")
            round_ += 1
            ready(ctx, cid, symbol, round_)
            continue
        ctx.check(
            message.kind == "PleasePoint" and (message.round, message.attempt) == (round_, 1),
            f"{message.kind}(round {message.round}, attempt {getattr(message, 'attempt', '-')}); "
            f"expected PleasePoint({round_}, 1) ({statement})",
        )
        return message


def await_result(ctx, cid: str, round_: int, attempt: int):
    """ObservationResult(round, attempt) after PointingDone (P-5.6), its failure_reason checked."""
    message = expect(
        ctx,
        ctx.peer,
        of_kind("ObservationResult", ctx.iut_id, cid),
        f"ObservationResult({round_}, {attempt}) (P-5.6)",
        RESULT_S,
        wall_s=300.0,
    )
    ctx.check(
        (message.round, message.attempt) == (round_, attempt),
        f"ObservationResult({message.round}, {message.attempt}); expected ({round_}, {attempt}) (P-5.6)",
    )
    if not message.success:
        ctx.check(
            message.failure_reason in FAILURE_REASONS,
            f"a failed ObservationResult with failure_reason {message.failure_reason!r} (P-5.6)",
        )
    return message


def task_results(ctx, task_id: str) -> list[TaskResult]:
    return [r for r in ctx.deployment.task_results if isinstance(r, TaskResult) and r.task_id == task_id]


def _wait_result(ctx, task_id: str, within_s: float, wall_s: float) -> TaskResult | None:
    """The first TaskResult of ``task_id``; then simulation time runs on to the next whole
    second at least RESULT_SETTLE_S after its stamp. A result is not a wake message (P-4.4)
    and may reach the kit a tick or two after the tick it was sent at, so the kit steps tick
    by tick while it waits (the world cannot run far ahead) and goes on from a tick that
    depends only on the result's stamp: the same tick on every run."""
    until_ns = ctx.kit.now_ns + int(within_s * NS_PER_S)
    if not ctx.kit.step_until(
        lambda: bool(task_results(ctx, task_id)), f"TaskResult of {task_id} (P-9.1)", wall_s, until_ns
    ):
        return None
    result = task_results(ctx, task_id)[0]
    go_on_ns = math.ceil((result.header.stamp_ns + RESULT_SETTLE_S * NS_PER_S) / NS_PER_S) * NS_PER_S
    if ctx.kit.now_ns < go_on_ns:
        ctx.kit.wait_for(lambda: False, "a whole second after the TaskResult", 60.0, go_on_ns)
    return result


def await_task_result(ctx, task_id: str, within_s: float = TASK_RESULT_S) -> TaskResult:
    """The one TaskResult of ``task_id`` (P-9.1)."""
    result = _wait_result(ctx, task_id, within_s, 600.0)
    if result is None:
        ctx.fail(f"no TaskResult of {task_id} within {within_s:g} s of simulation time (P-9.1)")
    assert result is not None  # ctx.fail raised
    ctx.check(result.header.sender == ctx.iut_id, f"TaskResult from {result.header.sender!r} (P-2.2)")
    return result


def conversation_over(ctx, cid: str) -> bool:
    """A ConversationEnd of ``cid`` came in this case (an IUT restarted by an earlier case may
    reuse its ids, and that instance's ends are not this conversation's)."""
    inbox = ctx.peer.since(ctx.marks.get(ctx.peer.agent_id, 0))
    return any(isinstance(e.message, ConversationEnd) and e.conversation_id == cid for e in inbox)


def end_conversation(ctx, cid: str, symbol: str) -> None:
    """Cleanup: ConversationEnd(aborted) from the kit unless the conversation is over."""
    gesturer = ctx.deployment.gesturer
    if gesturer.arm_raised and ctx.peer.present:
        gesturer.rest(ctx)
    if conversation_over(ctx, cid) or not ctx.peer.present:
        return
    ctx.peer.send(ctx.iut_id, ConversationEnd, cid, symbol=symbol, outcome="aborted", reason="conformance case over")


def finish_task(ctx, task_id: str) -> None:
    """Cleanup: wait for the task's result (the conversation's cleanup ran before this one)."""
    if task_results(ctx, task_id):
        return
    if _wait_result(ctx, task_id, CLEANUP_TASK_RESULT_S, 300.0) is None:
        ctx.kit.note(f"cleanup: no TaskResult of {task_id} within {CLEANUP_TASK_RESULT_S:g} s")


def sent_since(ctx, mark: int, kind: str | None = None) -> list:
    """What the observer sent the kit's gesturer since ``mark`` (of ``kind``)."""
    return [e for e in ctx.peer.since(mark) if from_iut(ctx)(e) and (kind is None or e.kind == kind)]
