"""The paper set-up scenarios, `anchoring figures` and the `bench planning` wiring."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from anchoring.cli import build_parser, main
from lab.figures.planning import GA_SCENARIO, OA_SCENARIOS, default_scenario_dir
from lab.figures.scenes import gesturer_scene, observer_scene
from world_sim.scenario import load_scenario


def test_paper_scenarios_match_the_paper_setups():
    ga = gesturer_scene(load_scenario(default_scenario_dir() / GA_SCENARIO))
    assert ga.grid.spec.shape == (40, 40) and ga.grid.spec.resolution_m == pytest.approx(0.1)
    assert len(ga.symbols) == 5
    for name in OA_SCENARIOS:
        scenario = load_scenario(default_scenario_dir() / name)
        oa = observer_scene(scenario)
        assert oa.grid.spec.shape == (40, 40) and oa.grid.spec.resolution_m == pytest.approx(0.15)
        assert oa.ga_pose == (0.0, 0.0, 0.0)
        bearings = np.degrees(np.arctan2(oa.objects_xyz[:, 1], oa.objects_xyz[:, 0]))
        ranges = np.hypot(oa.objects_xyz[:, 0], oa.objects_xyz[:, 1])
        assert len(bearings) == 3 and np.all(np.abs(bearings) < 30.5) and np.all(ranges < 1.5)
    starts = [load_scenario(default_scenario_dir() / n).observer.start for n in OA_SCENARIOS]
    # Cases 1-4: top-left, bottom-left, bottom-right, top-right (Sec. VII-B).
    assert [(np.sign(s.x_m), np.sign(s.y_m)) for s in starts] == [(-1, 1), (-1, -1), (1, -1), (1, 1)]


def test_figures_command_writes_pngs_and_json(tmp_path):
    out = tmp_path / "figs"
    assert main(["figures", "--out", str(out)]) == 0
    document = json.loads((out / "figures.json").read_text())
    for name in ("fig08", "fig12", "fig13", "fig14", "fig15", "fig16", "fig18", "fig19"):
        files = [f for f in document["figures"] if f.startswith(name)]
        assert files and all((out / f).stat().st_size > 10_000 for f in files), name
    assert len(document["ga_cases"]) == 5 and len(document["oa_cases"]) == 8
    for case in document["ga_cases"] + document["oa_cases"]:
        optimum, max_p = case["optimum"], case["max_success"]
        assert optimum["t_total_s"] <= max_p["t_total_s"] + 1e-6
        assert 0 < optimum["success"] <= max_p["success"] + 1e-9
        assert case["n_local_minima_t_total"] >= 1
        assert math.isfinite(optimum["heading_rad"])
    checks = document["qualitative_checks"]
    # The paper's qualitative results (Sec. VII-A/B) hold on the shipped set-ups.
    assert checks["ga_cases_with_several_near_equal_success_optima"]
    assert checks["cases_where_optimum_is_not_max_success_cell"]
    assert checks["oa_cases_with_multiple_local_minima"]
    assert isinstance(document["detection_model"]["synthetic"], bool) and document["detection_model"]["source"]


def test_cli_registers_figures_bench_and_data_tools(tmp_path):
    parser = build_parser()
    assert parser.parse_args(["bench", "planning", "--json", "--naive-cells", "50"]).naive_cells == 50
    csv_path, model_path = tmp_path / "t.csv", tmp_path / "m.json"
    assert main(["planning", "synthetic-trials", "--out", str(csv_path)]) == 0
    assert main(["planning", "fit-detection", "--trials", str(csv_path), "--out", str(model_path), "--synthetic"]) == 0
    assert json.loads(model_path.read_text())["synthetic"] is True
    assert main(["figures", "--out", str(tmp_path / "x"), "--detection-model", str(tmp_path / "missing.json")]) == 1
