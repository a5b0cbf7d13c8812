"""Cases for an implementation of the gesturer (GA). The kit plays the observer (and a second
observer), both lockstep participants; the real world simulator moves the GA.

Every conversation a case opens is ended by the case's cleanup (ConversationEnd from the
kit), so the next case finds the GA idle whatever happened.
"""

from __future__ import annotations

import json
import signal
import subprocess

from conformance.common import (
    SILENCE_S,
    agent_info,
    document,
    expect,
    expect_error,
    from_iut,
    info,
    info_request,
    maybe,
    ns,
    of_kind,
    send_document,
    silence,
    survives,
)
from conformance.kit import Participant
from conformance.registry import case
from protocol import timing
from protocol.codec import encode
from protocol.messages import (
    AgentInfo,
    Clock,
    ConversationEnd,
    Header,
    InfoRequest,
    ObservationResult,
    PleasePoint,
    ProtocolError,
    Replan,
    ShowRequest,
    TaskRequest,
    TaskResult,
)
from protocol.version import PROTOCOL_MINOR

ROLE = "gesturer"
LARGE_SETTLE_WALL_S = 60.0  # wall seconds the clock is held for the answer to a 16 MiB payload
SYMBOL = "car"  # in the demo scenario's known symbols
UNKNOWN = "unicorn"
SHOW_REPLY_S, READY_S = timing.SHOW_REPLY_S, timing.READY_TO_POINT_S
GESTURE_START_S, POINTING_DONE_S = timing.GESTURE_START_S, timing.POINTING_DONE_S
OBSERVATION_RESULT_S = timing.OBSERVATION_RESULT_S  # what the GA waits after PointingDone (table, step 6)
NEXT_STEP_S = timing.NEXT_STEP_S  # what the GA waits after an ObservationResult (table, step 7)
ATTEMPTS, ROUNDS = timing.ATTEMPTS_PER_ROUND, timing.ROUNDS
DEADLINE_SLACK_S = 10.0
TASK_RESULT_S = 10.0  # the kit's bound for a gesturer's rejection of a task (P-9.4 says at once)


# -- dialogue helpers --------------------------------------------------------------------------


def show(ctx, peer: Participant | None = None, symbol: str = SYMBOL, accepted: bool | None = True):
    """ShowRequest; the ShowReply within 10 s (P-5.2). Registers the cleanup that ends it."""
    peer = peer or ctx.peer
    cid = ctx.cid()
    peer.send(ctx.iut_id, ShowRequest, cid, symbol=symbol)
    ctx.cleanup.append(lambda: end(ctx, cid, peer=peer, symbol=symbol, quiet=True))
    reply = expect(ctx, peer, of_kind("ShowReply", ctx.iut_id, cid), f"ShowReply to {cid} (P-5.2)", SHOW_REPLY_S)
    ctx.check(reply.symbol == symbol, f"ShowReply names {reply.symbol!r}, the request {symbol!r}")
    if accepted is not None:
        ctx.check(
            reply.accepted == accepted,
            f"ShowReply accepted={reply.accepted} ({reply.reason}: {reply.detail}); expected accepted={accepted}",
        )
    return cid, reply


def ready(ctx, cid: str, round_: int = 1, peer: Participant | None = None):
    peer = peer or ctx.peer
    message = expect(
        ctx,
        peer,
        of_kind("ReadyToPoint", ctx.iut_id, cid, lambda m: m.round == round_),
        f"ReadyToPoint(round {round_}) (P-5.3, P-5.8)",
        READY_S,
    )
    ctx.check(message.symbol == SYMBOL, f"ReadyToPoint names {message.symbol!r}")
    return message


def open_ready(ctx):
    cid, _reply = show(ctx)
    return cid, ready(ctx, cid)


def point(ctx, cid: str, round_: int, attempt: int, success: bool | None = None):
    """PleasePoint -> GestureStart -> PointingDone (P-5.5); then ObservationResult if asked."""
    peer = ctx.peer
    peer.send(ctx.iut_id, PleasePoint, cid, round=round_, attempt=attempt)
    at = lambda m: (m.round, m.attempt) == (round_, attempt)
    start = expect(
        ctx,
        peer,
        of_kind("GestureStart", ctx.iut_id, cid, at),
        f"GestureStart({round_}, {attempt}) (P-5.5)",
        GESTURE_START_S,
    )
    done = expect(
        ctx,
        peer,
        of_kind("PointingDone", ctx.iut_id, cid, at),
        f"PointingDone({round_}, {attempt}) (P-5.5)",
        POINTING_DONE_S,
    )
    ctx.check(done.symbol == SYMBOL, f"PointingDone names {done.symbol!r}, not {SYMBOL!r} (P-5.5)")
    held_ns = done.header.stamp_ns - start.header.stamp_ns
    ctx.check(
        held_ns >= ns(start.hold_s),
        f"PointingDone {held_ns / 1e9:.2f} s after GestureStart, before its hold_s {start.hold_s:g} s (P-5.5)",
    )
    if success is not None:
        fields = {"success": success} if success else {"success": False, "failure_reason": "no_gesture_seen"}
        peer.send(ctx.iut_id, ObservationResult, cid, round=round_, attempt=attempt, **fields)
    return start, done


def end(
    ctx, cid: str, peer: Participant | None = None, outcome: str = "aborted", symbol: str = SYMBOL, quiet: bool = False
) -> None:
    peer = peer or ctx.peer
    if quiet and (
        not peer.present or any(isinstance(e.message, ConversationEnd) and e.conversation_id == cid for e in peer.inbox)
    ):
        return  # already over (or the peer is gone)
    peer.send(ctx.iut_id, ConversationEnd, cid, symbol=symbol, outcome=outcome, reason="conformance case over")
    ctx.kit.run_for(0.5)


def busy_probe(ctx, peer: Participant) -> bool:
    """True when a ShowRequest from ``peer`` is accepted now (the GA is idle); ends it again."""
    cid = ctx.cid()
    peer.send(ctx.iut_id, ShowRequest, cid, symbol=SYMBOL)
    ctx.cleanup.append(lambda: end(ctx, cid, peer=peer, quiet=True))
    reply = expect(ctx, peer, of_kind("ShowReply", ctx.iut_id, cid), "ShowReply to the probe (P-5.2)", SHOW_REPLY_S)
    if reply.accepted:
        end(ctx, cid, peer=peer)
    return reply.accepted


def no_error_or_answer(ctx, peer: Participant, since: int, what: str, statement: str = "P-5.11") -> None:
    extra = silence(ctx, peer, since, from_iut(ctx))
    if extra:
        ctx.fail(f"{what} was answered with {', '.join(e.kind for e in extra)}; it must be ignored ({statement})")


# -- 1: presence and introspection ----------------------------------------------------------------


@case(ROLE, "1.1", "info queryable answers an empty request with AgentInfo", ["P-3.3", "P-8.2"])
def info_empty(ctx):
    replies = info(ctx, None, None)
    infos = [r.message for r in replies if isinstance(r.message, AgentInfo)]
    ctx.check(
        len(replies) == 1 and len(infos) == 1, f"{len(replies)} replies, {len(infos)} AgentInfo; expected one AgentInfo"
    )
    check_info(ctx, infos[0])


@case(ROLE, "1.2", "info queryable answers an InfoRequest with AgentInfo", ["P-3.3"])
def info_request_case(ctx):
    check_info(ctx, agent_info(ctx, ctx.peer))


def check_info(ctx, message: AgentInfo) -> None:
    ctx.check(message.role == "gesturer", f"role {message.role!r}, expected 'gesturer'")
    ctx.check(message.agent_id == ctx.iut_id, f"agent_id {message.agent_id!r}, expected {ctx.iut_id!r}")
    ctx.check(message.protocol_version == 1, f"protocol_version {message.protocol_version}, expected 1")
    ctx.check(1 in message.supported_versions, f"supported_versions {message.supported_versions} lacks 1 (P-8.2)")
    ctx.check(message.header.sender == ctx.iut_id, f"header.sender {message.header.sender!r} (P-2.2)")
    if SYMBOL not in message.symbols:
        ctx.informational(f"symbols {message.symbols} do not include {SYMBOL!r}, which the dialogue cases ask for")


@case(ROLE, "1.3", "info queryable answers a malformed request with ProtocolError", ["P-3.3", "P-7.2"])
def info_malformed(ctx):
    for payload, encoding, what, code in (
        (b"{not json", "application/json;anchoring.InfoRequest", "not JSON", "not_json"),
        (
            json.dumps(document(ctx.peer, "InfoRequest", colour="red")).encode(),
            "application/json;anchoring.InfoRequest",
            "an extra field",
            "invalid",
        ),
        (b"[1, 2]", "application/json;anchoring.InfoRequest", "JSON that is not an object", "invalid"),
    ):
        replies = info(ctx, payload, encoding, note=what)
        ctx.check(
            len(replies) == 1 and isinstance(replies[0].message, ProtocolError),
            f"{what}: replies {[type(r.message).__name__ for r in replies]}; expected one ProtocolError (P-3.3)",
        )
        if replies[0].message.code != code:
            ctx.non_strict(f"{what}: ProtocolError code {replies[0].message.code!r}, expected {code!r} (P-2.3, P-7.2)")


@case(ROLE, "1.4", "liveliness token is declared while it runs", ["P-3.1"])
def presence(ctx):
    ctx.check(ctx.deployment.present(), f"no liveliness token on {ctx.kit.bus.keys.presence(ctx.iut_id)}")


@case(
    ROLE,
    "1.5",
    "the minor version is announced to a 1.1 InfoRequest and left out for a 1.0 requester",
    ["P-8.4", "P-2.7"],
    since="1.1",
)
def minor_version(ctx):
    request = InfoRequest(header=ctx.peer.header(), protocol_minor=PROTOCOL_MINOR)
    replies = info(ctx, *encode(request), note="InfoRequest(protocol_minor=1)")
    infos = [r.message for r in replies if isinstance(r.message, AgentInfo)]
    ctx.check(len(infos) == 1, f"a 1.1 InfoRequest got {[type(r.message).__name__ for r in replies]} (P-8.4)")
    ctx.check(
        (infos[0].protocol_minor or 0) >= 1, f"protocol_minor {infos[0].protocol_minor}, expected 1 or more (P-8.4)"
    )
    for payload, encoding, what in ((None, None, "an empty request"), (*info_request(ctx, ctx.peer), "a 1.0 request")):
        replies = info(ctx, payload, encoding, note=what)
        raw = replies[0].payload if replies else b""
        ctx.check(
            bool(replies) and b'"protocol_minor"' not in raw,
            f"the AgentInfo for {what} carries protocol_minor: a 1.0 requester rejects it (P-8.4, P-2.7)",
        )


# -- 2: the dialogue ------------------------------------------------------------------------------


@case(
    ROLE,
    "2.1",
    "happy path: show, ready, point, anchored, idle again",
    ["P-5.1", "P-5.2", "P-5.3", "P-5.5", "P-5.9", "P-2.2"],
)
def happy_path(ctx):
    cid, _ = show(ctx)
    rtp = ready(ctx, cid)
    start, _done = point(ctx, cid, 1, 1, success=True)
    ctx.check(start.arm == rtp.arm, f"GestureStart arm {start.arm!r}, ReadyToPoint said {rtp.arm!r}")
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, ConversationEnd, cid, symbol=SYMBOL, outcome="anchored")
    extra = silence(ctx, ctx.peer, mark, from_iut(ctx))
    ctx.check(not extra, f"ConversationEnd(anchored) was answered with {[e.kind for e in extra]}")
    ctx.check(
        busy_probe(ctx, ctx.peer2),
        "after ConversationEnd the gesturer is still busy (state machine: ready --ConversationEnd--> idle)",
    )


@case(ROLE, "2.2", "ShowRequest for an unknown symbol is refused unknown_symbol", ["P-5.2"])
def unknown_symbol(ctx):
    _cid, reply = show(ctx, symbol=UNKNOWN, accepted=False)
    ctx.check(reply.reason == "unknown_symbol", f"refused with {reply.reason!r}, expected 'unknown_symbol'")


@case(ROLE, "2.3", "ShowRequest with an empty conversation id gets ProtocolError(invalid)", ["P-5.1"])
def empty_conversation(ctx):
    mark = ctx.peer.mark()
    ctx.peer.send(ctx.iut_id, ShowRequest, "", symbol=SYMBOL)
    error = expect_error(ctx, ctx.peer, mark, ("invalid",), "a ShowRequest without conversation id", statement="P-5.1")
    del error
    replies = [e for e in ctx.peer.since(mark) if e.kind == "ShowReply"]
    ctx.check(not replies, "a ShowRequest without conversation id was answered with a ShowReply (P-5.1)")


@case(ROLE, "2.4", "a repeated ShowRequest (new seq) of the open conversation gets the same ShowReply", ["P-5.2"])
def repeated_show(ctx):
    cid, first = show(ctx)
    ctx.peer.send(ctx.iut_id, ShowRequest, cid, symbol=SYMBOL)
    again = expect(ctx, ctx.peer, of_kind("ShowReply", ctx.iut_id, cid), "a second ShowReply (P-5.2)", SHOW_REPLY_S)
    ctx.check(again.accepted == first.accepted, f"second ShowReply accepted={again.accepted}, first {first.accepted}")


@case(ROLE, "2.5", "a known symbol not on the floor ends in not_found", ["P-5.2", "P-5.3"])
def not_found(ctx):
    absent = ctx.deployment.absent_symbol
    if absent is None:
        ctx.informational("the scenario has no known symbol the kit could take off the floor")
        return
    ctx.cleanup.append(lambda: _find_again(ctx))  # it may have turned to search: face the dialogue's object again
    _cid, reply = show(ctx, symbol=absent, accepted=None)
    if not reply.accepted:
        ctx.check(
            reply.reason == "not_found", f"refused {absent!r} with {reply.reason!r}; expected 'not_found' (P-5.2)"
        )
        return
    ended = maybe(
        ctx,
        ctx.peer,
        lambda e: from_iut(ctx)(e) and e.kind in ("ConversationEnd", "ReadyToPoint"),
        f"ConversationEnd(failed) or ReadyToPoint after accepting {absent!r}",
        READY_S,
        wall_s=300.0,
    )
    ctx.check(ended is not None, f"accepted {absent!r}, then neither ReadyToPoint nor ConversationEnd (P-5.3)")
    assert ended is not None  # ctx.check raised
    if ended.kind == "ReadyToPoint":
        ctx.informational(
            f"accepted and got ready to point at {absent!r}, which is not on the floor: a gesturer that does not "
            "look cannot tell (the kit cannot judge perception)"
        )
        return
    ctx.check(ended.outcome == "failed", f"ConversationEnd({ended.outcome}); expected 'failed' (P-5.3)")
    if not ended.reason.startswith("not_found"):
        ctx.non_strict(f"ConversationEnd(failed) with reason {ended.reason!r}; P-5.3 says it starts with 'not_found'")


def _find_again(ctx, tries: int = 5) -> None:
    """Ask for SYMBOL until the gesturer accepts (each request lets it search again), then end:
    a gesturer that searched for an absent object may face away from everything."""
    for _ in range(tries):
        cid = ctx.cid()
        ctx.peer.send(ctx.iut_id, ShowRequest, cid, symbol=SYMBOL)
        reply = maybe(ctx, ctx.peer, of_kind("ShowReply", ctx.iut_id, cid), "ShowReply", SHOW_REPLY_S)
        if reply is not None and reply.accepted:
            end(ctx, cid)
            return
    ctx.kit.note(f"cleanup: the gesturer did not find {SYMBOL!r} again in {tries} requests")


@case(
    ROLE,
    "2.6",
    "the arm is at rest at GestureStart and still held at PointingDone",
    ["P-5.5", "P-6.3"],
    since="1.1",
)
def arm_timing(ctx):
    cid, _ = open_ready(ctx)
    states = ctx.deployment.iut_joints
    mark = len(states)
    start, done = point(ctx, cid, 1, 1)
    ctx.kit.run_for(3.0)  # the retract begins after PointingDone
    seen = states[mark:]
    commands = list(dict.fromkeys(s.command_id for s in seen if s.command_id is not None))
    if not commands:
        ctx.informational("the gesturer moved no arm (no JointState on its state key)")
        return
    first = [s for s in seen if s.command_id == commands[0]]
    accepted = first[0]
    ctx.check(
        accepted.header.stamp_ns >= start.header.stamp_ns,
        f"the pointing move was accepted at {accepted.header.stamp_ns / 1e9:.2f} s, before GestureStart at "
        f"{start.header.stamp_ns / 1e9:.2f} s: the arm was not at rest then (P-5.5)",
    )
    rest = ctx.deployment.iut_rest_joints()
    if rest:
        at_start = dict(zip(accepted.joint_names, accepted.positions_rad))
        off = {n: round(at_start[n] - v, 4) for n, v in rest.items() if n in at_start and abs(at_start[n] - v) > 1e-3}
        ctx.check(not off, f"at GestureStart the joints were off their rest positions by {off} rad (P-5.5)")
    finished = [s for s in first if s.status == "done"]
    ctx.check(
        bool(finished) and finished[0].header.stamp_ns <= done.header.stamp_ns,
        "the pointing move had not finished when PointingDone came: the arm was not held at the target (P-5.5)",
    )
    later = [s for s in seen if s.command_id in commands[1:]]
    ctx.check(
        all(s.header.stamp_ns >= done.header.stamp_ns for s in later),
        "a second move of the arm began before PointingDone: the arm was not held then (P-5.5)",
    )


@case(
    ROLE,
    "2.7",
    "seq increases across every key and in query replies, never repeated",
    ["P-2.2"],
    since="1.1",
)
def seq_everywhere(ctx):
    deployment = ctx.deployment
    peer = ctx.peer
    link_mark, lockstep_mark = peer.mark(), len(deployment.lockstep_seen)
    cid, _ = show(ctx)
    infos = [agent_info(ctx, peer)]
    ready(ctx, cid)
    point(ctx, cid, 1, 1, success=True)
    infos.append(agent_info(ctx, peer))
    check_seqs(
        ctx,
        {
            "link": [e.message for e in peer.since(link_mark) if from_iut(ctx)(e) and e.message is not None],
            "lockstep": deployment.lockstep_seen[lockstep_mark:],
            "info replies": infos,
        },
    )


def check_seqs(ctx, streams: dict) -> None:
    """P-2.2: within each stream (arrival order) seq increases; over all of them no seq repeats."""
    seen: dict[int, str] = {}
    for name, messages in streams.items():
        seqs = [m.header.seq for m in messages if m.header.sender == ctx.iut_id]
        ctx.check(all(a < b for a, b in zip(seqs, seqs[1:])), f"seq not increasing on {name}: {seqs[:20]} (P-2.2)")
        for seq in seqs:
            ctx.check(seq not in seen, f"seq {seq} used twice, on {seen.get(seq)} and {name} (P-2.2)")
            seen[seq] = name
    ctx.check(len(seen) >= 3, f"only {len(seen)} messages of the implementation seen")


@case(
    ROLE,
    "2.8",
    "ObservationResult and the next PleasePoint in one tick, during the retract: the next gesture follows",
    ["P-5.16", "P-5.5"],
    since="1.1",
)
def result_and_next_at_once(ctx):
    cid, _ = open_ready(ctx)
    point(ctx, cid, 1, 1)
    peer = ctx.peer
    mark = peer.mark()
    with ctx.kit.batch():  # at PointingDone's tick: the gesturer has just begun to retract
        peer.send(ctx.iut_id, ObservationResult, cid, round=1, attempt=1, success=False, failure_reason="ambiguous")
        asked = peer.send(ctx.iut_id, PleasePoint, cid, round=1, attempt=2)
    start = expect(
        ctx,
        peer,
        of_kind("GestureStart", ctx.iut_id, cid, lambda m: (m.round, m.attempt) == (1, 2)),
        "GestureStart(1, 2) (P-5.16)",
        GESTURE_START_S,
        since=mark,
    )
    waited_s = (start.header.stamp_ns - asked.header.stamp_ns) / 1e9
    ctx.check(waited_s <= GESTURE_START_S, f"GestureStart {waited_s:.1f} s after PleasePoint (P-5.5: 30 s)")
    errors = [e for e in peer.since(mark) if e.kind == "ProtocolError" and from_iut(ctx)(e)]
    ctx.check(not errors, f"answered with ProtocolError {[e.message.detail for e in errors]} (P-5.16)")
    expect(ctx, peer, of_kind("PointingDone", ctx.iut_id, cid), "PointingDone(1, 2)", POINTING_DONE_S, since=mark)


@case(ROLE, "2.9", "a TaskRequest to a gesturer is rejected with a TaskResult", ["P-9.4", "P-4.4"], since="1.1")
def task_rejected(ctx):
    results = ctx.deployment.task_results
    mark = len(results)
    task_id = ctx.cid().replace("conf-", "task-")
    ctx.peer.publish(
        ctx.kit.bus.keys.task(ctx.iut_id),
        TaskRequest(header=ctx.peer.header(), task_id=task_id, action="pick_up", symbol=SYMBOL),
    )
    mine = lambda: [r for r in results[mark:] if isinstance(r, TaskResult) and r.task_id == task_id]
    ctx.kit.step_until(
        lambda: bool(mine()), f"TaskResult of {task_id} (P-9.4)", 60.0, ctx.kit.now_ns + ns(TASK_RESULT_S)
    )
    ctx.check(bool(mine()), f"no TaskResult on {ctx.kit.bus.keys.task_result(ctx.iut_id)} within {TASK_RESULT_S:g} s")
    result = mine()[0]
    ctx.check(result.outcome == "rejected", f"TaskResult outcome {result.outcome!r}; expected 'rejected' (P-9.4)")
    _cid, _reply = show(ctx, symbol=UNKNOWN, accepted=False)  # and the dialogue is not disturbed


# -- 3: malformed input -------------------------------------------------------------------------


def _malformed(ctx, doc, encoding, codes, what, field_hint=None, settle_wall_s=0.0):
    """Send a broken message; expect a ProtocolError, no ShowReply, and a live GA.
    ``settle_wall_s``: first hold the clock up to that long (wall) for the answer. A payload
    Zenoh sends in fragments may arrive after smaller messages published after it, so the
    world may count its wake late; the answer belongs to this tick anyway (P-4.6)."""
    peer = ctx.peer
    mark = peer.mark()
    send_document(ctx, peer, ctx.iut_id, doc, encoding, note=what if isinstance(doc, bytes) and len(doc) > 2000 else "")
    if settle_wall_s:
        ctx.kit.settle(lambda: peer.find(of_kind("ProtocolError", ctx.iut_id), mark) is not None, settle_wall_s)
    expect_error(ctx, peer, mark, codes, what, field_hint)
    answered = [e for e in peer.since(mark) if e.kind == "ShowReply"]
    ctx.check(not answered, f"{what} was acted on: ShowReply {[e.raw[:200] for e in answered]}")
    survives(ctx, peer)


def _show_doc(ctx, **changes):
    doc = document(ctx.peer, "ShowRequest", ctx.cid(), symbol=UNKNOWN)
    doc.update(changes)
    return doc


@case(ROLE, "3.1", "link: a payload that is not JSON is survived", ["P-7.1"])
def not_json(ctx):
    mark = ctx.peer.mark()
    send_document(ctx, ctx.peer, ctx.iut_id, b"\xff{this is not json", "application/json;anchoring.ShowRequest")
    silence(ctx, ctx.peer, mark)  # no sender can be read, so no answer is owed
    survives(ctx, ctx.peer)


@case(ROLE, "3.2", "link: JSON that is not an object is survived", ["P-7.1", "P-1.1"])
def not_object(ctx):
    mark = ctx.peer.mark()
    send_document(ctx, ctx.peer, ctx.iut_id, b"[1, 2, 3]", "application/json;anchoring.ShowRequest")
    silence(ctx, ctx.peer, mark)
    survives(ctx, ctx.peer)


@case(ROLE, "3.3", "link: an unknown schema gets ProtocolError(unknown_schema)", ["P-7.1", "P-7.2"])
def unknown_schema(ctx):
    doc = document(ctx.peer, "Teleport", ctx.cid(), destination="moon")
    _malformed(ctx, doc, "application/json;anchoring.Teleport", ("unknown_schema",), "an unknown schema")


@case(ROLE, "3.4", "link: a message of another key's family gets ProtocolError(wrong_key)", ["P-1.5", "P-7.2"])
def wrong_family(ctx):
    clock = Clock(
        header=Header(sender=ctx.peer.agent_id, seq=ctx.peer.header().seq, stamp_ns=0),
        tick=0,
        sim_time_ns=0,
        tick_period_ns=50_000_000,
    )
    _malformed(
        ctx,
        json.loads(clock.model_dump_json()),
        "application/json;anchoring.Clock",
        ("wrong_key",),
        "a Clock on a link key",
    )


@case(ROLE, "3.5", "link: a missing required field gets ProtocolError(invalid)", ["P-7.2"])
def missing_field(ctx):
    doc = _show_doc(ctx)
    del doc["symbol"]
    _malformed(ctx, doc, "auto", ("invalid",), "a ShowRequest without symbol", "symbol")


@case(ROLE, "3.6", "link: an extra field gets ProtocolError(invalid)", ["P-2.3", "P-7.2"])
def extra_field(ctx):
    _malformed(ctx, _show_doc(ctx, colour="red"), "auto", ("invalid",), "a ShowRequest with an extra field", "colour")


@case(ROLE, "3.7", "link: a wrong type gets ProtocolError(invalid)", ["P-2.3", "P-7.2"])
def wrong_type(ctx):
    _malformed(ctx, _show_doc(ctx, symbol=42), "auto", ("invalid",), "a ShowRequest with symbol 42", "symbol")


@case(ROLE, "3.8", "link: a string where an integer belongs is not coerced", ["P-2.3", "P-7.2"])
def no_coercion(ctx):
    doc = _show_doc(ctx)
    doc["header"]["seq"] = str(doc["header"]["seq"])
    _malformed(ctx, doc, "auto", ("invalid",), "a header.seq given as a string", "header.seq")


@case(ROLE, "3.9", "link: a non-finite number is rejected", ["P-2.3", "P-7.2"])
def non_finite(ctx):
    doc = _show_doc(ctx)
    text = json.dumps(doc).replace(f'"stamp_ns": {doc["header"]["stamp_ns"]}', '"stamp_ns": Infinity')
    _malformed(
        ctx,
        text.encode(),
        "application/json;anchoring.ShowRequest",
        ("invalid",),  # parsed leniently, the header read, the number named (P-2.3); not_json is NON-STRICT
        "a header.stamp_ns of Infinity",
        "header.stamp_ns",
    )


@case(ROLE, "3.10", "link: a kind that contradicts the encoding is rejected", ["P-2.1", "P-7.2"])
def kind_contradicts(ctx):
    _malformed(
        ctx,
        _show_doc(ctx),
        "application/json;anchoring.PleasePoint",
        ("invalid", "unknown_schema", "wrong_key"),
        "a ShowRequest sent with the encoding of PleasePoint",
    )


@case(
    ROLE,
    "3.11",
    "link: a payload over 16 MiB gets ProtocolError(too_large)",
    ["P-7.1", "P-7.2"],
    opt_in="Zenoh's default congestion control may drop a 16 MiB sample for one subscriber and not "
    "another; when the world counted it and the implementation never got it, the world waits for "
    "that wake for ever and every later case fails",
)
def too_large(ctx):
    doc = _show_doc(ctx, pad="x" * (16 * 1024 * 1024 + 1024))
    _malformed(
        ctx,
        json.dumps(doc).encode(),
        "application/json;anchoring.ShowRequest",
        ("too_large",),
        "a 16 MiB + 1 KiB ShowRequest",
        settle_wall_s=LARGE_SETTLE_WALL_S,
    )


@case(ROLE, "3.12", "link: a message without encoding MAY be decoded by its kind", ["P-2.1"])
def no_encoding(ctx):
    peer = ctx.peer
    doc = _show_doc(ctx)
    mark = peer.mark()
    send_document(ctx, peer, ctx.iut_id, doc, None)
    reply = maybe(
        ctx,
        peer,
        lambda e: e.kind in ("ShowReply", "ProtocolError") and from_iut(ctx)(e),
        "an answer to a ShowRequest without encoding",
        10.0,
        since=mark,
    )
    survives(ctx, peer)
    if reply is None:
        ctx.fail(
            "a ShowRequest without encoding was neither decoded by kind nor answered with a ProtocolError"
            " (P-2.1, P-7.2)"
        )
    if isinstance(reply, ProtocolError):
        ctx.unimplemented(f"decoding by kind without an encoding (MAY, P-2.1): rejected with {reply.code}")
    assert reply is not None and not isinstance(reply, ProtocolError)  # ctx.fail / ctx.unimplemented raised
    ctx.check(reply.reason == "unknown_symbol", f"decoded by kind but refused {reply.reason!r}")


@case(ROLE, "3.13", "malformed samples on the clock, positioning, state and task keys are survived", ["P-7.1"])
def other_keys(ctx):
    keys = ctx.kit.bus.keys
    garbage = (b"{garbage", "application/json;anchoring.Clock")
    for key in (
        keys.clock(),
        keys.ips(ctx.iut_id),
        keys.state_motion(ctx.iut_id),
        keys.state_joints(ctx.iut_id),
        keys.task(ctx.iut_id),
    ):
        ctx.peer.publish_raw(key, *garbage)
    ctx.kit.run_for(SILENCE_S)
    survives(ctx, ctx.peer)
    _cid, _reply = show(ctx, symbol=UNKNOWN, accepted=False)  # and the dialogue still works


DEEP_NESTING = (b"[" * 1000, b'{"header": ' + b"[" * 1000, b'{"header": {"sender": ' + b'{"a": ' * 1000)
"""1000 levels of nesting in 1 kB: Python's json.loads raises RecursionError (not ValueError) on
these, which once killed both agents (issue 18); a receiver's parser must survive them (P-7.1)."""


def deep_nesting_keys(ctx) -> list[str]:
    """Every key an agent reads that a peer or an intruder can put a sample on."""
    keys = ctx.kit.bus.keys
    return [
        keys.link(ctx.iut_id),
        keys.task(ctx.iut_id),
        keys.state_motion(ctx.iut_id),
        keys.state_joints(ctx.iut_id),
        keys.ips(ctx.iut_id),
        keys.clock(),
    ]


@case(ROLE, "3.15", "deeply nested JSON (1000 levels) on every key it reads is survived", ["P-7.1"])
def deep_nesting(ctx):
    for key in deep_nesting_keys(ctx):
        for payload in DEEP_NESTING:
            for encoding in ("application/json;anchoring.ShowRequest", None):
                ctx.peer.publish_raw(key, payload, encoding, note=f"{len(payload)} bytes of nesting")
    info(ctx, DEEP_NESTING[1], "application/json;anchoring.InfoRequest", note="1000 levels of nesting")
    ctx.kit.run_for(SILENCE_S)
    survives(ctx, ctx.peer)
    _cid, _reply = show(ctx, symbol=UNKNOWN, accepted=False)  # and the dialogue still works


@case(ROLE, "3.14", "a ProtocolError is never answered with a ProtocolError", ["P-7.3"])
def error_not_answered(ctx):
    peer = ctx.peer
    mark = peer.mark()
    peer.send(ctx.iut_id, ProtocolError, "", code="invalid", detail="conformance: an unsolicited error")
    send_document(
        ctx,
        peer,
        ctx.iut_id,
        document(peer, "ProtocolError", code="invalid", detail="x", colour="red"),
        "application/json;anchoring.ProtocolError",
    )
    extra = silence(ctx, peer, mark, from_iut(ctx))
    ctx.check(not extra, f"a ProtocolError was answered with {[e.kind for e in extra]} (P-7.3)")
    survives(ctx, peer)


# -- 4: versions ----------------------------------------------------------------------------------


@case(ROLE, "4.1", "an unsupported protocol version gets ProtocolError(unsupported_version)", ["P-8.1", "P-7.2"])
def unsupported_version(ctx):
    doc = _show_doc(ctx, symbol=SYMBOL)
    doc["header"]["protocol_version"] = 2
    _malformed(ctx, doc, "auto", ("unsupported_version",), "a ShowRequest of protocol version 2")


@case(ROLE, "4.2", "the version is checked before any other check", ["P-8.1"])
def version_first(ctx):
    doc = _show_doc(ctx, colour="red")
    del doc["symbol"]
    doc["header"]["protocol_version"] = 99
    _malformed(ctx, doc, "auto", ("unsupported_version",), "a version-99 ShowRequest that is also invalid")


# -- 5: duplicates and stale messages -------------------------------------------------------------


@case(ROLE, "5.1", "a duplicated ShowRequest (same seq) is answered once", ["P-5.11"])
def duplicate_show(ctx):
    peer = ctx.peer
    cid = ctx.cid()
    ctx.cleanup.append(lambda: end(ctx, cid, quiet=True))
    message = ShowRequest(header=peer.header(cid), symbol=SYMBOL)
    payload, encoding = message.model_dump_json().encode(), "application/json;anchoring.ShowRequest"
    mark = peer.mark()
    for _ in range(2):
        peer.publish_raw(ctx.kit.bus.keys.link(ctx.iut_id), payload, encoding)
    expect(ctx, peer, of_kind("ShowReply", ctx.iut_id, cid), "ShowReply (P-5.2)", SHOW_REPLY_S, since=mark)
    extra = silence(ctx, peer, mark, of_kind("ShowReply", ctx.iut_id, cid))
    errors = [e for e in peer.since(mark) if e.kind == "ProtocolError"]
    ctx.check(not extra, "the copy of a ShowRequest (same seq) was answered again (P-5.11)")
    ctx.check(not errors, "the copy of a ShowRequest was treated as an error (P-5.11)")


@case(ROLE, "5.2", "a duplicated PleasePoint (same seq) gives one gesture", ["P-5.11"])
def duplicate_please_point(ctx):
    cid, _ = open_ready(ctx)
    peer = ctx.peer
    message = PleasePoint(header=peer.header(cid), round=1, attempt=1)
    payload = message.model_dump_json().encode()
    mark = peer.mark()
    for _ in range(2):
        peer.publish_raw(ctx.kit.bus.keys.link(ctx.iut_id), payload, "application/json;anchoring.PleasePoint")
    expect(
        ctx,
        peer,
        of_kind("PointingDone", ctx.iut_id, cid),
        "PointingDone(1, 1)",
        GESTURE_START_S + POINTING_DONE_S,
        since=mark,
    )
    extra = silence(ctx, peer, mark, lambda e: e.kind in ("GestureStart", "ProtocolError") and from_iut(ctx)(e))
    starts = [e for e in peer.since(mark) if e.kind == "GestureStart"]
    ctx.check(len(starts) == 1, f"{len(starts)} GestureStart for one PleasePoint sent twice (P-5.11)")
    ctx.check(
        not [e for e in extra if e.kind == "ProtocolError"], "the copy was answered with a ProtocolError (P-5.11)"
    )


@case(ROLE, "5.3", "messages of an ended conversation are ignored", ["P-5.11"])
def stale_conversation(ctx):
    cid, _ = open_ready(ctx)
    end(ctx, cid)
    peer = ctx.peer
    mark = peer.mark()
    peer.send(ctx.iut_id, PleasePoint, cid, round=1, attempt=1)
    peer.send(ctx.iut_id, ObservationResult, cid, round=1, attempt=1, success=True)
    no_error_or_answer(ctx, peer, mark, "a PleasePoint and an ObservationResult of an ended conversation")


@case(ROLE, "5.4", "a PleasePoint or ObservationResult of an older attempt is ignored", ["P-5.11"])
def stale_attempt(ctx):
    cid, _ = open_ready(ctx)
    point(ctx, cid, 1, 1, success=False)
    point(ctx, cid, 1, 2)
    peer = ctx.peer
    mark = peer.mark()
    peer.send(ctx.iut_id, PleasePoint, cid, round=1, attempt=1)  # new seq, old attempt
    peer.send(ctx.iut_id, ObservationResult, cid, round=1, attempt=1, success=False, failure_reason="ambiguous")
    no_error_or_answer(ctx, peer, mark, "a PleasePoint and an ObservationResult of attempt 1 during attempt 2")


@case(
    ROLE,
    "5.5",
    "a PleasePoint or ObservationResult repeated with a new seq for a step already taken is ignored",
    ["P-5.11"],
    since="1.1",
)
def repeated_step(ctx):
    cid, _ = open_ready(ctx)
    point(ctx, cid, 1, 1)
    peer = ctx.peer
    mark = peer.mark()
    peer.send(ctx.iut_id, PleasePoint, cid, round=1, attempt=1)  # the attempt it pointed already
    no_error_or_answer(ctx, peer, mark, "a PleasePoint(1, 1) repeated with a new seq")
    peer.send(ctx.iut_id, ObservationResult, cid, round=1, attempt=1, success=False, failure_reason="ambiguous")
    mark = peer.mark()
    peer.send(ctx.iut_id, ObservationResult, cid, round=1, attempt=1, success=False, failure_reason="ambiguous")
    no_error_or_answer(ctx, peer, mark, "an ObservationResult(1, 1) repeated with a new seq")
    point(ctx, cid, 1, 2)  # the conversation goes on


# -- 6: out of order ------------------------------------------------------------------------------


@case(ROLE, "6.1", "PleasePoint before ReadyToPoint gets ProtocolError(out_of_order); the dialogue goes on", ["P-5.12"])
def please_point_early(ctx):
    cid, _ = show(ctx)
    peer = ctx.peer
    if peer.find(of_kind("ReadyToPoint", ctx.iut_id, cid)) is not None:
        ctx.informational("ReadyToPoint came with the ShowReply; nothing could be sent before it")
        return
    mark = peer.mark()
    peer.send(ctx.iut_id, PleasePoint, cid, round=1, attempt=1)
    expect_error(ctx, peer, mark, ("out_of_order",), "PleasePoint before ReadyToPoint", statement="P-5.12")
    ctx.check(peer.find(of_kind("GestureStart", ctx.iut_id, cid), mark) is None, "pointed before ReadyToPoint")
    ready(ctx, cid)  # the conversation goes on


@case(ROLE, "6.2", "ObservationResult before any PointingDone gets ProtocolError(out_of_order)", ["P-5.12"])
def result_early(ctx):
    cid, _ = open_ready(ctx)
    peer = ctx.peer
    mark = peer.mark()
    peer.send(ctx.iut_id, ObservationResult, cid, round=1, attempt=1, success=True)
    expect_error(ctx, peer, mark, ("out_of_order",), "ObservationResult before PointingDone", statement="P-5.12")
    point(ctx, cid, 1, 1)  # the conversation goes on


@case(
    ROLE, "6.3", "a message only a gesturer sends, sent to the gesturer, gets ProtocolError(out_of_order)", ["P-5.12"]
)
def gesturer_message_to_gesturer(ctx):
    cid, _ = open_ready(ctx)
    peer = ctx.peer
    mark = peer.mark()
    send_document(
        ctx,
        peer,
        ctx.iut_id,
        document(peer, "GestureStart", cid, symbol=SYMBOL, arm="right", round=1, attempt=1, hold_s=1.0),
        "auto",
    )
    expect_error(ctx, peer, mark, ("out_of_order",), "a GestureStart sent to the gesturer", statement="P-5.12")
    point(ctx, cid, 1, 1)


# -- 7: timeouts ----------------------------------------------------------------------------------


def _aborted_after(ctx, cid, since_ns: int, deadline_s: float, step: str) -> None:
    peer = ctx.peer
    remaining_s = deadline_s + DEADLINE_SLACK_S - (peer.now_ns - since_ns) / 1e9
    message = maybe(
        ctx,
        peer,
        of_kind("ConversationEnd", ctx.iut_id, cid),
        f"ConversationEnd after {step}",
        remaining_s,
        wall_s=300.0,
    )
    if message is None:
        later = maybe(
            ctx,
            peer,
            of_kind("ConversationEnd", ctx.iut_id, cid),
            f"ConversationEnd after {step}",
            deadline_s,
            wall_s=300.0,
        )
        ctx.check(
            later is not None, f"no ConversationEnd within twice the {deadline_s:g} s deadline of {step} (P-5.10)"
        )
        ctx.non_strict(f"ConversationEnd came more than {DEADLINE_SLACK_S:g} s after the {deadline_s:g} s deadline")
        message = later
    assert message is not None  # ctx.check raised
    waited_s = (message.header.stamp_ns - since_ns) / 1e9
    ctx.check(
        waited_s >= deadline_s, f"ended {waited_s:.1f} s after {step}, before the {deadline_s:g} s deadline (P-5.10)"
    )
    ctx.check(message.outcome == "aborted", f"outcome {message.outcome!r}, expected 'aborted' (P-5.10)")
    if not message.reason:
        ctx.non_strict("ConversationEnd(aborted) gives no reason naming the step (P-5.10)")


@case(ROLE, "7.1", "no ObservationResult after PointingDone: ConversationEnd(aborted) after 60 s", ["P-5.10"])
def timeout_result(ctx):
    cid, _ = open_ready(ctx)
    _start, done = point(ctx, cid, 1, 1)
    _aborted_after(ctx, cid, done.header.stamp_ns, OBSERVATION_RESULT_S, "PointingDone")


@case(ROLE, "7.2", "no PleasePoint after ReadyToPoint: ConversationEnd(aborted) after 900 s", ["P-5.10"])
def timeout_please_point(ctx):
    cid, rtp = open_ready(ctx)
    _aborted_after(ctx, cid, rtp.header.stamp_ns, READY_S, "ReadyToPoint")


@case(
    ROLE,
    "7.3",
    "ObservationResult(success) and then no ConversationEnd: ConversationEnd(aborted) after 900 s",
    ["P-5.10", "P-5.9"],
    since="1.1",
)
def timeout_after_success(ctx):
    cid, _ = open_ready(ctx)
    point(ctx, cid, 1, 1)
    result = ctx.peer.send(ctx.iut_id, ObservationResult, cid, round=1, attempt=1, success=True)
    _aborted_after(ctx, cid, result.header.stamp_ns, NEXT_STEP_S, "ObservationResult(success)")


# -- 8: peer loss ---------------------------------------------------------------------------------


def _lost(ctx, cid: str) -> None:
    """The peer vanishes; the GA must become idle and send it nothing (P-5.13)."""
    peer = ctx.peer
    mark = peer.mark()
    peer.vanish()
    ctx.cleanup.insert(0, peer.reappear)  # runs last (cleanups run in reverse)
    idle = False
    for _ in range(10):
        ctx.kit.run_for(1.0)
        if busy_probe(ctx, ctx.peer2):
            idle = True
            break
    ctx.check(idle, "still busy 10 s after the peer's liveliness token disappeared (P-3.2, P-5.13)")
    sent = [e for e in peer.since(mark) if from_iut(ctx)(e)]
    ctx.check(not sent, f"sent {[e.kind for e in sent]} to the lost peer (P-5.13)")


@case(ROLE, "8.1", "peer lost after ReadyToPoint: the gesturer is idle again and sends it nothing", ["P-3.2", "P-5.13"])
def lost_when_ready(ctx):
    cid, _ = open_ready(ctx)
    _lost(ctx, cid)


@case(
    ROLE,
    "8.2",
    "peer lost during the gesture: the gesturer stops, is idle again, sends it nothing",
    ["P-3.2", "P-5.13"],
)
def lost_mid_gesture(ctx):
    cid, _ = open_ready(ctx)
    peer = ctx.peer
    peer.send(ctx.iut_id, PleasePoint, cid, round=1, attempt=1)
    expect(ctx, peer, of_kind("GestureStart", ctx.iut_id, cid), "GestureStart(1, 1)", GESTURE_START_S)
    _lost(ctx, cid)


# -- 9: limits --------------------------------------------------------------------------------------


def _fail_round(ctx, cid, round_):
    for attempt in range(1, ATTEMPTS + 1):
        point(ctx, cid, round_, attempt, success=False)


@case(
    ROLE,
    "9.1",
    "three failed attempts: a fourth PleasePoint is refused, Replan starts round 2",
    ["P-5.7", "P-5.8", "P-5.12"],
)
def attempt_limit(ctx):
    cid, _ = open_ready(ctx)
    _fail_round(ctx, cid, 1)
    peer = ctx.peer
    mark = peer.mark()
    peer.send(ctx.iut_id, PleasePoint, cid, round=1, attempt=ATTEMPTS + 1)
    expect_error(
        ctx, peer, mark, ("out_of_order",), f"PleasePoint attempt {ATTEMPTS + 1}", "attempt", statement="P-5.7"
    )
    ctx.check(
        peer.find(of_kind("GestureStart", ctx.iut_id, cid), mark) is None,
        f"pointed a {ATTEMPTS + 1}th time in one round (P-5.7)",
    )
    peer.send(ctx.iut_id, Replan, cid, round=2, reason="conformance: attempts used up")
    ready(ctx, cid, 2)


@case(ROLE, "9.2", "three rounds of three failed attempts: Replan to round 4 is refused", ["P-5.8", "P-5.9", "P-5.12"])
def round_limit(ctx):
    cid, _ = open_ready(ctx)
    peer = ctx.peer
    for round_ in range(1, ROUNDS + 1):
        if round_ > 1:
            peer.send(ctx.iut_id, Replan, cid, round=round_, reason="conformance: attempts used up")
            ready(ctx, cid, round_)
        _fail_round(ctx, cid, round_)
    mark = peer.mark()
    peer.send(ctx.iut_id, Replan, cid, round=ROUNDS + 1, reason="conformance: beyond the round limit")
    expect_error(ctx, peer, mark, ("out_of_order",), f"Replan to round {ROUNDS + 1}", "round", statement="P-5.8")
    ctx.check(
        peer.find(of_kind("ReadyToPoint", ctx.iut_id, cid, lambda m: m.round > ROUNDS), mark) is None,
        f"started a round {ROUNDS + 1} (P-5.8)",
    )
    end(ctx, cid, outcome="failed")


# -- 10: concurrency --------------------------------------------------------------------------------


@case(
    ROLE,
    "10.1",
    "a second observer is refused busy while a conversation is open; the first goes on",
    ["P-5.2", "P-5.14"],
)
def two_observers(ctx):
    cid, _ = show(ctx)
    _cid2, reply = show(ctx, peer=ctx.peer2, accepted=False)
    ctx.check(reply.reason == "busy", f"the second observer was refused {reply.reason!r}, expected 'busy' (P-5.2)")
    ready(ctx, cid)
    point(ctx, cid, 1, 1, success=True)


# -- 12: time cannot be hijacked (1.1) --------------------------------------------------------------

FAR_FUTURE_NS = 10**18  # some 31 years of simulation time: the probe's stamp that froze time


def _stamped_reply_is_now(ctx, what: str) -> None:
    """A ShowRequest for an unknown symbol is answered (P-5.2, P-5.18) at the kit's time."""
    before_ns = ctx.peer.now_ns
    _cid, reply = show(ctx, symbol=UNKNOWN, accepted=False)
    late_s = (reply.header.stamp_ns - before_ns) / 1e9
    ctx.check(
        0 <= late_s <= SHOW_REPLY_S + DEADLINE_SLACK_S,
        f"after {what} the ShowReply is stamped {late_s:g} s after the kit's clock: the IUT's time was taken",
    )


@case(
    ROLE,
    "12.1",
    "a message stamped far after the clock is refused without holding time",
    ["P-4.15", "P-4.12"],
    since="1.1",
)
def future_stamp(ctx):
    peer = ctx.peer
    doc = _show_doc(ctx)
    doc["header"]["stamp_ns"] = FAR_FUTURE_NS
    mark = peer.mark()
    for _ in range(3):  # the probe sent one a second; each used to hold the session for 2 s of wall time
        send_document(ctx, peer, ctx.iut_id, doc, note="stamped 1e18 ns")
    answered = silence(ctx, peer, mark, of_kind("ShowReply", ctx.iut_id, doc["header"]["conversation_id"]))
    ctx.check(not answered, "a ShowRequest stamped 1e18 ns was acted on; it must be refused (P-4.15)")
    survives(ctx, peer)
    _stamped_reply_is_now(ctx, "three far-future stamps")


@case(ROLE, "12.2", "a forged Clock (a jump, another sender, a new epoch) is refused", ["P-4.16"], since="1.1")
def forged_clock(ctx):
    peer = ctx.peer
    keys = ctx.kit.bus.keys
    tick, period_ns, epoch = peer.shell.tick, peer.shell.tick_period_ns, peer.shell.epoch or ""
    forged = [
        ("a jump to tick 2e10", "world", epoch, 20_000_000_000),
        ("a Clock from the kit's peer", ctx.peer.agent_id, epoch, tick + 100),
        ("a new epoch while the world is there", "world", "f" * 16, 0),
    ]
    for what, sender, conversation_id, at_tick in forged:
        clock = Clock(
            header=Header(sender=sender, conversation_id=conversation_id, seq=0, stamp_ns=at_tick * period_ns),
            tick=at_tick,
            sim_time_ns=at_tick * period_ns,
            tick_period_ns=period_ns,
        )
        peer.publish_raw(keys.clock(), *encode(clock), note=what)
        ctx.kit.run_for(1.0)
        survives(ctx, peer)
        _stamped_reply_is_now(ctx, what)


# -- 11: life cycle ---------------------------------------------------------------------------------


@case(ROLE, "11.1", "SIGTERM: the session is closed, the token undeclared, exit status 0", ["P-1.7"], needs_spawn=True)
def sigterm(ctx):
    iut = ctx.deployment.iut
    keys = ctx.kit.bus.keys
    watcher = ctx.kit.bus.watch_presence(keys.presence(ctx.iut_id))
    try:
        iut.kill(signal.SIGTERM)
        ctx.kit.note("sent SIGTERM")
        gone = []
        try:
            iut.wait_for(
                lambda: bool(gone.extend(e for e in watcher.drain() if not e.alive) or gone), 20.0, "token gone"
            )
        except RuntimeError:
            pass  # exited: the token is gone with the session
        except TimeoutError:
            ctx.non_strict("the liveliness token was still there 20 s after SIGTERM (P-1.7)")
        try:
            iut.popen.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            ctx.non_strict("still running 20 s after SIGTERM (P-1.7)")
            return
        if iut.popen.returncode != 0:
            ctx.non_strict(f"exit status {iut.popen.returncode} after SIGTERM (P-1.7 SHOULD close cleanly)")
    finally:
        watcher.close()
    ctx.deployment.expected_exit = True
