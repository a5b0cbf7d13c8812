"""`anchoring demo` runs its processes end to end on loopback and reports what happened."""

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.process


def test_demo_runs_and_writes_its_summary(tmp_path):
    summary_path = tmp_path / "summary.json"
    result = subprocess.run(
        [sys.executable, "-m", "anchoring.cli", "demo", "--out", str(tmp_path / "out"), "--summary-json", str(summary_path)],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads(summary_path.read_text())
    assert summary["success"] is True
    assert summary["motion"] == "arrived"
    assert summary["cameras"]["observer"]["depth_bytes"] > 0
    assert summary["sim_time_s"] > 0
