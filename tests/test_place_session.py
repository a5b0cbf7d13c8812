"""Several tasks in one session, end to end (protocol 1.2, issue 15 item 6): router, recorder,
world, gesturer and observer as OS processes run the demo room with three pick-ups of
different symbols: car, then ball (the observer first puts the car down by itself), a place of
the ball at a point, and a bring of the teddy to another point. Every pick and every put-down
is judged from the recording's truth events, never from what the observer says."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from agents.observer.anchor_store import AnchorStore
from recordings.reader import read_recording

pytestmark = pytest.mark.process

ROOT = Path(__file__).resolve().parents[1]
BALL_AT = (-1.2, -1.4)
TEDDY_AT = (1.3, 0.2)
TIMEOUT_S = 240


def _truth_events(path: Path) -> list[dict]:
    return [json.loads(m.data) for m in read_recording(path).messages if m.key.endswith("/world/truth/events")]


def test_three_pick_ups_with_put_downs_between_are_right_by_truth(tmp_path):
    document = yaml.safe_load((ROOT / "scenarios" / "demo.yaml").read_text(encoding="utf-8"))
    document["name"] = "three-symbols"
    document["tasks"] = [
        {"action": "pick_up", "symbol": "car"},
        {"action": "pick_up", "symbol": "ball"},
        {"action": "place", "at_m": list(BALL_AT)},
        {"action": "bring", "symbol": "teddy", "at_m": list(TEDDY_AT)},
    ]
    scenario = tmp_path / "three.yaml"
    scenario.write_text(yaml.safe_dump(document), encoding="utf-8")
    summary_path = tmp_path / "summary.json"
    result = subprocess.run(
        [sys.executable, "-m", "anchoring.cli", "demo", "--scenario", str(scenario), "--out", str(tmp_path / "out")]
        + ["--no-analysis", "--summary-json", str(summary_path)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    output = result.stdout + result.stderr
    assert summary_path.exists(), output
    summary = json.loads(summary_path.read_text())
    assert summary["success"] and result.returncode == 0, output
    assert [t["action"] for t in summary["tasks"]] == ["pick_up", "pick_up", "place", "bring"]

    events = [e for e in _truth_events(Path(summary["mcap"])) if e["event"] in ("pick", "place")]
    assert [(e["event"], e["symbol"]) for e in events] == [
        ("pick", "car"),
        ("place", "car"),  # freed the gripper for the ball, at a spot the observer chose
        ("pick", "ball"),
        ("place", "ball"),
        ("pick", "teddy"),
        ("place", "teddy"),
    ], output
    places = [e for e in events if e["event"] == "place"]
    assert math.dist((places[1]["at"]["x_m"], places[1]["at"]["y_m"]), BALL_AT) < 0.05
    assert math.dist((places[2]["at"]["x_m"], places[2]["at"]["y_m"]), TEDDY_AT) < 0.05
    assert all(e["agent_id"] == "observer" for e in events)
    # the anchor store keeps every symbol of the session, each with its own model
    store = AnchorStore.open(Path(summary["logs"]) / "anchors.json", "observer")
    assert sorted(store.symbols()) == ["ball", "car", "teddy"]
    assert all(len(store.models(symbol)) == 1 for symbol in ("ball", "car", "teddy"))
