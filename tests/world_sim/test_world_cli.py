"""`anchoring world --snapshot`, bad scenario files on the command line, and the bench's shape."""

from __future__ import annotations

import cv2
import pytest

from anchoring.cli import main
from lab.benches.world import run_bench

from .conftest import DEMO_PATH


def test_snapshot_writes_an_overview_image(tmp_path, capsys):
    out = tmp_path / "demo.png"
    assert main(["world", "--scenario", str(DEMO_PATH), "--snapshot", str(out)]) == 0
    image = cv2.imread(str(out))
    assert image is not None and image.shape[0] > 400 and image.shape[1] > 600
    assert "wrote" in capsys.readouterr().out


def test_a_bad_scenario_is_reported_by_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(DEMO_PATH.read_text().replace("tick_hz: 20.0", "tick_hz: 20.0\nwarp_speed: 9"))
    assert main(["world", "--scenario", str(bad), "--snapshot", str(tmp_path / "x.png")]) == 2
    assert "warp_speed" in capsys.readouterr().err


def test_rate_flag_is_checked(capsys):
    with pytest.raises(SystemExit):
        main(["world", "--scenario", str(DEMO_PATH), "--rate", "fast"])
    assert "--rate" in capsys.readouterr().err


def test_bench_reports_every_key():
    results = run_bench(DEMO_PATH, repeats=1, sim_seconds=1.0, progress=lambda _m: None)
    for key in ("render_ms_320", "render_ms_640", "rtf_max", "rtf_core", "rtf_node_memory"):
        assert results[key] > 0, key
