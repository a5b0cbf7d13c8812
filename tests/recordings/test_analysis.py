"""`anchoring analyze` and `anchoring evaluate` on one real multi-process session (run once
for the module), and evaluate's frames mode on a recording with perception inputs.

The demo's outcome is not asserted: what is asserted is that analyze, from the recording and
truth alone, tells the same story as the session's own summary.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from recordings.analyze import analyze_recording
from recordings.evaluate import evaluate_recording
from recordings.reader import read_recording

REPO = Path(__file__).resolve().parents[2]
ANCHORING = [sys.executable, "-m", "anchoring.cli"]


def _anchoring(*args: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([*ANCHORING, *args], cwd=REPO, capture_output=True, text=True, timeout=timeout_s)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    from anchoring.session import SessionConfig, SessionRunner

    out = tmp_path_factory.mktemp("session")
    lines: list[str] = []
    summary = SessionRunner(
        SessionConfig(
            scenario_path=REPO / "scenarios" / "demo.yaml",
            out_dir=out,
            observer_args=["--store", str(out / "anchors.json")],
        ),
        lines.append,
    ).run()
    assert Path(summary["mcap"]).is_file(), "\n".join(lines)
    assert not summary["crashed"], summary
    return summary


@pytest.fixture(scope="module")
def report(session, tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis")
    return analyze_recording(read_recording(session["mcap"]), out)


def test_analyze_agrees_with_the_session_summary(session, report):
    assert report["recovery"]["complete"]
    pick_tasks = [t for t in report["tasks"] if t["action"] == "pick_up"]
    assert len(pick_tasks) == len(session["tasks"])
    for mine, theirs in zip(pick_tasks, session["tasks"]):
        assert mine["symbol"] == theirs["symbol"]
        assert mine["success"] == theirs["success"]
        assert mine["used_gesture"] == theirs["used_gesture"]
        assert mine["attempts"] == theirs["attempts"]
        assert mine["rounds"] == theirs["rounds"]
        assert mine["sim_time_s"] == pytest.approx(theirs["sim_time_s"])
        assert mine["picked_correct"] == theirs["picked_correct"]
        if theirs["success"]:
            assert mine["picked_symbol"] == theirs["picked_symbol"]
        if mine["used_gesture"]:
            assert mine["conversations"], "a gesture task has its dialogue in the recording"
            assert mine["dialogue_attempts"] == mine["attempts"]
        else:
            assert not mine["conversations"]
    # (the summary's own success also requires clean process exits, which a recording cannot show)
    assert report["success"] == all(t["success"] and t["picked_correct"] for t in session["tasks"])


def test_analyze_reports_times_predictions_distances_and_messages(session, report):
    assert report["session"]["sim_time_s"] > 0 and report["session"]["wall_time_s"] > 0
    anchored = [c for t in report["tasks"] for c in t["conversations"] if c["outcome"] == "anchored"]
    for conversation in anchored:
        assert conversation["sim_time_to_anchor_s"] > 0 and conversation["wall_time_to_anchor_s"] > 0
        assert conversation["anchored_symbol_truth"] is not None  # the selection matched a true object
    for conversation in (c for t in report["tasks"] for c in t["conversations"]):
        for gesture in conversation["observations"]:  # each gesture the observer watched, judged by the true arm
            if gesture["failure_reason"] == "timeout":
                continue  # no PointingDone came
            assert gesture["pointed_symbol_truth"] is not None
            assert 0.0 <= gesture["pointed_angle_deg"] <= gesture["target_angle_deg"] <= 180.0
    planners = {(p["agent"], p["planner"]) for p in report["predictions"]}
    if any(t["used_gesture"] for t in report["tasks"]):
        assert ("gesturer", "pointing") in planners and ("observer", "observation") in planners
    for prediction in report["predictions"]:
        assert 0.0 <= prediction["predicted_success"] <= 1.0
        assert prediction["predicted_t_total_s"] >= 0.0
    assert set(report["distance_m"]) == {"gesturer", "observer"}
    assert all(d >= 0.0 for d in report["distance_m"].values())
    stats = report["messages"]
    assert stats["anchoring/world/clock"]["messages"] > 10
    link = [s for k, s in stats.items() if "/link/" in k]
    assert link and all(s["latency_ms"] is not None for s in link)
    if anchored:
        assert report["dialogue"][0]["kind"] == "ShowRequest"
    names = {Path(f).name for f in report["figures"]}
    assert names == {"sequence.png", "trajectories.png", "overview.png", "predictions.png", "messages.png"}
    for figure in report["figures"]:
        assert Path(figure).stat().st_size > 5_000
    saved = json.loads((Path(report["figures"][0]).parent / "report.json").read_text())
    assert saved["tasks"] == json.loads(json.dumps(report["tasks"]))


def test_the_world_publishes_its_scene_for_foxglove(session):
    recording = read_recording(session["mcap"])
    schemas = {m.key: m.schema_name for m in recording.messages}
    assert schemas.get("anchoring/world/scene") == "foxglove.SceneUpdate"
    assert schemas.get("anchoring/world/tf") == "foxglove.FrameTransforms"
    scene = [m for m in recording.messages if m.key == "anchoring/world/scene"]
    first = json.loads(scene[0].data)
    ids = {e["id"] for e in first["entities"]}
    assert {"workspace", "robot/gesturer", "robot/observer", "object/car"} <= ids
    # stamped in simulation time, like every other message (not the recorder's wall clock)
    assert all(m.publish_time_ns != m.log_time_ns for m in scene)
    result = _anchoring("validate", session["mcap"])
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_pick_whose_truth_event_is_missing_is_told_by_the_truth_states(session, report, tmp_path):
    """Occluders seed 8 (25 Dec 2026): the recording held the truth states either side of the
    pick but not its event, and a right pick was judged wrong."""
    recording = read_recording(session["mcap"])
    events = [m for m in recording.messages if m.key.endswith("/world/truth/events")]
    assert events
    kept = [m for m in recording.messages if m not in events]
    without = analyze_recording(dataclasses.replace(recording, messages=kept), tmp_path)
    picked = [t["picked_symbol"] for t in report["tasks"] if t["action"] == "pick_up"]
    assert picked and all(picked)
    assert [t["picked_symbol"] for t in without["tasks"] if t["action"] == "pick_up"] == picked


def test_analyze_cli_and_a_truncated_copy(session, tmp_path):
    result = _anchoring("analyze", session["mcap"], "--out", str(tmp_path / "full"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "full" / "report.json").is_file()
    full = json.loads((tmp_path / "full" / "report.json").read_text())
    data = Path(session["mcap"]).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    result = _anchoring("analyze", str(cut), "--json", "--no-figures")
    assert result.returncode == 0, result.stderr
    assert "truncated" in result.stderr
    truncated = json.loads(result.stdout)
    assert not truncated["recovery"]["complete"] and truncated["recovery"]["error"]
    assert 0 < truncated["recovery"]["messages"] < full["recovery"]["messages"]
    assert truncated["recovery"]["recovered_bytes"] <= len(data) * 2 // 3


def test_evaluate_on_the_session_reruns_the_observers_perception(session):
    report = evaluate_recording(read_recording(session["mcap"]))
    assert report["mode"] == "frames"  # the observer publishes what each decision ran on
    analysis_gestures = sum(
        len(c["observations"])
        for t in analyze_recording(read_recording(session["mcap"]))["tasks"]
        for c in t["conversations"]
    )
    assert len(report["gestures"]) == analysis_gestures
    for row in report["gestures"]:
        assert row["same_outcome"] and row["same_object"], row
        if row["re_run"]["ray_error_deg"] is not None:
            assert 0.0 <= row["re_run"]["ray_error_deg"] <= 180.0
    assert report["same_decisions"]
    result = _anchoring("evaluate", session["mcap"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert "mode:     frames" in result.stdout


def test_evaluate_without_recorded_frames_reruns_the_selection(session, tmp_path):
    """Older recordings (no PerceptionInput): only the selection step runs again."""
    recording = read_recording(session["mcap"])
    kept = [m for m in recording.messages if not m.key.endswith("/viz/perception/input")]
    assert len(kept) < len(recording.messages)
    report = evaluate_recording(dataclasses.replace(recording, messages=kept))
    assert report["mode"] == "scene"
    rerun = [row for row in report["gestures"] if row["re_run"] is not None]
    assert rerun and all(row["re_run"]["step"] == "selection" for row in rerun)
    # Scene mode selects among the candidates' box centres, not their point means, so a choice
    # near the ambiguity threshold may flip; the anchoring gesture's object must come out again.
    successes = [row for row in rerun if row["recorded"]["outcome"] == "success"]
    assert successes and any(row["same_object"] for row in successes), successes


@pytest.fixture(scope="module")
def perception_recordings(tmp_path_factory):
    from tests.recordings.perception_session import write_perception_session

    out = tmp_path_factory.mktemp("perception")
    decided = write_perception_session(out / "same.mcap")
    write_perception_session(out / "changed.mcap", tamper_gesture_decision="ambiguous")
    aside = write_perception_session(out / "aside.mcap", set_aside_target=True)
    return out, decided, aside


def test_evaluate_reruns_the_whole_perception_on_recorded_frames(perception_recordings):
    out, decided, _ = perception_recordings
    report = evaluate_recording(read_recording(out / "same.mcap"))
    assert report["mode"] == "frames" and report["perception_inputs"] == 2
    [gesture] = report["gestures"]
    assert gesture["recorded"]["outcome"] == decided["gesture"]
    assert gesture["re_run"]["outcome"] == decided["gesture"]
    assert gesture["same_outcome"] and gesture["same_object"]
    if decided["gesture"] == "success":
        assert gesture["re_run"]["selected_symbol_truth"] == "car" and gesture["re_run"]["right_object"]
        assert gesture["re_run"]["ray_error_deg"] < 15.0
        [detection] = report["detections"]
        assert detection["re_run"]["outcome"] == ("found" if decided["detection"] else "not_found")
        assert detection["same_outcome"] and detection["same_object"]
    assert report["same_decisions"]
    result = _anchoring("evaluate", str(out / "same.mcap"), "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["same_decisions"]


def test_evaluate_reports_a_changed_decision(perception_recordings):
    out, _, _ = perception_recordings
    report = evaluate_recording(read_recording(out / "changed.mcap"))
    assert not report["same_decisions"]
    assert report["differing"][0]["recorded"] == "ambiguous"
    result = _anchoring("evaluate", str(out / "changed.mcap"))
    assert result.returncode == 1
    assert "1 differ" in result.stdout


def test_evaluate_passes_over_the_recorded_set_aside_places(perception_recordings):
    """Protocol 1.4: with the car's place set aside the gesture does not anchor the car, and
    the replay, which reads the places from the PerceptionInput, decides the same."""
    out, decided, aside = perception_recordings
    assert decided["gesture"] == "success" and aside["gesture"] != "success"
    report = evaluate_recording(read_recording(out / "aside.mcap"))
    [gesture] = report["gestures"]
    assert gesture["recorded"]["outcome"] == gesture["re_run"]["outcome"] == aside["gesture"]
    assert report["same_decisions"], report["differing"]


def test_scene_viz_updates_only_what_changed():
    from protocol.messages import Header, TruthBody, TruthState
    from world_sim.kinematics import default_gesturer_body, default_observer_body
    from world_sim.scenario import load_scenario
    from world_sim.scene_viz import SceneViz

    scenario = load_scenario(REPO / "scenarios" / "demo.yaml")
    viz = SceneViz(scenario, default_gesturer_body(), default_observer_body())
    gesturer = default_gesturer_body()
    names = list(gesturer.joint_names)
    rest = [gesturer.arm(n.split("_")[0]).rest_joints_rad[0 if n.endswith("yaw") else 1] for n in names]

    def truth(stamp_ns, x_m=0.0, joints=None):
        bodies = [
            TruthBody(handle="robot-gesturer", body_kind="gesturer", x_m=x_m, y_m=0.0, z_m=0.0, yaw_rad=0.0),
            TruthBody(handle="robot-observer", body_kind="observer", x_m=1.0, y_m=1.0, z_m=0.0, yaw_rad=math.pi),
            TruthBody(handle="body-1", body_kind="object", symbol="car", x_m=0.5, y_m=0.0, z_m=0.045, yaw_rad=0.0),
        ]
        return TruthState(
            header=Header(sender="world", seq=0, stamp_ns=stamp_ns),
            bodies=bodies,
            joint_names=names,
            joint_positions_rad=joints or rest,
        )

    scene, tf = viz.update(truth(0))
    assert {e.id for e in scene.entities} == {
        "workspace",
        "object/car",
        "robot/gesturer",
        "robot/observer",
        "arm/gesturer/left",
        "arm/gesturer/right",
    }
    frames = {t.child_frame_id: t.parent_frame_id for t in tf.transforms}
    assert frames == {
        "gesturer/base": "world",
        "observer/base": "world",
        "gesturer/camera": "gesturer/base",
        "observer/camera": "observer/base",
        "gesturer/left_arm": "gesturer/base",
        "gesturer/right_arm": "gesturer/base",
    }
    assert viz.update(truth(50_000_000)) == (None, None)  # nothing moved
    scene, tf = viz.update(truth(100_000_000, x_m=0.2))
    assert scene is None and tf is not None  # a robot moved: only its frames
    raised = [0.0, rest[1], -0.3, 0.4]  # right arm yaw -0.3, pitch 0.4 (below the rest pitch: raised)
    scene, tf = viz.update(truth(150_000_000, x_m=0.2, joints=raised))
    [pointing] = scene.entities
    assert pointing.id == "pointing/gesturer/right"
    end = pointing.lines[0].points[-1]
    assert end.z == pytest.approx(0.0, abs=1e-6)  # the true ray ends on the floor
    scene, _ = viz.update(truth(200_000_000, x_m=0.2))
    assert [d.id for d in scene.deletions] == ["pointing/gesturer/right"] and not scene.entities
    scene, _ = viz.update(truth(1_300_000_000, x_m=0.2))  # a keyframe: everything again
    assert len(scene.entities) == 6
