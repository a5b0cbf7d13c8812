"""End to end: `anchoring demo` runs router, recorder, world, gesturer and observer as OS
processes on loopback, and what it reports is checked against the recording's truth.

Two runs with the same seed must agree message for message on the dialogue: the lockstep
(docs/protocol.md section 4) makes the session independent of the machine's timing.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from recordings.reader import read_recording
from recordings.validate import validate_recording
from tests.proc_tree import alive, children_of

pytestmark = pytest.mark.process

MAX_ATTEMPTS = 3  # one round's limit; the demo scenario should never need a second round
DEMO_TIMEOUT_S = 300


def _run_demo(out_dir: Path) -> tuple[dict, str]:
    summary_path = out_dir / "summary.json"
    result = subprocess.run(
        [sys.executable, "-m", "anchoring.cli", "demo", "--out", str(out_dir), "--summary-json", str(summary_path)],
        capture_output=True,
        text=True,
        timeout=DEMO_TIMEOUT_S,
    )
    output = result.stdout + result.stderr
    assert summary_path.exists(), output
    summary = json.loads(summary_path.read_text())
    assert result.returncode == (0 if summary["success"] else 1), output
    return summary, output


def _picks_from_truth(path: Path) -> list[str]:
    """The symbols the observer picked, in order, from the world's truth events."""
    picks = []
    for message in read_recording(path).messages:
        if message.key.endswith("/world/truth/events"):
            event = json.loads(message.data)
            if event.get("event") == "pick":
                picks.append(event["symbol"])
    return picks


def _dialogue(path: Path) -> list[tuple[str, dict]]:
    """Every link message with its header but ``seq``: a sender's seq also counts its lockstep
    answers to clocks the world re-sends after a wall-clock pause (P-4.10), so it is the one
    field that may differ between runs."""
    messages = []
    for m in read_recording(path).messages:
        if "/link/" in m.key:
            document = json.loads(m.data)
            document["header"].pop("seq")
            messages.append((m.key, document))
    return messages


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    return [_run_demo(tmp_path_factory.mktemp(f"demo{i}")) for i in (1, 2)]


def test_demo_anchors_then_finds_the_car_again_judged_from_truth(two_runs):
    (summary, output), _ = two_runs
    assert summary["success"] is True, output
    assert [t["symbol"] for t in summary["tasks"]] == ["car", "car"]
    first, second = summary["tasks"]
    assert first["used_gesture"] and 1 <= first["attempts"] <= MAX_ATTEMPTS and first["rounds"] == 1
    assert not second["used_gesture"] and second["attempts"] == 0
    assert all(t["success"] and t["picked_correct"] for t in summary["tasks"])
    assert summary["crashed"] == [] and set(summary["exit_codes"].values()) == {0}
    assert summary["wall_time_s"] > 0 and summary["sim_time_s"] >= first["sim_time_s"] + second["sim_time_s"]
    assert "demo SUCCEEDED" in output


def test_the_recording_is_valid_and_agrees_with_the_summary(two_runs):
    (summary, _), _ = two_runs
    recording = read_recording(summary["mcap"])
    assert recording.complete and recording.error is None
    assert validate_recording(recording).ok
    assert _picks_from_truth(Path(summary["mcap"])) == [t["symbol"] for t in summary["tasks"]]


def test_every_channel_of_the_recording_loads_in_foxglove(two_runs):
    """Each channel: message encoding json under a jsonschema schema Foxglove's parser accepts
    (protocol/foxglove_jsonschema.py); undecodable payloads are attachments, not channels."""
    from mcap.reader import make_reader

    from protocol.foxglove_jsonschema import foxglove_problem

    (summary, _), _ = two_runs
    with open(summary["mcap"], "rb") as stream:
        file_summary = make_reader(stream).get_summary()
    channels, schemas = file_summary.channels, file_summary.schemas
    assert len(channels) > 20
    for channel in channels.values():
        schema = schemas[channel.schema_id]
        assert (channel.message_encoding, schema.encoding) == ("json", "jsonschema"), channel.topic
        assert foxglove_problem(json.loads(schema.data), schema.name) is None, (channel.topic, schema.name)
    # the shipped layout shows topics this recording has (docs/foxglove-layout.json)
    from recordings.foxglove_layout import layout_document, layout_topics

    assert layout_topics(layout_document()) <= {channel.topic for channel in channels.values()}


def test_two_runs_with_the_same_seed_have_the_same_dialogue(two_runs):
    (first, _), (second, _) = two_runs
    assert [(t["success"], t["attempts"], t["sim_time_s"]) for t in first["tasks"]] == [
        (t["success"], t["attempts"], t["sim_time_s"]) for t in second["tasks"]
    ]
    one, two = _dialogue(Path(first["mcap"])), _dialogue(Path(second["mcap"]))
    assert len(one) >= 8
    assert one == two  # same senders, conversations, stamps and contents, in the same order


def test_every_message_of_a_1_1_session_is_valid_protocol_1_0(two_runs):
    """P-8.2: what 1.1 agents and the 1.1 world publish in a whole session uses nothing a 1.0
    receiver would reject: each anchoring message validates against protocol/schemas/1.0."""
    import jsonschema

    from protocol.schemas import COMMITTED_SCHEMA_DIR

    (summary, _), _ = two_runs
    validators: dict[str, jsonschema.Draft202012Validator] = {}
    checked = 0
    for message in read_recording(Path(summary["mcap"])).messages:
        if not message.schema_name.startswith("anchoring."):
            continue
        if message.schema_name not in validators:
            path = COMMITTED_SCHEMA_DIR / "1.0" / f"{message.schema_name}.json"
            validators[message.schema_name] = jsonschema.Draft202012Validator(json.loads(path.read_text()))
        errors = [e.message for e in validators[message.schema_name].iter_errors(json.loads(message.data))]
        assert not errors, (message.key, errors)
        checked += 1
    assert checked > 1000 and {"anchoring.Clock", "anchoring.ShowRequest", "anchoring.TaskResult"} <= set(validators)


@pytest.mark.parametrize("stop_signal", ["SIGINT", "SIGTERM"])
def test_ctrl_c_or_sigterm_stops_every_process_and_leaves_a_readable_recording(tmp_path, stop_signal):
    import signal

    from protocol.bus import poll_until

    log_path = tmp_path / "demo.log"
    with open(log_path, "wb") as log:
        demo = subprocess.Popen(
            [sys.executable, "-m", "anchoring.cli", "demo", "--rate", "1", "--out", str(tmp_path)],
            stdout=log,
            stderr=subprocess.STDOUT,
            # as from a terminal, even when the tests run with SIGINT ignored (a background job,
            # `make test &`): an ignored SIGINT is inherited, and Python then never raises Ctrl-C
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
    try:
        assert poll_until(lambda: "ShowRequest" in log_path.read_text(), 120.0), log_path.read_text()
        children = children_of(demo.pid)
        assert len(children) == 5, children  # router, recorder, world, gesturer, observer
        demo.send_signal(getattr(signal, stop_signal))
        assert demo.wait(timeout=60) == 1
    finally:
        if demo.poll() is None:
            demo.kill()
            demo.wait()
    assert not [pid for pid in children if alive(pid)]
    output = log_path.read_text()
    assert "interrupted" in output, output
    (mcap,) = tmp_path.glob("*/*.mcap")
    recording = read_recording(mcap)
    assert recording.complete and any("/link/" in m.key for m in recording.messages)


@pytest.mark.parametrize("seed", [3, 4])
def test_the_demo_succeeds_with_other_seeds(tmp_path, seed):
    """Other positioning noise and another shuffle (seeds that once put an object in the
    observer's blind zone and broke the second task): both tasks still end with the car."""
    scenario = tmp_path / f"demo-seed-{seed}.yaml"
    text = (Path(__file__).resolve().parents[1] / "scenarios" / "demo.yaml").read_text(encoding="utf-8")
    assert "\nseed: 7\n" in text
    scenario.write_text(text.replace("\nseed: 7\n", f"\nseed: {seed}\n"), encoding="utf-8")
    summary_path = tmp_path / "summary.json"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "anchoring.cli",
            "demo",
            "--scenario",
            str(scenario),
            "--out",
            str(tmp_path / "out"),
            "--summary-json",
            str(summary_path),
            "--no-analysis",
        ],
        capture_output=True,
        text=True,
        timeout=DEMO_TIMEOUT_S,
    )
    summary = json.loads(summary_path.read_text())
    assert summary["success"] is True, result.stdout[-3000:]
    assert [t["picked_correct"] for t in summary["tasks"]] == [True, True]
