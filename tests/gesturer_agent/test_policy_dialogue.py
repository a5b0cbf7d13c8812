"""The gesturer's dialogue policy against scripted observers (docs/protocol.md Section 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.gesturer.ik import angle_to_target_rad
from agents.gesturer.policy import NS_PER_S
from agents.gesturer.policy_types import (
    ConversationClosed,
    LinkReceived,
    LogLine,
    MoveArm,
    PeerLost,
    Phase,
    ShutdownRequested,
    Sighting,
    StopMotion,
    TurnInPlace,
    WorldBack,
    WorldLost,
)
from protocol.messages import (
    ConversationEnd,
    ObservationResult,
    PleasePoint,
    ProtocolError,
    Replan,
    ShowRequest,
)
from tests.gesturer_agent.harness import GA, OA, OBJECTS_XYZ_M, Harness, config


def ready(h: Harness, symbol: str = "car") -> None:
    h.say(ShowRequest, symbol=symbol)
    h.advance(20.0)
    assert h.kinds()[-1] == "ReadyToPoint", h.kinds()


def point(h: Harness, round_: int, attempt: int, success: bool) -> None:
    h.say(PleasePoint, round=round_, attempt=attempt)
    h.advance(15.0)
    h.say(
        ObservationResult,
        round=round_,
        attempt=attempt,
        success=success,
        failure_reason=None if success else "ambiguous",
    )
    h.advance(1.0)


def test_happy_path_p5_2_to_p5_9():
    h = Harness()
    h.say(ShowRequest, symbol="car")
    h.advance(20.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"]
    reply, ready_msg = h.sent[0][1], h.sent[1][1]
    assert reply.accepted and reply.header.conversation_id == "c1"
    assert reply.header.stamp_ns <= 10 * NS_PER_S  # P-5.2
    assert ready_msg.round == 1 and ready_msg.predicted_success == pytest.approx(0.8)
    # target (2, 0.6) is to the left of the GA standing at (1, 0.1) facing yaw 0.3 rad
    assert ready_msg.arm == "left"
    assert [c.purpose for c in h.locates] == ["find", "confirm"]

    h.say(PleasePoint, round=1, attempt=1)
    assert h.kinds()[-1] == "GestureStart"  # P-5.5: at once
    start = h.last("GestureStart")
    assert (start.round, start.attempt, start.arm, start.symbol) == (1, 1, "left", "car")
    raise_cmd = h.of_type(MoveArm)[0]
    assert raise_cmd.purpose == "point"
    # the commanded joints point the arm axis through the target, from where the GA stood
    arm = h.policy.config.body.arm(raise_cmd.arm)
    assert angle_to_target_rad(arm, h.base, raise_cmd.positions_rad, OBJECTS_XYZ_M[0]) < 1e-9

    h.advance(15.0)
    done = h.last("PointingDone")
    held_s = (done.header.stamp_ns - start.header.stamp_ns) / NS_PER_S
    assert held_s == pytest.approx(raise_cmd.duration_s + h.policy.config.hold_s)
    assert [m.purpose for m in h.of_type(MoveArm)] == ["point", "retract"]
    assert h.state.phase is Phase.READY and not h.state.arm_out

    h.say(ObservationResult, round=1, attempt=1, success=True)
    h.say(ConversationEnd, symbol="car", outcome="anchored")
    assert h.state.phase is Phase.IDLE and h.state.conversation is None
    assert h.of_type(ConversationClosed)[-1].outcome == "anchored"
    assert h.kinds() == ["ShowReply", "ReadyToPoint", "GestureStart", "PointingDone"]
    assert not any(isinstance(m, ProtocolError) for _, m in h.sent)


def test_unknown_symbol_is_refused_p5_2():
    h = Harness()
    h.say(ShowRequest, symbol="zebra")
    assert h.kinds() == ["ShowReply"]
    reply = h.sent[0][1]
    assert not reply.accepted and reply.reason == "unknown_symbol" and reply.symbol == "zebra"
    assert h.state.phase is Phase.IDLE and not h.locates


def test_busy_while_another_conversation_is_open_p5_2_p5_14():
    h = Harness()
    ready(h)
    h.say(ShowRequest, symbol="cup", sender="observer2", conversation_id="x7")
    receiver, reply = h.sent[-1]
    assert receiver == "observer2" and reply.reason == "busy" and reply.header.conversation_id == "x7"
    assert h.state.conversation.peer_id == OA  # the open conversation goes on
    point(h, 1, 1, True)
    assert h.kinds(OA).count("PointingDone") == 1


def test_not_in_view_accepts_in_time_then_searches_and_ends_not_found_p5_2_p5_3():
    h = Harness(locate=lambda intent, n: None)
    h.say(ShowRequest, symbol="car")
    h.advance(120.0)
    reply, end = h.sent[0][1], h.sent[-1][1]
    assert h.kinds() == ["ShowReply", "ConversationEnd"] and reply.accepted
    assert reply.header.stamp_ns <= 10 * NS_PER_S  # accepted within P-5.2's 10 s, before searching
    assert end.outcome == "failed" and end.reason.startswith("not_found")
    turns = h.of_type(TurnInPlace)
    assert len(turns) >= 6  # a full circle with the camera's field of view (61 deg) needs 8 views
    assert h.state.phase is Phase.IDLE


def test_found_after_a_search_turn_is_accepted():
    h = Harness(locate=lambda intent, n: None if n <= 2 else Sighting(OBJECTS_XYZ_M, 0))
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"] and h.sent[0][1].accepted
    assert [c.purpose for c in h.locates] == ["find", "search", "search", "confirm"]


def test_three_failed_observations_then_replan_p5_7_p5_8():
    h = Harness()
    ready(h)
    first_pose = h.state.conversation.base
    for attempt in (1, 2, 3):
        point(h, 1, attempt, False)
    assert h.kinds().count("GestureStart") == 3
    h.say(Replan, round=2)
    h.advance(20.0)
    assert h.kinds()[-1] == "ReadyToPoint" and h.last("ReadyToPoint").round == 2
    assert h.plan_calls[-1].round == 2 and first_pose in h.plan_calls[-1].avoid
    point(h, 2, 1, True)
    start = h.last("GestureStart")
    assert (start.round, start.attempt) == (2, 1)
    assert not any(isinstance(m, ProtocolError) for _, m in h.sent)


def test_duplicates_and_stale_messages_are_ignored_p5_11():
    h = Harness()
    ready(h)
    please = h.observer_message(PleasePoint, round=1, attempt=1)
    h.feed(LinkReceived(please))
    h.advance(15.0)
    sent_before = list(h.sent)
    h.feed(LinkReceived(please))  # exact duplicate (same seq)
    h.say(PleasePoint, round=1, attempt=1)  # new seq, old attempt
    h.say(PleasePoint, round=1, attempt=1, conversation_id="old-conv")  # other conversation
    h.say(ObservationResult, round=1, attempt=1, success=False, failure_reason="ambiguous")
    h.say(ObservationResult, round=1, attempt=1, success=True)  # second result for the same attempt
    h.say(Replan, round=1)  # not newer than the current round
    assert h.sent == sent_before  # nothing acted on twice, nothing answered
    assert h.state.conversation.last_success is False
    h.say(PleasePoint, round=1, attempt=2)
    assert h.kinds()[-1] == "GestureStart"


def test_repeated_show_request_of_the_open_conversation_is_answered_again_p5_2():
    h = Harness()
    h.say(ShowRequest, symbol="car")
    h.say(ShowRequest, symbol="car")  # before the reply: the one reply answers both
    h.advance(1.0)
    assert h.kinds() == ["ShowReply"]
    h.say(ShowRequest, symbol="car")  # after it: the reply is repeated
    assert h.kinds() == ["ShowReply", "ShowReply"] and all(m.accepted for _, m in h.sent)
    h.advance(20.0)
    assert h.kinds()[-1] == "ReadyToPoint" and len(h.plan_calls) == 1


def test_out_of_order_answered_and_conversation_goes_on_p5_12():
    h = Harness()
    h.say(ShowRequest, symbol="car")
    h.say(PleasePoint, round=1, attempt=1)  # before ReadyToPoint
    receiver, error = h.sent[-1]
    assert receiver == OA and error.kind == "ProtocolError" and error.code == "out_of_order"
    assert error.in_reply_to_schema == "anchoring.PleasePoint" and error.header.conversation_id == "c1"
    h.advance(20.0)
    assert h.kinds()[-1] == "ReadyToPoint"
    h.say(ObservationResult, round=1, attempt=1, success=True)  # before any PointingDone
    assert h.sent[-1][1].code == "out_of_order"
    h.say(PleasePoint, round=1, attempt=2)  # skips attempt 1
    assert h.sent[-1][1].code == "out_of_order"
    h.say(Replan, round=3)  # skips round 2
    assert h.sent[-1][1].code == "out_of_order"
    point(h, 1, 1, True)
    assert "PointingDone" in h.kinds()
    first_error = next(m for _, m in h.sent if m.kind == "ProtocolError")
    assert first_error.in_reply_to_seq == 1  # the PleasePoint, the observer's second message


def test_protocol_error_is_never_answered_p7_3():
    h = Harness()
    ready(h)
    n = len(h.sent)
    h.say(ProtocolError, code="invalid", detail="x")
    assert len(h.sent) == n


def test_please_point_deadline_aborts_p5_10():
    h = Harness()
    ready(h)
    ready_ns = h.last("ReadyToPoint").header.stamp_ns
    h.advance(899.0 - (h.now_ns - ready_ns) / NS_PER_S)
    assert h.state.phase is Phase.READY
    h.advance(2.0)
    end = h.sent[-1][1]
    assert end.kind == "ConversationEnd" and end.outcome == "aborted" and "PleasePoint" in end.reason
    assert 900 * NS_PER_S < end.header.stamp_ns - ready_ns <= 901 * NS_PER_S
    assert h.state.phase is Phase.IDLE


def test_observation_result_deadline_aborts_and_retracts_p5_10():
    h = Harness()
    ready(h)
    h.say(PleasePoint, round=1, attempt=1)
    h.advance(200.0)
    end = h.sent[-1][1]
    done = h.last("PointingDone")
    assert end.outcome == "aborted" and "ObservationResult" in end.reason
    assert (end.header.stamp_ns - done.header.stamp_ns) / NS_PER_S == pytest.approx(60.0, abs=1e-6)
    assert not h.state.arm_out


def test_peer_lost_mid_gesture_p5_13():
    h = Harness()
    ready(h)
    h.say(PleasePoint, round=1, attempt=1)
    h.advance(2.5)
    assert h.state.phase is Phase.HOLDING and h.state.arm_out
    n = len(h.sent)
    h.feed(PeerLost(OA))
    assert len(h.sent) == n  # nothing sent to the lost peer
    assert h.of_type(MoveArm)[-1].purpose == "retract"
    assert h.of_type(ConversationClosed)[-1].outcome == "aborted"
    assert h.state.phase is Phase.IDLE
    h.advance(5.0)
    assert len(h.sent) == n and not h.state.arm_out
    # a restarted observer (seq from 0 again) is served
    h.say(ShowRequest, symbol="cup", conversation_id="c2", seq=0)
    assert h.state.phase is Phase.LOCATING and h.state.conversation.conversation_id == "c2"


def test_world_lost_mid_gesture_ends_the_conversation_and_once_back_stops_and_rests_p4_17():
    """P-3.4, P-4.17: the world's token goes mid-gesture (a router restarted): the dialogue ends
    aborted, told to the peer; the stop and the retract sent meanwhile may be lost, so once the
    world is back the base is stopped and the pointing arm sent to rest again, once."""
    h = Harness()
    ready(h)
    h.say(PleasePoint, round=1, attempt=1)
    h.advance(2.5)
    assert h.state.phase is Phase.HOLDING and h.state.arm_out
    arm = h.of_type(MoveArm)[-1].arm
    h.feed(WorldLost())
    end = h.sent[-1][1]
    assert end.kind == "ConversationEnd" and end.outcome == "aborted" and "world_lost" in end.reason
    assert h.state.phase is Phase.IDLE and h.state.resync
    h.advance(5.0)  # the retract watchdog: the arm is taken as at rest, whatever the world did
    assert not h.state.arm_out
    stops, moves = len(h.of_type(StopMotion)), len(h.of_type(MoveArm))
    h.feed(WorldBack())
    assert len(h.of_type(StopMotion)) == stops + 1
    (rest,) = h.of_type(MoveArm)[moves:]
    assert rest.purpose == "retract" and rest.arm == arm and rest.duration_s > 0
    assert not h.state.resync and h.state.retract_id == rest.command_id
    h.feed(WorldBack())  # nothing more to make sure of
    assert len(h.of_type(StopMotion)) == stops + 1 and len(h.of_type(MoveArm)) == moves + 1


def test_world_lost_while_idle_stops_the_base_once_back():
    """The MotionState that says the base arrived may be lost with the world: a stop once it
    is back gives the node a command whose end it sees; the arm at rest is left alone."""
    h = Harness()
    h.feed(WorldLost())
    assert h.state.resync and not h.sent
    h.feed(WorldBack())
    assert len(h.of_type(StopMotion)) == 1 and not h.of_type(MoveArm) and not h.state.resync


def test_peer_ends_conversation_while_driving_stops_the_base():
    h = Harness()
    h.say(ShowRequest, symbol="car")
    h.advance(2.0)
    assert h.state.phase is Phase.DRIVING
    h.say(ConversationEnd, symbol="car", outcome="aborted", reason="task cancelled")
    assert h.of_type(StopMotion) and h.state.phase is Phase.IDLE
    assert h.kinds() == ["ShowReply"]


def test_next_attempt_during_retract_waits_for_the_arm():
    h = Harness()
    ready(h)
    h.say(PleasePoint, round=1, attempt=1)
    # run just past PointingDone: the arm is retracting
    while "PointingDone" not in h.kinds():
        h.advance(0.1)
    assert h.state.phase is Phase.RETRACTING
    h.say(ObservationResult, round=1, attempt=1, success=False, failure_reason="no_gesture_seen")
    h.say(PleasePoint, round=1, attempt=2)
    assert h.kinds().count("GestureStart") == 1
    retract = h.of_type(MoveArm)[-1]
    h.advance(retract.duration_s + 0.01)
    assert h.kinds().count("GestureStart") == 2 and h.last("GestureStart").attempt == 2


def test_shutdown_ends_open_conversation_and_refuses_new_ones():
    h = Harness()
    ready(h)
    h.feed(ShutdownRequested())
    assert h.sent[-1][1].kind == "ConversationEnd" and h.sent[-1][1].outcome == "aborted"
    h.say(ShowRequest, symbol="car", conversation_id="c9")
    assert h.sent[-1][1].reason == "shutting_down"


def test_target_moved_at_pointing_pose_triggers_replan():
    moved = OBJECTS_XYZ_M.copy()
    moved[0] += [0.5, 0.0, 0.0]
    h = Harness(locate=lambda intent, n: Sighting(OBJECTS_XYZ_M if n == 1 else moved, 0))
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert len(h.plan_calls) == 2
    assert np.allclose(h.plan_calls[1].sighting.target_xyz_m, moved[0])
    assert h.kinds() == ["ShowReply", "ReadyToPoint"]


def test_a_confirm_that_falls_on_another_seen_object_keeps_the_earlier_sighting():
    """At the pointing pose the detector's best proposal lies on the object beside the target
    (as the block model once fired on the car): objects stand still, so it points at the
    target where it was first seen instead of re-planning towards the other object."""
    confused = OBJECTS_XYZ_M.copy()
    confused[0] = OBJECTS_XYZ_M[1] + [0.02, 0.0, 0.0]  # "the target" now on object 1
    h = Harness(locate=lambda intent, n: Sighting(OBJECTS_XYZ_M if n == 1 else confused, 0))
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert len(h.plan_calls) == 1
    assert h.kinds() == ["ShowReply", "ReadyToPoint"]
    assert np.allclose(h.state.conversation.sighting.target_xyz_m, OBJECTS_XYZ_M[0])


def test_no_sighting_at_pointing_pose_gives_up_after_replans_p5_3():
    """Seen in this conversation, not confirmed from 1 + max_replans_per_round pointing
    poses: it gives up (the object cannot have left during the conversation)."""
    h = Harness(locate=lambda intent, n: Sighting(OBJECTS_XYZ_M, 0) if intent.purpose == "find" else None)
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    end = h.sent[-1][1]
    assert end.kind == "ConversationEnd" and end.outcome == "failed" and "not confirmed" in end.reason
    assert len(h.plan_calls) == 1 + h.policy.config.max_replans_per_round
    assert not h.of_type(TurnInPlace)


def _served_before(locate) -> Harness:
    """A harness whose first conversation found the car (OBJECTS_XYZ_M[0]) and anchored it;
    its later looks answer ``locate(intent, h)``."""
    first = {"done": False}
    h = Harness(locate=lambda intent, n: Sighting(OBJECTS_XYZ_M, 0) if not first["done"] else locate(intent, h))
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    h.say(ConversationEnd, symbol="car", outcome="anchored")
    h.advance(1.0)
    first["done"] = True
    return h


def _logged(h: Harness, text: str) -> int | None:
    """Index in ``h.intents`` of the first log line containing ``text``."""
    return next((i for i, (_, x) in enumerate(h.intents) if isinstance(x, LogLine) and text in x.text), None)


def test_a_place_from_an_earlier_request_not_confirmed_is_forgotten_and_searched_p5_3():
    """A later request plans on where an earlier one saw the car (the experimenter may have
    moved it since). Not confirmed from 1 + max_replans_per_round pointing poses, that place
    is forgotten and the room searched (this harness has no map: the circle only); found
    nowhere, the conversation ends failed with a ``not_found`` reason."""
    h = _served_before(lambda intent, h: None)
    start = len(h.intents)
    h.say(ShowRequest, symbol="car", conversation_id="c2")
    h.advance(90.0)
    end = h.sent[-1][1]
    assert end.kind == "ConversationEnd" and end.outcome == "failed" and end.reason.startswith("not_found")
    tries = 1 + h.policy.config.max_replans_per_round
    forgot = _logged(h, f"from {tries} pointing poses: forgotten there; searching")
    assert forgot is not None and forgot > start
    turns = [i for i, (_, x) in enumerate(h.intents) if isinstance(x, TurnInPlace) and i > start]
    assert turns and min(turns) > forgot, "a search turn before the place was given up"


def test_a_target_moved_since_an_earlier_request_is_found_by_the_search_after_its_replans():
    """Multi-task seed 2, task 4: the memory held the duck where a task before had seen it;
    the shuffle had moved it next to the GA. Not confirmed from three pointing poses, the
    remembered place is forgotten and the search finds the duck and points at it (before:
    the GA gave up)."""
    from agents.gesturer.policy_types import PlanComputed, PlannedPose
    from protocol.messages.geometry import PlanarPose

    moved = np.array([[-1.0, 0.3, 0.05]])
    searched = {"found": False}

    def locate(intent, h):
        bearing = math.atan2(moved[0, 1] - h.base.y_m, moved[0, 0] - h.base.x_m)
        if intent.purpose == "search" and math.cos(h.base.yaw_rad - bearing) > 0.9:
            searched["found"] = True
        return Sighting(moved, 0) if searched["found"] else None  # the confirm sees it too, then

    def facing_the_target(intent):  # the plan's pose at the harness's goal, facing the target
        x_m, y_m = intent.sighting.target_xyz_m[:2]
        goal = PlanarPose(x_m=1.0, y_m=0.1, yaw_rad=math.atan2(y_m - 0.1, x_m - 1.0))
        return PlanComputed(intent.request_id, PlannedPose(((goal.x_m, goal.y_m),), goal, 0.8, 12.0))

    h = _served_before(locate)
    h.plan_answer = facing_the_target
    h.say(ShowRequest, symbol="car", conversation_id="c2")
    h.advance(90.0)
    assert h.kinds()[-1] == "ReadyToPoint", h.kinds()
    assert np.allclose(h.plan_calls[-1].sighting.target_xyz_m, moved[0])


def test_bad_config_is_refused():
    from agents.gesturer.policy import GesturerPolicy
    from agents.gesturer.policy_types import DialogueTimeouts

    with pytest.raises(ValueError, match="hold_s"):
        GesturerPolicy(config(hold_s=70.0))
    with pytest.raises(ValueError, match="show_reply_budget_s"):
        GesturerPolicy(config(timeouts=DialogueTimeouts(show_reply_budget_s=20.0)))
    assert math.isfinite(config().hold_s) and GA == "gesturer"


def test_unreachable_target_at_the_pointing_pose_is_reported_p5_3():
    from agents.gesturer.policy_types import PlanComputed, PlannedPose
    from protocol.messages.geometry import PlanarPose

    h = Harness()
    facing_away = PlanarPose(x_m=1.0, y_m=0.1, yaw_rad=math.pi)  # the target (2, 0.6) is behind this pose
    h.plan_answer = lambda intent: PlanComputed(intent.request_id, PlannedPose(((1.0, 0.1),), facing_away, 0.8, 12.0))
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    end = h.sent[-1][1]
    assert end.kind == "ConversationEnd" and end.outcome == "failed" and "unreachable" in end.reason
    assert "ReadyToPoint" not in h.kinds()
    assert all(facing_away in call.avoid for call in h.plan_calls[1:])  # it does not plan the same pose again


def test_preparation_that_never_ends_fails_by_the_ready_deadline_p5_3_p5_10():
    from agents.gesturer.policy_types import Drive

    class LostMotion(Harness):
        def _execute(self, intent):
            if not isinstance(intent, Drive):  # the world never reports the path's end
                super()._execute(intent)

    h = LostMotion()
    h.say(ShowRequest, symbol="car")
    h.advance(899.0)
    assert h.state.phase is Phase.DRIVING and h.kinds() == ["ShowReply"]
    h.advance(2.0)
    end = h.sent[-1][1]
    assert end.kind == "ConversationEnd" and end.outcome == "failed" and "ReadyToPoint" in end.reason
    assert h.of_type(StopMotion) and h.state.phase is Phase.IDLE
    accepted_ns = h.sent[0][1].header.stamp_ns
    assert end.header.stamp_ns - accepted_ns > 900 * NS_PER_S
