"""Dialogue cases for an implementation of the observer (OA): the kit sends a task as the
operator and plays the gesturer, pointing with its arm in the world (or, where a case needs a
failed observation, holding it at rest), answering late, out of order or not at all.

Group numbers mean what they mean for the gesturer (conformance/registry.py). Perception is
not the protocol: a gesture the observer does not recognise is a failed attempt it must
handle by P-5.7 to P-5.9, so the happy path marks "never anchored" NON-STRICT, not FAILED.
"""

from __future__ import annotations

from collections.abc import Callable

from conformance.common import agent_info, expect, expect_error, from_iut, info, survives
from conformance.gesturer_cases import DEEP_NESTING, check_seqs, deep_nesting_keys
from conformance.observer_dialogue import (
    ATTEMPTS,
    PLEASE_POINT_S,
    ROUNDS,
    accept,
    await_please_point,
    await_result,
    await_show,
    await_task_result,
    end_conversation,
    first_please_point,
    fresh_symbol,
    open_dialogue,
    ready,
    sent_since,
    start_task,
    task_and_show,
    task_results,
)
from conformance.registry import case
from protocol import timing
from protocol.codec import encode
from protocol.messages import GestureStart, PleasePoint, PointingDone, ReadyToPoint, Replan, ShowReply, ShowRequest

ROLE = "observer"
STEP_S = 30.0  # the kit's bound for the observer's next message after an ObservationResult
LOST_TASK_RESULT_S = 30.0  # how soon a lost gesturer must end the task (P-3.2 says "promptly")
DEADLINE_SLACK_S = 10.0
LOSS_SETTLE_WALL_S = 5.0  # wall seconds the clock is held for the observer to notice a lost gesturer
SHOW_REPLY_S, READY_S = timing.SHOW_REPLY_S, timing.READY_TO_POINT_S
GESTURE_START_S, POINTING_DONE_S = timing.GESTURE_START_S, timing.POINTING_DONE_S


def _next_from_observer(ctx, cid: str, kinds: tuple[str, ...], what: str, within_s: float = STEP_S):
    def match(entry) -> bool:
        message = entry.message
        return (from_iut(ctx)(entry) and entry.kind in kinds and entry.conversation_id == cid) if message else False

    return expect(ctx, ctx.peer, match, what, within_s, wall_s=300.0)


STEP_KINDS = ("PleasePoint", "Replan", "ConversationEnd")


def play(ctx, cid: str, symbol: str, aim: Callable[[int, int], bool], stop_at: tuple[int, int] | None = None):
    """Follow the observer through rounds and attempts (P-5.4 to P-5.9), pointing at
    ``symbol`` when ``aim(round, attempt)`` and holding the arm at rest otherwise; stop when
    PleasePoint(``stop_at``) comes. Returns ("anchored" | "failed" | "stopped", the
    ObservationResults).

    A Replan (or, in the last round, ConversationEnd(failed)) instead of the first PleasePoint
    of a round is taken as the observer's own relocation failing: the spec does not say
    what an observer does then, so it is INFORMATIONAL."""
    gesturer = ctx.deployment.gesturer
    round_, attempt = 1, 1
    results = []
    expected = ("PleasePoint", 1, 1, "")
    step = _next_from_observer(ctx, cid, STEP_KINDS, "PleasePoint(1, 1) after ReadyToPoint (P-5.4)", PLEASE_POINT_S)
    while True:
        kind, _want_round, want_attempt, want_outcome = expected
        relocating = kind == "PleasePoint" and want_attempt == 1
        if relocating and step.kind == "Replan" and step.round == round_ + 1 <= ROUNDS:
            ctx.informational(f"Replan({step.round}) instead of PleasePoint({round_}, 1): {step.reason}")
            expected = ("Replan", round_ + 1, 0, "")
            kind = "Replan"
        elif relocating and step.kind == "ConversationEnd" and step.outcome == "failed" and round_ == ROUNDS:
            ctx.informational(f"ConversationEnd(failed) instead of PleasePoint({round_}, 1): {step.reason}")
            return "failed", results
        ctx.check(
            _matches(step, expected),
            f"the observer sent {_describe(step)}; expected {_describe_expected(expected)} "
            f"({_statement(expected, results)})",
        )
        if kind == "ConversationEnd":
            return ("anchored" if want_outcome == "anchored" else "failed"), results
        if kind == "Replan":
            round_, attempt = round_ + 1, 1
            ready(ctx, cid, symbol, round_)  # the kit replans to the pose it has
            expected = ("PleasePoint", round_, 1, "")
            step = _next_from_observer(
                ctx, cid, STEP_KINDS, f"PleasePoint({round_}, 1) after ReadyToPoint (P-5.8)", PLEASE_POINT_S
            )
            continue
        if stop_at == (round_, attempt):
            return "stopped", results
        gesturer.gesture(ctx, cid, symbol, round_, attempt, aim=aim(round_, attempt))
        result = await_result(ctx, cid, round_, attempt)
        results.append(result)
        if result.success:
            expected = ("ConversationEnd", round_, attempt, "anchored")
        elif attempt < ATTEMPTS:
            expected = ("PleasePoint", round_, attempt + 1, "")
            attempt += 1
        elif round_ < ROUNDS:
            expected = ("Replan", round_ + 1, attempt, "")
        else:
            expected = ("ConversationEnd", round_, attempt, "failed")
        step = _next_from_observer(
            ctx, cid, STEP_KINDS, f"{_describe_expected(expected)} ({_statement(expected, results)})"
        )


def _matches(step, expected) -> bool:
    kind, round_, attempt, outcome = expected
    if step.kind != kind:
        return False
    if kind == "PleasePoint":
        return (step.round, step.attempt) == (round_, attempt)
    if kind == "Replan":
        return step.round == round_
    return step.outcome == outcome


def _statement(expected, results) -> str:
    kind, _round, _attempt, _outcome = expected
    if kind == "ConversationEnd":
        return "P-5.9"
    if kind == "Replan":
        return "P-5.8"
    return "P-5.7" if results and not results[-1].success else "P-5.4"


def _describe_expected(expected) -> str:
    kind, round_, attempt, outcome = expected
    if kind == "PleasePoint":
        return f"PleasePoint(round={round_}, attempt={attempt})"
    if kind == "Replan":
        return f"Replan(round={round_})"
    return f"ConversationEnd(outcome={outcome})"


def _describe(message) -> str:
    fields = [f"{name}={getattr(message, name)}" for name in ("round", "attempt", "outcome") if hasattr(message, name)]
    return f"{message.kind}({', '.join(fields)})"


# -- 2: the dialogue ------------------------------------------------------------------------------


@case(
    ROLE,
    "2.1",
    "happy path: task, show, ready, point, anchored, one task result",
    ["P-5.1", "P-5.4", "P-5.6", "P-5.9", "P-9.1"],
)
def happy_path(ctx):
    symbol, task_id, request, cid = task_and_show(ctx)
    accept(ctx, request, drive=True)
    outcome, results = play(ctx, cid, symbol, aim=lambda _r, _a: True)
    if outcome == "anchored":
        ctx.deployment.anchored.add(symbol)
        if len(results) > 1:
            ctx.informational(f"anchored at attempt {len(results)} ({[r.failure_reason for r in results[:-1]]} before)")
    result = await_task_result(ctx, task_id)
    ctx.check(result.symbol == symbol, f"TaskResult names {result.symbol!r}, the task {symbol!r} (P-9.1)")
    ctx.check(result.used_gesture, "TaskResult says no gesture was used; the task went through the dialogue (P-9.1)")
    if outcome != "anchored":
        ctx.non_strict(
            f"the kit pointed exactly at {symbol!r} {len(results)} times; the observer never anchored it "
            f"({[r.failure_reason for r in results]})"
        )
    elif result.outcome != "succeeded":
        ctx.non_strict(f"anchored, but the task ended {result.outcome!r}: {result.reason}")
    if ctx.deployment.iut_minor >= 1:
        _counts(ctx, result, len(results), 1)
    ctx.kit.run_for(3.0)
    ctx.check(
        len(task_results(ctx, task_id)) == 1, f"{len(task_results(ctx, task_id))} TaskResults for one task (P-9.1)"
    )


def _refused(ctx, reason: str) -> None:
    symbol, task_id, _request, cid = task_and_show(ctx)
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, ShowReply, cid, symbol=symbol, accepted=False, reason=reason, detail="conformance kit")
    result = await_task_result(ctx, task_id, within_s=60.0)
    ctx.check(
        result.outcome == "failed",
        f"the task ended {result.outcome!r} after ShowReply refused {reason}; "
        f"expected 'failed' (observer state machine, P-9.1)",
    )
    ctx.kit.run_for(3.0)
    pointed = sent_since(ctx, mark, "PleasePoint")
    ctx.check(not pointed, f"PleasePoint after a refused ShowRequest ({reason})")


@case(ROLE, "2.2", "ShowReply refused unknown_symbol: the task fails, nothing more is asked", ["P-5.2", "P-9.1"])
def refused_unknown(ctx):
    _refused(ctx, "unknown_symbol")


@case(ROLE, "2.3", "ShowReply refused busy: the task fails, nothing more is asked", ["P-5.2", "P-9.1"])
def refused_busy(ctx):
    _refused(ctx, "busy")


@case(ROLE, "2.4", "a ShowRequest to an observer is refused unknown_symbol", ["P-5.18"], since="1.1")
def show_request_to_observer(ctx):
    cid = ctx.cid()
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, ShowRequest, cid, symbol=fresh_symbol(ctx))
    reply = expect(
        ctx, ctx.peer, lambda e: from_iut(ctx)(e) and e.kind == "ShowReply", "ShowReply (P-5.18)", 10.0, since=mark
    )
    ctx.check(
        not reply.accepted and reply.reason == "unknown_symbol",
        f"ShowReply accepted={reply.accepted} reason={reply.reason!r}; expected refused 'unknown_symbol' (P-5.18)",
    )
    ctx.check(reply.header.conversation_id == cid, "the ShowReply names another conversation (P-5.1)")


@case(ROLE, "2.5", "seq increases across every key and in query replies, never repeated", ["P-2.2"], since="1.1")
def seq_everywhere(ctx):
    deployment = ctx.deployment
    link_mark, lockstep_mark, results_mark = (
        ctx.peer.mark(),
        len(deployment.lockstep_seen),
        len(deployment.task_results),
    )
    symbol, task_id, _request, cid = task_and_show(ctx)
    infos = [agent_info(ctx, ctx.peer)]
    ctx.peer.send(ctx.iut_id, ShowReply, cid, symbol=symbol, accepted=False, reason="busy", detail="conformance kit")
    await_task_result(ctx, task_id, within_s=60.0)
    infos.append(agent_info(ctx, ctx.peer))
    check_seqs(
        ctx,
        {
            "link": [e.message for e in ctx.peer.since(link_mark) if from_iut(ctx)(e) and e.message is not None],
            "lockstep": deployment.lockstep_seen[lockstep_mark:],
            "task results": [r for r in deployment.task_results[results_mark:] if hasattr(r, "header")],
            "info replies": infos,
        },
    )


# -- 3: malformed input on the other keys -----------------------------------------------------------


@case(ROLE, "3.13", "malformed samples on the clock, positioning, state and task keys are survived", ["P-7.1"])
def other_keys(ctx):
    keys = ctx.kit.bus.keys
    garbage = (b"{garbage", "application/json;anchoring.Clock")
    with ctx.kit.batch():
        for key in (
            keys.clock(),
            keys.ips(ctx.iut_id),
            keys.state_motion(ctx.iut_id),
            keys.state_joints(ctx.iut_id),
            keys.task(ctx.iut_id),
        ):
            ctx.deployment.operator.publish_raw(key, *garbage)
    ctx.kit.run_for(3.0)
    survives(ctx, ctx.peer)
    _refused(ctx, "unknown_symbol")  # and a task still runs


@case(ROLE, "3.15", "deeply nested JSON (1000 levels) on every key it reads is survived", ["P-7.1"])
def deep_nesting(ctx):
    with ctx.kit.batch():
        for key in deep_nesting_keys(ctx):
            for payload in DEEP_NESTING:
                for encoding in ("application/json;anchoring.TaskRequest", None):
                    ctx.deployment.operator.publish_raw(key, payload, encoding, note=f"{len(payload)} bytes of nesting")
    info(ctx, DEEP_NESTING[1], "application/json;anchoring.InfoRequest", note="1000 levels of nesting")
    ctx.kit.run_for(3.0)
    survives(ctx, ctx.peer)
    _refused(ctx, "unknown_symbol")  # and a task still runs


# -- 5: duplicates and stale messages -------------------------------------------------------------


@case(ROLE, "5.1", "a duplicated ReadyToPoint (same seq) gives one PleasePoint", ["P-5.11"])
def duplicate_ready(ctx):
    symbol, _task_id, _request, cid = task_and_show(ctx)
    peer = ctx.peer
    mark = peer.mark()
    peer.send(ctx.iut_id, ShowReply, cid, symbol=symbol, accepted=True)
    message = ReadyToPoint(header=peer.header(cid), symbol=symbol, arm="right", round=1)
    payload, encoding = encode(message)
    key = ctx.kit.bus.keys.link(ctx.iut_id)
    with ctx.kit.batch():
        peer.publish_raw(key, payload, encoding)
        peer.publish_raw(key, payload, encoding, note="the same ReadyToPoint again (same seq)")
    first_please_point(ctx, cid, symbol)
    ctx.kit.run_for(5.0)
    asked = sent_since(ctx, mark, "PleasePoint")
    errors = sent_since(ctx, mark, "ProtocolError")
    ctx.check(len(asked) == 1, f"{len(asked)} PleasePoint for one ReadyToPoint sent twice (P-5.11)")
    ctx.check(not errors, f"the duplicate was answered with ProtocolError {[e.message.code for e in errors]} (P-5.11)")


@case(ROLE, "5.2", "a PointingDone of an older attempt is ignored, not an error", ["P-5.11"])
def stale_pointing_done(ctx):
    cid, symbol = open_dialogue(ctx)
    gesturer = ctx.deployment.gesturer
    r = first_please_point(ctx, cid, symbol).round
    gesturer.gesture(ctx, cid, symbol, r, 1, aim=False)
    first = await_result(ctx, cid, r, 1)
    ctx.check(not first.success, "the observer saw a gesture with the arm at rest")  # the case needs a failed attempt
    await_please_point(ctx, cid, r, 2, statement="P-5.7")
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, PointingDone, cid, symbol=symbol, round=r, attempt=1)
    ctx.kit.run_for(5.0)
    reaction = [e for e in sent_since(ctx, mark) if e.kind in ("ObservationResult", "ProtocolError", "PleasePoint")]
    ctx.check(not reaction, f"a stale PointingDone({r}, 1) was answered with {[e.kind for e in reaction]} (P-5.11)")
    gesturer.gesture(ctx, cid, symbol, r, 2, aim=False)
    await_result(ctx, cid, r, 2)  # the conversation goes on


@case(ROLE, "5.3", "a message of another conversation is ignored, not an error", ["P-5.11"])
def other_conversation(ctx):
    cid, symbol = open_dialogue(ctx)
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, GestureStart, f"{cid}-other", symbol=symbol, arm="right", round=1, attempt=1, hold_s=2.0)
    first_please_point(ctx, cid, symbol)
    ctx.kit.run_for(3.0)
    errors = sent_since(ctx, mark, "ProtocolError")
    ctx.check(not errors, "a message of another conversation was answered with ProtocolError (P-5.11)")
    stray = [e for e in sent_since(ctx, mark) if e.conversation_id == f"{cid}-other"]
    ctx.check(not stray, f"the observer answered in the other conversation: {[e.kind for e in stray]} (P-5.11)")


@case(ROLE, "5.4", "a ReadyToPoint repeated with a new seq gives one PleasePoint", ["P-5.11"], since="1.1")
def repeated_ready(ctx):
    symbol, _task_id, _request, cid = task_and_show(ctx)
    peer = ctx.peer
    mark = peer.mark()
    peer.send(ctx.iut_id, ShowReply, cid, symbol=symbol, accepted=True)
    with ctx.kit.batch():
        ready(ctx, cid, symbol, 1)
        ready(ctx, cid, symbol, 1)  # the same step again, a new seq
    first_please_point(ctx, cid, symbol)
    ctx.kit.run_for(5.0)
    asked = sent_since(ctx, mark, "PleasePoint")
    errors = sent_since(ctx, mark, "ProtocolError")
    ctx.check(len(asked) == 1, f"{len(asked)} PleasePoint for one ReadyToPoint repeated (P-5.11)")
    ctx.check(not errors, f"the repeat was answered with ProtocolError {[e.message.code for e in errors]} (P-5.11)")


# -- 6: out of order ------------------------------------------------------------------------------


@case(
    ROLE,
    "6.1",
    "PointingDone before any PleasePoint gets ProtocolError(out_of_order); the dialogue goes on",
    ["P-5.12"],
)
def pointing_done_early(ctx):
    cid, symbol = open_dialogue(ctx)
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, PointingDone, cid, symbol=symbol, round=1, attempt=1)
    expect_error(ctx, ctx.peer, mark, ("out_of_order",), "PointingDone before PleasePoint", statement="P-5.12")
    first_please_point(ctx, cid, symbol, statement="P-5.12")


@case(
    ROLE, "6.2", "a message only an observer sends, sent to the observer, gets ProtocolError(out_of_order)", ["P-5.12"]
)
def observer_message_to_observer(ctx):
    cid, symbol = open_dialogue(ctx)
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, PleasePoint, cid, round=1, attempt=1)
    expect_error(ctx, ctx.peer, mark, ("out_of_order",), "a PleasePoint sent to the observer", statement="P-5.12")
    first_please_point(ctx, cid, symbol, statement="P-5.12")


@case(ROLE, "6.3", "a Replan sent to the observer gets ProtocolError(out_of_order)", ["P-5.17", "P-5.12"], since="1.1")
def replan_to_observer(ctx):
    cid, symbol = open_dialogue(ctx)
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, Replan, cid, round=2, reason="conformance: a gesturer does not replan")
    expect_error(ctx, ctx.peer, mark, ("out_of_order",), "a Replan from the gesturer", statement="P-5.17")
    first_please_point(ctx, cid, symbol, statement="P-5.12")


# -- 7: timeouts ----------------------------------------------------------------------------------


def _late(ctx, what: str, waited_s: float, deadline_s: float, statement: str = "P-5.10") -> None:
    ctx.check(
        waited_s >= deadline_s - 1e-6,
        f"{what} {waited_s:.2f} s after the step, before its {deadline_s:g} s deadline ({statement})",
    )
    if waited_s > deadline_s + DEADLINE_SLACK_S:
        ctx.non_strict(
            f"{what} {waited_s:.1f} s after the step,"
            f" more than {DEADLINE_SLACK_S:g} s past its {deadline_s:g} s deadline"
        )


@case(ROLE, "7.1", "no ShowReply: ConversationEnd(aborted) after 10 s, the task fails", ["P-5.10", "P-9.1"])
def timeout_show_reply(ctx):
    _symbol, task_id, request, cid = task_and_show(ctx)
    end = _next_from_observer(
        ctx,
        cid,
        ("ConversationEnd",),
        "ConversationEnd after no ShowReply (P-5.10)",
        SHOW_REPLY_S + 2 * DEADLINE_SLACK_S,
    )
    _late(ctx, "ConversationEnd", (end.header.stamp_ns - request.header.stamp_ns) / 1e9, SHOW_REPLY_S)
    ctx.check(end.outcome == "aborted", f"outcome {end.outcome!r}, expected 'aborted' (P-5.10)")
    if not end.reason:
        ctx.non_strict("ConversationEnd(aborted) gives no reason naming the step (P-5.10)")
    result = await_task_result(ctx, task_id, within_s=60.0)
    ctx.check(result.outcome == "failed", f"the task ended {result.outcome!r}; expected 'failed'")


def _attempt_timed_out(ctx, cid: str, round_: int, since_ns: int, deadline_s: float, step: str) -> None:
    """P-5.10's exception: the attempt fails with `timeout` and the dialogue carries on (P-5.7)."""
    result = _next_from_observer(
        ctx,
        cid,
        ("ObservationResult", "ConversationEnd"),
        f"ObservationResult(timeout) after {step} (P-5.10)",
        deadline_s + 2 * DEADLINE_SLACK_S,
    )
    ctx.check(
        result.kind == "ObservationResult",
        f"the observer ended the conversation after {step}; P-5.10 makes it a failed attempt",
    )
    _late(ctx, "ObservationResult(timeout)", (result.header.stamp_ns - since_ns) / 1e9, deadline_s)
    ctx.check(
        not result.success and result.failure_reason == "timeout",
        f"ObservationResult success={result.success} failure_reason={result.failure_reason!r}; "
        f"expected a failure with 'timeout' (P-5.6, P-5.10)",
    )
    await_please_point(ctx, cid, round_, 2, statement="P-5.7")


@case(
    ROLE,
    "7.2",
    "no GestureStart after PleasePoint: the attempt fails with timeout after 30 s",
    ["P-5.10", "P-5.6", "P-5.7"],
)
def timeout_gesture_start(ctx):
    cid, symbol = open_dialogue(ctx)
    asked = first_please_point(ctx, cid, symbol)
    _attempt_timed_out(ctx, cid, asked.round, asked.header.stamp_ns, GESTURE_START_S, "PleasePoint")


@case(
    ROLE,
    "7.3",
    "GestureStart but no PointingDone: the attempt fails with timeout after 60 s",
    ["P-5.10", "P-5.6", "P-5.7"],
)
def timeout_pointing_done(ctx):
    cid, symbol = open_dialogue(ctx)
    r = first_please_point(ctx, cid, symbol).round
    start, _ = ctx.deployment.gesturer.gesture(ctx, cid, symbol, r, 1, aim=False, send_done=False)
    _attempt_timed_out(ctx, cid, r, start.header.stamp_ns, POINTING_DONE_S, "GestureStart")


@case(ROLE, "7.4", "no ReadyToPoint after ShowReply: ConversationEnd(aborted) after 900 s", ["P-5.10"])
def timeout_ready(ctx):
    symbol, task_id, _request, cid = task_and_show(ctx)
    reply = ctx.peer.send(ctx.iut_id, ShowReply, cid, symbol=symbol, accepted=True)
    end = _next_from_observer(
        ctx,
        cid,
        ("ConversationEnd", "PleasePoint"),
        "ConversationEnd after no ReadyToPoint (P-5.10)",
        READY_S + 2 * DEADLINE_SLACK_S,
    )
    ctx.check(end.kind == "ConversationEnd", "PleasePoint without a ReadyToPoint (P-5.4)")
    _late(ctx, "ConversationEnd", (end.header.stamp_ns - reply.header.stamp_ns) / 1e9, READY_S)
    ctx.check(end.outcome == "aborted", f"outcome {end.outcome!r}, expected 'aborted' (P-5.10)")
    await_task_result(ctx, task_id, within_s=60.0)


# -- 8: peer loss ---------------------------------------------------------------------------------


def _lost(ctx, task_id: str) -> None:
    """The gesturer vanishes: the task fails and nothing is sent to it (P-5.13)."""
    peer = ctx.peer
    gesturer = ctx.deployment.gesturer
    mark = peer.mark()
    peer.vanish()

    def back() -> None:
        if not peer.present:
            peer.reappear()
            # The token travels before everything the kit sends later on its session; a second of
            # ticks lets the observer take it in before the next case's task (P-3.1).
            ctx.kit.run_for(1.0)
        gesturer.rest(ctx)

    ctx.cleanup.insert(0, back)  # runs last, after the task's result
    # The loss is noticed on wall-clock time (liveliness); with the clock held meanwhile, the
    # reaction is stamped at the tick of the loss on every run. An observer that reacts only
    # on a tick gets the ticks below.
    ctx.kit.settle(lambda: bool(task_results(ctx, task_id)), LOSS_SETTLE_WALL_S)
    result = await_task_result(ctx, task_id, within_s=LOST_TASK_RESULT_S)
    ctx.check(result.outcome == "failed", f"the task ended {result.outcome!r} after the gesturer was lost (P-5.13)")
    ctx.kit.run_for(3.0)
    sent = sent_since(ctx, mark)
    ctx.check(not sent, f"sent {[e.kind for e in sent]} to the lost gesturer (P-5.13)")


@case(ROLE, "8.1", "gesturer lost after ReadyToPoint: the task fails, nothing is sent to it", ["P-3.2", "P-5.13"])
def lost_when_ready(ctx):
    _symbol, task_id, request, _cid = task_and_show(ctx)
    accept(ctx, request, drive=False)
    _lost(ctx, task_id)


@case(ROLE, "8.2", "gesturer lost during the gesture: the task fails, nothing is sent to it", ["P-3.2", "P-5.13"])
def lost_mid_gesture(ctx):
    symbol, task_id, request, cid = task_and_show(ctx)
    accept(ctx, request, drive=False)
    r = first_please_point(ctx, cid, symbol).round
    gesturer = ctx.deployment.gesturer
    with ctx.kit.batch():
        ctx.peer.send(ctx.iut_id, GestureStart, cid, symbol=symbol, arm="right", round=r, attempt=1, hold_s=2.0)
        command_id = gesturer.command_arm(ctx, gesturer.aim_joints(symbol))
    gesturer.arm_raised = True
    gesturer.await_arm(ctx, command_id, f"the kit's arm at {symbol}")
    _lost(ctx, task_id)


# -- 9: limits --------------------------------------------------------------------------------------


@case(
    ROLE,
    "9.1",
    "three failed attempts: PleasePoint twice more, then Replan(2) and attempt 1 again",
    ["P-5.6", "P-5.7", "P-5.8"],
)
def attempt_limit(ctx):
    cid, symbol = open_dialogue(ctx)
    outcome, results = play(ctx, cid, symbol, aim=lambda _r, _a: False, stop_at=(2, 1))
    ctx.check(outcome == "stopped", f"the dialogue ended {outcome} before round 2")
    if len(results) < ATTEMPTS:
        ctx.informational(f"round 1 ended after {len(results)} observations (the observer's relocation failed)")


@case(
    ROLE,
    "9.2",
    "three rounds of three failed attempts: ConversationEnd(failed), the task fails",
    ["P-5.8", "P-5.9", "P-9.1"],
)
def round_limit(ctx):
    symbol, task_id, request, cid = task_and_show(ctx)
    accept(ctx, request, drive=False)
    outcome, results = play(ctx, cid, symbol, aim=lambda _r, _a: False)
    ctx.check(
        outcome == "failed" and len(results) == ATTEMPTS * ROUNDS,
        f"ended {outcome} after {len(results)} observations; expected failed after {ATTEMPTS * ROUNDS}",
    )
    result = await_task_result(ctx, task_id, within_s=60.0)
    ctx.check(result.outcome == "failed", f"the task ended {result.outcome!r}; expected 'failed' (P-5.9)")
    if ctx.deployment.iut_minor >= 1:
        asked = sent_since(ctx, 0, "PleasePoint")
        _counts(ctx, result, len([e for e in asked if e.conversation_id == cid]), ROUNDS)


def _counts(ctx, result, please_points: int, rounds: int) -> None:
    """P-9.3: a task's TaskResult counts the PleasePoints and rounds of its conversations."""
    ctx.check(
        (result.attempts, result.rounds) == (please_points, rounds),
        f"TaskResult attempts {result.attempts}, rounds {result.rounds}; the task's conversation had "
        f"{please_points} PleasePoint and {rounds} round(s) (P-9.3)",
    )


# -- 10: concurrency --------------------------------------------------------------------------------


@case(
    ROLE,
    "10.1",
    "a second task while one runs: exactly one TaskResult each; one conversation at a time",
    ["P-9.1", "P-5.14"],
)
def two_tasks(ctx):
    symbol = fresh_symbol(ctx)
    first = start_task(ctx, symbol)
    second = start_task(ctx, symbol)
    mark = ctx.peer.mark()
    request = await_show(ctx, symbol)
    ctx.kit.run_for(5.0)
    shows = sent_since(ctx, mark, "ShowRequest")
    if len(shows) > 1:
        ctx.non_strict(f"{len(shows)} conversations with one gesturer at once (P-5.14 SHOULD: at most one)")
    end_conversation(ctx, request.header.conversation_id, symbol)
    for task_id in (first, second):
        await_task_result(ctx, task_id, within_s=60.0)
    ctx.kit.run_for(3.0)
    counts = {task_id: len(task_results(ctx, task_id)) for task_id in (first, second)}
    ctx.check(all(n == 1 for n in counts.values()), f"TaskResults per task {counts}; exactly one each (P-9.1)")
