"""The observer's dialogue policy against a scripted gesturer on a MemoryBus (docs/protocol.md
Sections 5 and 9; paper Figs. 10 and 11)."""

from __future__ import annotations

from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.observer import policy_io as io
from agents.observer.policy import step
from agents.observer.policy_state import DialogueLimits, Pending, Phase
from protocol.messages import (
    ConversationEnd,
    GestureStart,
    Header,
    PointingDone,
    ProtocolError,
    ReadyToPoint,
    ShowReply,
    ShowRequest,
)
from tests.observer_agent.scripted import CAR_XY, GA, NS, GesturerScript, NodeScript, Run

FAILURES = ["no_gesture_seen", "ambiguous", "target_not_in_view"]


def kinds(run: Run) -> list[str]:
    return [m.kind for m in run.sent()]


def only_result(run: Run):
    assert len(run.results) == 1
    return run.results[0]


def test_happy_path_anchors_stores_and_picks():
    run = Run()
    run.task()
    run.run()
    result = only_result(run)
    assert (result.outcome, result.used_gesture, result.attempts, result.rounds) == ("succeeded", True, 1, 1)
    assert result.picked_body_handle == "body-7"
    assert result.sim_time_s == pytest.approx(run.now_ns / NS)
    assert kinds(run) == ["ShowRequest", "PleasePoint", "ObservationResult", "ConversationEnd"]
    observation, end = run.sent("ObservationResult")[0], run.sent("ConversationEnd")[0]
    assert observation.success and observation.failure_reason is None and end.outcome == "anchored"
    assert len({m.header.conversation_id for m in run.sent()}) == 1 and run.sent()[0].header.conversation_id
    assert [m.header.seq for m in run.sent()] == sorted(m.header.seq for m in run.sent())
    assert [s.symbol for s in run.stored] == ["car"] and run.stored[0].anchored_from == GA
    assert run.of_type(io.PickUp)[0].object_xy_m == CAR_XY
    assert "car" in run.state.anchored_symbols and run.state.phase is Phase.IDLE


def test_second_task_uses_the_stored_model_without_gesture():
    run = Run()
    run.task(task_id="first")
    run.run()
    before = len(run.sent())
    run.task(task_id="second")
    run.run(until_results=2)
    second = run.results[1]
    assert (second.outcome, second.used_gesture, second.attempts, second.rounds) == ("succeeded", False, 0, 0)
    assert len(run.sent()) == before  # not a single link message
    assert len(run.of_type(io.DetectByModel)) == 1 and run.of_type(io.RecordMatch)[0].symbol == "car"


def test_failed_detection_by_model_falls_back_to_the_dialogue():
    run = Run(anchored=frozenset({"car"}), node=NodeScript(detection=[False]))
    run.task()
    run.run()
    result = only_result(run)
    assert (result.outcome, result.used_gesture, result.attempts) == ("succeeded", True, 1)
    assert kinds(run)[0] == "ShowRequest" and len(run.stored) == 1  # a second model for the symbol


@pytest.mark.parametrize("reason", FAILURES)
def test_each_failure_reason_is_reported_and_the_gesture_repeated(reason):
    run = Run(node=NodeScript(perception=[reason]))
    run.task()
    run.run()
    results = run.sent("ObservationResult")
    assert [(r.attempt, r.success, r.failure_reason) for r in results] == [(1, False, reason), (2, True, None)]
    assert [(p.round, p.attempt) for p in run.sent("PleasePoint")] == [(1, 1), (1, 2)]
    assert only_result(run).attempts == 2 and only_result(run).outcome == "succeeded"


def test_no_gesture_start_in_time_fails_the_attempt_with_timeout():
    run = Run(gesturer=GesturerScript(ignore_please_point={(1, 1)}))
    run.task()
    run.run()
    first = run.sent("ObservationResult")[0]
    assert (first.attempt, first.success, first.failure_reason) == (1, False, "timeout")
    assert first.header.stamp_ns - run.sent("PleasePoint")[0].header.stamp_ns == 30 * NS
    assert only_result(run).outcome == "succeeded"


def test_no_pointing_done_in_time_fails_the_attempt_with_timeout():
    run = Run(gesturer=GesturerScript(no_pointing_done={(1, 1)}))
    run.task()
    run.run()
    first = run.sent("ObservationResult")[0]
    assert (first.success, first.failure_reason) == (False, "timeout")
    assert only_result(run).attempts == 2


def test_three_failed_attempts_then_replan_and_a_new_round():
    run = Run(node=NodeScript(perception=FAILURES))
    run.task()
    run.run()
    assert kinds(run) == [
        "ShowRequest",
        "PleasePoint",
        "ObservationResult",
        "PleasePoint",
        "ObservationResult",
        "PleasePoint",
        "ObservationResult",
        "Replan",
        "PleasePoint",
        "ObservationResult",
        "ConversationEnd",
    ]
    assert run.sent("Replan")[0].round == 2
    assert [(p.round, p.attempt) for p in run.sent("PleasePoint")] == [(1, 1), (1, 2), (1, 3), (2, 1)]
    assert [o.arm for o in run.of_type(io.PlanObservation)] == ["right", "left"]  # relocated for round 2
    result = only_result(run)
    assert (result.outcome, result.attempts, result.rounds) == ("succeeded", 4, 2)


def test_round_limit_ends_the_conversation_as_failed():
    run = Run(node=NodeScript(perception=["ambiguous"] * 20))
    run.task()
    run.run()
    assert [(p.round, p.attempt) for p in run.sent("PleasePoint")] == [(r, a) for r in (1, 2, 3) for a in (1, 2, 3)]
    assert [r.round for r in run.sent("Replan")] == [2, 3]
    end = run.sent("ConversationEnd")[-1]
    assert end.outcome == "failed" and "3 rounds" in end.reason and kinds(run)[-1] == "ConversationEnd"
    result = only_result(run)
    assert (result.outcome, result.used_gesture, result.attempts, result.rounds) == ("failed", True, 9, 3)
    assert not run.stored and run.of_type(io.PickUp) == []


def test_limits_come_from_the_settings():
    run = Run(node=NodeScript(perception=["ambiguous"] * 20), limits=DialogueLimits(attempts_per_round=2, max_rounds=1))
    run.task()
    run.run()
    assert [(p.round, p.attempt) for p in run.sent("PleasePoint")] == [(1, 1), (1, 2)]
    assert only_result(run).outcome == "failed"


def test_duplicates_are_ignored_and_never_answered():
    run = Run(gesturer=GesturerScript(duplicate_everything=True))
    run.task()
    run.run()
    assert kinds(run) == ["ShowRequest", "PleasePoint", "ObservationResult", "ConversationEnd"]
    assert len(run.of_type(io.PlanObservation)) == 1 and len(run.of_type(io.ObserveGesture)) == 1
    assert only_result(run).outcome == "succeeded"


def _at_phase(phase: Phase, gesturer: GesturerScript | None = None, node: NodeScript | None = None) -> Run:
    run = Run(gesturer=gesturer, node=node)
    run.task()
    for _ in range(1000):
        if run.state.phase is phase:
            return run
        _one(run)
    raise AssertionError(f"never reached {phase}")


def _one(run: Run) -> None:
    run.run_one()


def _from_ga(run: Run, cls, seq: int | None = None, conversation_id: str | None = None, **fields):
    conversation = run.state.conversation
    header = Header(
        sender=GA,
        conversation_id=conversation.conversation_id if conversation_id is None else conversation_id,
        seq=run.gesturer.seq if seq is None else seq,
        stamp_ns=run.now_ns,
    )
    if seq is None:
        run.gesturer.seq += 1
    return io.LinkReceived(cls(header=header, **fields))


def test_out_of_order_message_is_answered_with_protocol_error_and_ignored():
    run = _at_phase(Phase.WAITING_READY)
    before = run.state
    intents = run.feed(_from_ga(run, GestureStart, symbol="car", arm="right", round=1, attempt=1, hold_s=3.0))
    errors = [i.message for i in intents if isinstance(i, io.SendLink)]
    assert [(e.kind, e.code, e.in_reply_to_schema) for e in errors] == [
        ("ProtocolError", "out_of_order", "anchoring.GestureStart")
    ]
    assert errors[0].in_reply_to_seq == run.gesturer.seq - 1
    assert replace(run.state, last_seq=before.last_seq) == before  # nothing else changed
    run.run()
    assert only_result(run).outcome == "succeeded"


def test_stale_and_foreign_messages_are_ignored_silently():
    run = _at_phase(Phase.AWAITING_GESTURE, node=NodeScript(perception=["ambiguous"]))
    while run.state.conversation.attempt < 2:
        _one(run)
    for event in (
        _from_ga(run, PointingDone, symbol="car", round=1, attempt=1),  # older attempt
        _from_ga(run, ReadyToPoint, symbol="car", arm="right", round=1),  # a ReadyToPoint of round 1
        _from_ga(run, ShowReply, conversation_id="observer-99", symbol="car", accepted=True),  # other conv.
        _from_ga(run, ShowReply, seq=0, symbol="car", accepted=True),
    ):  # seq already seen
        before = run.state.phase, run.state.conversation
        assert [i for i in run.feed(event) if not isinstance(i, io.LogLine)] == []
        assert (run.state.phase, run.state.conversation) == before
    run.run()
    assert only_result(run).outcome == "succeeded"


@pytest.mark.parametrize(
    "lost_after, phase", [("ShowRequest", Phase.WAITING_READY), ("PleasePoint", Phase.AWAITING_GESTURE)]
)
def test_gesturer_lost_ends_the_task_as_failed_and_nothing_is_sent_to_it(lost_after, phase):
    run = Run(gesturer=GesturerScript(lost_after=lost_after))
    run.task()
    run.run()  # the harness asserts nothing is sent to a lost gesturer
    result = only_result(run)
    assert result.outcome == "failed" and "lost" in result.reason
    assert kinds(run)[-1] == lost_after and run.state.phase is Phase.IDLE


def test_gesturer_lost_while_relocating_cancels_the_drive():
    run = _at_phase(Phase.RELOCATING)
    intents = run.feed(io.PeerLost(GA))
    assert isinstance(intents[0], io.CancelMotion)
    assert [i.result.outcome for i in intents if isinstance(i, io.SendTaskResult)] == ["failed"]
    assert not any(isinstance(i, io.SendLink) for i in intents)


@pytest.mark.parametrize("reason", ["unknown_symbol", "busy", "not_found"])
def test_refusal_fails_the_task_with_the_reason(reason):
    run = Run(gesturer=GesturerScript(refuse=reason))
    run.task()
    run.run()
    result = only_result(run)
    assert result.outcome == "failed" and reason in result.reason and result.attempts == 0
    assert kinds(run) == ["ShowRequest"]  # a refused conversation needs no ConversationEnd


def test_silent_gesturer_aborts_after_the_show_reply_deadline():
    run = Run(gesturer=GesturerScript(silent=True))
    run.task()
    run.run()
    end = run.sent("ConversationEnd")[0]
    assert end.outcome == "aborted" and "ShowReply" in end.reason
    assert end.header.stamp_ns == 10 * NS and only_result(run).outcome == "failed"


def test_unreachable_observation_pose_starts_a_new_round():
    run = Run(node=NodeScript(drive_ok=[False]))
    run.task()
    run.run()
    assert kinds(run)[:3] == ["ShowRequest", "Replan", "PleasePoint"]
    assert only_result(run).rounds == 2 and only_result(run).outcome == "succeeded"


def test_late_answer_to_an_abandoned_request_is_ignored():
    run = _at_phase(Phase.RELOCATING)
    stale = run.state.pending_request_id
    run.state = replace(run.state, pending=Pending(stale + 100))  # a newer request is pending
    assert [i for i in run.feed(io.ObservationPoseReached(stale, True)) if not isinstance(i, io.LogLine)] == []
    assert run.state.phase is Phase.RELOCATING


def test_busy_observer_rejects_a_second_task():
    run = Run()
    run.task(task_id="first")
    run.task(task_id="second", delay_s=5.0)
    run.run(until_results=2)
    outcomes = {r.task_id: r.outcome for r in run.results}
    assert outcomes == {"second": "rejected", "first": "succeeded"}


def test_pick_failure_replans_with_the_stored_model():
    run = Run(node=NodeScript(pick=[False]))
    run.task()
    run.run()
    assert only_result(run).outcome == "succeeded"
    assert len(run.of_type(io.PickUp)) == 2 and len(run.of_type(io.DetectByModel)) == 1
    assert kinds(run).count("ShowRequest") == 1


def test_no_gesturer_and_no_model_fails_at_once():
    run = Run(gesturers={})
    run.task()
    run.run()
    result = only_result(run)
    assert result.outcome == "failed" and "no plan" in result.reason and result.sim_time_s == 0.0


def test_step_is_pure():
    run = _at_phase(Phase.AWAITING_GESTURE)
    state = run.state
    event = _from_ga(run, GestureStart, symbol="car", arm="right", round=1, attempt=1, hold_s=3.0)
    first, second = step(state, event, run.now_ns), step(state, event, run.now_ns)
    assert first == second and run.state is state


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    perception=st.lists(st.sampled_from([True, *FAILURES]), max_size=12),
    ignore=st.sets(st.tuples(st.integers(1, 3), st.integers(1, 3)), max_size=3),
    duplicate=st.booleans(),
    anchored=st.booleans(),
    detection=st.lists(st.booleans(), max_size=2),
)
def test_invariants_over_scripted_runs(perception, ignore, duplicate, anchored, detection):
    run = Run(
        gesturer=GesturerScript(ignore_please_point=ignore, duplicate_everything=duplicate),
        node=NodeScript(perception=list(perception), detection=list(detection)),
        anchored=frozenset({"car"}) if anchored else frozenset(),
    )
    run.task()
    run.run()
    result = only_result(run)
    please = run.sent("PleasePoint")
    assert all(1 <= p.attempt <= 3 and 1 <= p.round <= 3 for p in please)
    assert result.attempts == len(please) <= 9 and result.rounds <= 3
    for observation in run.sent("ObservationResult"):
        assert (observation.failure_reason is None) == observation.success
    assert len(run.sent("ObservationResult")) == len(please)  # one verdict per gesture asked for
    watched = run.of_type(io.ObserveGesture)  # a gesture it watched: the only way to use one
    assert result.used_gesture <= bool(watched) and (not result.used_gesture or run.sent("ShowRequest"))
    if run.stored:  # a model from a gesture: one was watched
        assert result.used_gesture
    if result.outcome == "succeeded":
        assert result.picked_body_handle == "body-7"
    if result.used_gesture:
        assert run.sent()[-1].kind == "ConversationEnd"
        assert (run.sent()[-1].outcome == "anchored") == bool(run.stored)
    assert run.state.phase is Phase.IDLE and run.state.task is None


def test_gesturer_ending_the_conversation_fails_the_task_after_replanning():
    run = _at_phase(Phase.RELOCATING)
    intents = run.feed(_from_ga(run, ConversationEnd, symbol="car", outcome="failed", reason="object not found"))
    assert isinstance(intents[0], io.CancelMotion)
    results = [i.result for i in intents if isinstance(i, io.SendTaskResult)]
    assert len(results) == 1 and results[0].outcome == "failed" and "object not found" in results[0].reason
    assert not any(isinstance(i, io.SendLink) for i in intents)  # nobody answers a ConversationEnd


def test_protocol_errors_are_never_answered_and_show_requests_are_refused():
    run = _at_phase(Phase.WAITING_READY)
    error = _from_ga(run, ProtocolError, code="out_of_order", detail="test")
    assert [i for i in run.feed(error) if not isinstance(i, io.LogLine)] == []
    request = _from_ga(run, ShowRequest, conversation_id="ga-conv", symbol="car")
    replies = [i.message for i in run.feed(request) if isinstance(i, io.SendLink)]
    assert [(r.kind, r.accepted, r.reason, r.header.conversation_id) for r in replies] == [
        ("ShowReply", False, "unknown_symbol", "ga-conv")
    ]
    assert run.state.phase is Phase.WAITING_READY


def test_repeated_task_id_is_not_run_twice_but_a_new_operator_process_is_heard():
    run = Run()
    run.task(task_id="t1")
    run.run()
    run.task(task_id="t1")  # the same request again
    run.operator_seq = 0  # a new `anchoring task` process starts its seq at 0
    run.task(task_id="t2", delay_s=1.0)
    run.run(until_results=2)
    assert [(r.task_id, r.outcome) for r in run.results] == [("t1", "succeeded"), ("t2", "succeeded")]


def test_restarted_gesturer_is_heard_again_with_seq_from_zero():
    run = Run()
    run.task(task_id="first")
    run.run()
    assert run.state.seq_of(GA) is not None
    run.feed(io.PeerLost(GA))
    run.feed(io.PeerPresent(GA, frozenset({"car"})))
    run.gesturer.seq = 0
    run.state = replace(run.state, anchored_symbols=frozenset())  # forget the model: ask again
    run.task(task_id="second")
    run.run(until_results=2)
    assert run.results[1].outcome == "succeeded" and run.results[1].used_gesture


def test_pick_failure_after_fallback_uses_the_new_model():
    run = Run(anchored=frozenset({"car"}), node=NodeScript(detection=[False], pick=[False]))
    run.task()
    run.run()
    result = only_result(run)
    assert result.outcome == "succeeded" and kinds(run).count("ShowRequest") == 1
    assert len(run.of_type(io.DetectByModel)) == 2  # the failed one, then the new model after the pick failed


def test_used_gesture_means_a_gesture_was_watched_not_only_asked_for():
    """Accepted, but the gesturer never points (no GestureStart in any attempt): the task fails
    with used_gesture false; an arm that moved while the observer watched sets it (P-9.3)."""
    never = {(r, a) for r in range(1, 4) for a in range(1, 4)}
    run = Run(gesturer=GesturerScript(ignore_please_point=never))
    run.task()
    run.run()
    result = only_result(run)
    assert run.sent("ShowRequest") and run.sent("PleasePoint")
    assert (result.outcome, result.used_gesture) == ("failed", False)
    run = Run(gesturer=GesturerScript(no_pointing_done={(1, 1)}))  # GestureStart, arm never held
    run.task()
    run.run()
    result = only_result(run)
    assert result.outcome == "succeeded" and result.used_gesture  # the second attempt was watched


def test_a_deadline_in_a_dialogue_phase_without_its_conversation_ends_the_task():
    # A state the policy never makes itself (a dialogue phase, no conversation): its deadline
    # still ends the task with a reason instead of leaving it waiting for ever.
    run = _at_phase(Phase.WAITING_READY)
    run.state = replace(run.state, conversation=None)
    assert run.state.deadline_ns is not None
    run.now_ns = run.state.deadline_ns
    run.feed(io.TimerFired())
    result = only_result(run)
    assert result.outcome == "failed" and "without an open dialogue" in result.reason
    assert run.state.task is None


def test_a_round_that_never_saw_the_arm_is_not_planned_from_again():
    """Its spot goes with the next rounds' PlanObservation; a round that saw the arm (an
    ambiguous pick) does not (multi-task seeds 8 and 9: one pose, three rounds, no arm seen)."""
    run = Run(node=NodeScript(perception=["no_gesture_seen"] * 3 + ["ambiguous", "no_gesture_seen", "no_gesture_seen"]))
    run.task()
    run.run()
    plans = run.of_type(io.PlanObservation)
    assert [p.round for p in plans] == [1, 2, 3]
    round_1 = io.UnseenSpot((0.5, 0.0), (-1.0, 0.0))
    assert [p.unseen_from for p in plans] == [(), (round_1,), (round_1,)]
    assert only_result(run).outcome == "succeeded"


def test_after_an_ambiguous_attempt_the_round_s_next_gestures_must_be_decisive():
    """ObserveGesture.after_ambiguous: set from the attempt after an ambiguous one to the end
    of its round (the same pointing pose), cleared for the next round (mixed seed 94)."""
    run = Run(node=NodeScript(perception=["no_gesture_seen", "ambiguous", "ambiguous", "no_gesture_seen", True]))
    run.task()
    run.run()
    observed = [(o.round, o.attempt, o.after_ambiguous) for o in run.of_type(io.ObserveGesture)]
    assert observed == [(1, 1, False), (1, 2, False), (1, 3, True), (2, 1, False), (2, 2, False)]
    assert only_result(run).outcome == "succeeded"
