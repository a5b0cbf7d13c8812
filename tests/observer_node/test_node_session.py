"""The observer node on a MemoryBus with the world node and a scripted gesturer (all
lockstep participants): the first pick-up of ``car`` goes through the gesture dialogue, the
anchor store survives a restart, and after a shuffle a second pick-up with no gesturer
present finds the car by its stored model. What was picked is judged from truth only."""

from __future__ import annotations

import math
from dataclasses import replace

from agents.observer.anchor_store import AnchorStore
from protocol.bus import poll_until
from protocol.messages import AgentInfo, Header, InfoRequest, PlanSummary
from protocol.messages.foxglove import Grid, PointCloud, SceneUpdate
from recordings.evaluate import evaluate_recording
from recordings.reader import read_recording

from .harness import Session, resources


def _info(session) -> AgentInfo:
    replies = session.operator.request(
        session.operator.keys.info("observer"), InfoRequest(header=Header(sender="operator", seq=0, stamp_ns=0)), 10.0
    )
    assert len(replies) == 1 and isinstance(replies[0].message, AgentInfo), replies
    return replies[0].message


def test_gesture_then_stored_model_after_restart_and_shuffle(tmp_path):
    """The session is recorded, and `anchoring evaluate` re-runs its perception decisions (the
    gesture of the first task, the detection of the second) to the very same results."""
    store_path = tmp_path / "anchors.json"
    recording = tmp_path / "session.mcap"
    with Session(store_path, record_to=recording) as session:
        viz = session.operator.subscribe(session.operator.keys.viz_all("observer"), capacity=4096)
        assert _info(session).symbols == []

        first = session.task("first")
        assert first.outcome == "succeeded", first
        assert first.used_gesture and first.attempts >= 1 and first.rounds >= 1
        assert 0.0 < first.sim_time_s < 600.0
        assert session.carried_symbol() == "car"  # from truth
        assert _info(session).symbols == ["car"]
        kinds = {type(s.decode("viz")).__name__ for s in viz.drain()}
        assert {Grid.__name__, PlanSummary.__name__, PointCloud.__name__, SceneUpdate.__name__} <= kinds

        # the dialogue as the gesturer saw it: one conversation, ended as anchored
        kinds_to_gesturer = [type(m).__name__ for m in session.gesturer.received]
        assert kinds_to_gesturer[0] == "ShowRequest" and kinds_to_gesturer[-1] == "ConversationEnd"
        assert session.gesturer.received[-1].outcome == "anchored"

        # the gesturer leaves; the observer is restarted and still knows the car
        session.restart_observer_alone()
        assert AnchorStore.open(store_path, "observer").symbols() == ["car"]
        assert poll_until(lambda: _info(session).symbols == ["car"], 10.0)

        # The experimenter puts the car (it rides on the observer's tray) somewhere else. The
        # place is chosen so that the way there does not pass an object the restarted observer
        # cannot see: its camera is blind within about 1 m (docs/observer.md, "Limits"), and
        # the duck stands 0.7 m in front of it after the first pick.
        before = session.world.world.object_pose("car")
        moved = session.move_object("car", 0.4, -1.6, 1.0)
        after = session.world.world.object_pose("car")
        assert math.dist((before.x_m, before.y_m), (after.x_m, after.y_m)) > 0.5
        assert session.carried_symbol(after_ns=moved.header.stamp_ns) is None

        second = session.task("second")
        assert second.outcome == "succeeded", second
        assert not second.used_gesture and second.attempts == 0
        assert session.carried_symbol() == "car"  # from truth
        records = AnchorStore.open(store_path, "observer").models("car")
        # one stored model, matched by this task: once, or more when the way to the pick needed
        # another look (how many depends on the positioning noise at the tick the task came)
        assert len(records) == 1 and records[0].match_count >= 1 and records[0].anchored_from == "gesturer"

    report = evaluate_recording(read_recording(recording))
    assert report["mode"] == "frames"
    rows = report["gestures"] + report["detections"]
    assert [r["recorded"]["outcome"] for r in report["gestures"]] == ["success"]
    assert report["detections"] and report["detections"][-1]["recorded"]["outcome"] == "found"  # after turning
    for row in rows:  # the same computation, not just a close one
        assert row["re_run"]["outcome"] == row["recorded"]["outcome"], row
        assert row["re_run"]["selected_xy_m"] == row["recorded"]["selected_xy_m"], row
    assert report["same_decisions"] and report["identical"] == len(rows)


def test_a_restarted_observer_given_a_task_at_once_waits_for_its_first_pose(tmp_path):
    """The world sends positioning at 10 Hz and ticks at 20 Hz: an observer restarted at one
    tick may have its next task before its first pose. It waits for the pose (node.py,
    FIRST_POSE_WAIT_S) and the stored model finds the car; before, the scan ended at once with
    "no positioning pose of the observer" and the task went to the gesturer, who had left."""
    with Session(tmp_path / "anchors.json") as session:
        assert session.task("first").outcome == "succeeded"
        session.restart_observer_alone()
        assert poll_until(lambda: _info(session).symbols == ["car"], 10.0)
        logs = session.operator.subscribe(session.operator.keys.log("observer"), capacity=10_000)
        session.move_object("car", 0.4, -1.6, 1.0)
        second = session.task("second")  # at the tick of the move: no tick has passed since the restart
        texts = [str(s.decode("log").message) for s in logs.drain()]
        assert any("waiting for the first positioning pose" in t for t in texts), "the pose was there: no test"
        assert second.outcome == "succeeded" and not second.used_gesture, second
        assert session.carried_symbol() == "car"


def test_task_for_an_unknown_symbol_without_gesturer_fails_cleanly(tmp_path):
    with Session(tmp_path / "anchors.json", with_gesturer=False) as session:
        result = session.task("lonely", "teddy", timeout_s=120.0)
        assert result.outcome == "failed" and not result.used_gesture  # asked for one, none came
        assert session.carried_symbol() is None


def test_looks_again_when_what_it_saw_changes_the_first_leg(tmp_path):
    """With the GA here, the plan made from the start view leads west; the look that way
    changes it to a way north past the block, which no view had shown yet. Without a second
    look the drive ran into the block and all three rounds failed on it (measured)."""
    with Session(tmp_path / "anchors.json", pointing_pose=(-0.658, 0.239, -0.35)) as session:
        result = session.task("first")
    assert result.outcome == "succeeded", result
    assert (result.rounds, result.attempts) == (1, 1), result


def test_backs_away_from_what_blocked_it_and_plans_again(tmp_path):
    """The experimenter puts the block 0.5 m in front of the observer's start, on its way to
    the observation pose and inside the camera's near blind zone, so no look shows it and the
    drive runs into it. Touching it, every move may sweep a corner into it: the observer backs
    up (FollowPath reverse), remembers the block where the world's contact point says, plans
    round it (never to a pose nearer to it: planning.grid.free_start), and the round goes on
    (before: three rounds failed)."""
    one_look = replace(resources(), params=replace(resources().params, max_looks=1))
    with Session(
        tmp_path / "anchors.json", pointing_pose=(-0.658, 0.239, -0.35), observer_resources=one_look
    ) as session:
        logs = session.operator.subscribe(session.operator.keys.log("observer"), capacity=10_000)
        session.move_object("block", 1.5, -1.0, 0.3)
        result = session.task("first")
        texts = [str(s.decode("log").message) for s in logs.drain()]
    assert any("blocked at" in t for t in texts), "the drive was not blocked: the test no longer provokes a contact"
    assert any("backing" in t for t in texts)
    assert result.outcome == "succeeded", result
    assert result.rounds == 1, result
