"""The campaign's pure parts: spec checks, rows, failure classes, intervals, report, comparison."""

from __future__ import annotations

import math

import pytest

from lab.campaign.compare import build_comparison, paired
from lab.campaign.report import build_report, report_markdown
from lab.campaign.rows import (
    COLUMNS,
    MACHINE_FIELDS,
    failure_side,
    finished_sessions,
    read_rows,
    reason_class,
    write_rows,
)
from lab.campaign.session_job import session_rows
from lab.campaign.spec import SessionKey, SpecError, build_spec
from lab.campaign.stats import paired_difference, wilson
from lab.families.generate import generate_document


def test_spec_checks_every_argument():
    spec = build_spec("demo-like,clutter", 3, 5, "expected-time,stay", None)
    assert [k.name for k in spec.sessions()][:2] == [
        "demo-like-5-expected-time-expected-time",
        "demo-like-5-stay-expected-time",
    ]
    assert len(spec.sessions()) == 2 * 3 * 2
    for args, message in [
        (("nope", 1), "--family: unknown nope"),
        (("demo-like", 0), "--n: at least 1"),
        (("demo-like", 1, -1), "--first-seed"),
        (("demo-like", 1, 0, "fastest"), "--gesturer-planner: unknown fastest"),
        (("demo-like", 1, 0, None, "max-probability"), "--observer-planner: unknown max-probability"),
        ((" , ", 1), "--family: give at least one"),
    ]:
        with pytest.raises(SpecError, match=message):
            build_spec(*args)


def test_wilson_interval_matches_the_formula():
    low, high = wilson(3, 10)
    z = 1.959963984540054
    p, n = 0.3, 10
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert (low, high) == pytest.approx((centre - half, centre + half), abs=1e-4)
    assert wilson(0, 5)[0] == 0.0 and wilson(5, 5)[1] == 1.0 and wilson(0, 0) == (None, None)


def test_paired_bootstrap_interval_covers_the_mean_and_is_reproducible():
    diffs = [1, 0, 0, 1, 0, 1, 1, 0, 0, 1, -1, 1]
    first, second = paired_difference(diffs), paired_difference(diffs)
    assert first == second and first["pairs"] == 12
    assert first["mean"] == pytest.approx(5 / 12, abs=1e-4)
    assert first["ci_low"] < first["mean"] < first["ci_high"]
    assert paired_difference([2.0])["ci_low"] == paired_difference([2.0])["ci_high"] == 2.0
    assert paired_difference([])["mean"] is None


def test_failure_reasons_lose_their_numbers_and_sides_are_named():
    assert reason_class("no successful observation in 3 rounds (last: x) (replanned 3 times)") == (
        "no successful observation in # rounds (last: x)"
    )
    assert reason_class("point (1.23, -0.5) is outside the grid") == "point (x, y) is outside the grid"
    assert failure_side("crashed", "observer", "observer exited with -9", None) == "observer"
    assert failure_side("failed", None, "gesturer gesturer refused 'duck': not_found", None) == "gesturer"
    assert failure_side("failed", None, "pick-up failed: out of reach", None) == "observer"
    no_pose = "pick-up failed: no pick pose (neighbour): obstacles (0.1, 0.2, r 0.1); gesturer at (0.06, 0.23)"
    assert failure_side("failed", None, no_pose, True) == "observer"  # the gesturer named as a place only
    assert failure_side("failed", None, "no ShowReply within 10 s", None) == "gesturer"
    assert failure_side("succeeded", None, "", False) == "anchoring"
    assert failure_side("succeeded", None, "", True) is None
    assert failure_side("succeeded", None, "picked the wrong object (truth)", True, False) == "observer"
    assert failure_side("hung", None, "hung", None) == "session"
    # truth on the decisive gesture splits a wrong anchoring, and blames a gesture at another
    # object for what the observer then could not do
    assert failure_side("succeeded", None, "", False, None, False) == "gesturer"
    assert failure_side("succeeded", None, "", False, None, True) == "observer"
    ambiguous = "no successful observation in 3 rounds (last: ambiguous)"
    assert failure_side("failed", None, ambiguous, None, None, False) == "gesturer"
    assert failure_side("failed", None, ambiguous, None, None, True) == "observer"
    assert failure_side("crashed", "observer", "observer exited with -9", None, None, False) == "observer"


def _row(family="demo-like", seed=0, g="expected-time", o="expected-time", success=True, anchor=20.0, **extra):
    row = dict.fromkeys(COLUMNS)
    row.update(
        family=family,
        seed=seed,
        gesturer_planner=g,
        observer_planner=o,
        session=f"{family}-{seed}-{g}-{o}",
        task_index=1,
        symbol="car",
        outcome="succeeded" if success else "failed",
        success=success,
        session_success=success,
        time_to_anchor_s=anchor if success else None,
        attempts=1,
        rounds=1,
        reason="" if success else "gesturer gesturer refused 'car': not_found",
        reason_class="" if success else "gesturer gesturer refused 'SYMBOL': not_found",
        failure_side=None if success else "gesturer",
    )
    row.update(extra)
    return row


def test_report_holds_the_fields_scripts_read_at_every_level():
    rows = [_row(seed=s, success=s % 3 != 0, anchor=10.0 + s) for s in range(9)]
    rows += [_row(seed=s, g="stay", success=s % 2 == 0, anchor=30.0 + s) for s in range(9)]
    rows.append(_row(seed=9, outcome="crashed", success=False, failed_process="observer", failure_side="observer"))
    rows.append(_row(seed=9, task_index=2, outcome="not_run", success=False))
    report = build_report(rows)
    wanted = {"sessions", "tasks", "success_rate", "wilson_low", "wilson_high", "crashes", "time_to_anchor_median_s"}
    for stats in (report["overall"], report["families"]["demo-like"], *report["planners"].values()):
        assert wanted | {"reasons"} <= set(stats)
    overall = report["overall"]
    assert overall["tasks"] == 19 and overall["not_run"] == 1 and overall["crashes"] == 1
    assert overall["successes"] == 6 + 5
    assert overall["wilson_low"] < overall["success_rate"] < overall["wilson_high"]
    assert report["families"]["demo-like"]["planners"]["stay/expected-time"]["tasks"] == 9
    assert sum(overall["reasons"].values()) == overall["tasks"] - overall["successes"]
    assert "| **overall** |" in report_markdown(report)
    # the issues' measure: sessions (not tasks) with a failure on a side, over all sessions
    assert overall["sessions"] == 19
    assert overall["side_sessions"]["gesturer"]["sessions"] == 3 + 4
    assert overall["side_sessions"]["observer"]["sessions"] == 1
    assert overall["side_sessions"]["observer"]["rate"] == round(1 / 19, 4)
    assert "| **overall** | 19 | 7 = 0.37 [" in report_markdown(report)


def test_comparison_pairs_the_same_seed_and_task():
    rows = [_row(seed=s, success=True, anchor=10.0) for s in range(6)]
    rows += [_row(seed=s, g="stay", success=s < 3, anchor=16.0) for s in range(6)]
    rows.append(_row(seed=99, g="stay"))  # no partner: not paired
    result = paired(rows, "expected-time/expected-time", "stay/expected-time")
    assert result["pairs"] == 6
    assert result["success_difference"]["mean"] == pytest.approx(0.5)
    assert result["time_to_anchor_difference_s"] == {"pairs": 3, "mean": -6.0, "ci_low": -6.0, "ci_high": -6.0}
    assert result["anchored_only_by_reference"] == 3
    comparison = build_comparison(rows, ["expected-time/expected-time", "stay/expected-time"])
    assert set(comparison["families"]["demo-like"]) == {"stay/expected-time"}


def test_rows_files_round_trip_and_name_the_finished_sessions(tmp_path):
    rows = [_row(seed=1), _row(seed=1, task_index=2, success=False)]
    write_rows(tmp_path / "rows", "demo-like-1-expected-time-expected-time", rows)
    assert finished_sessions(tmp_path / "rows") == {"demo-like-1-expected-time-expected-time"}
    back = read_rows(tmp_path / "rows")
    assert [r["task_index"] for r in back] == [1, 2] and back[1]["time_to_anchor_s"] is None
    assert not list((tmp_path / "rows").glob(".*partial"))
    assert "session_wall_s" in MACHINE_FIELDS and "success" not in MACHINE_FIELDS


def test_a_crash_midway_is_a_row_and_the_tasks_after_it_are_not_run(tmp_path):
    _, scenario = generate_document("multi-task", 0)
    picks = [t.symbol for t in scenario.tasks if t.action == "pick_up"]
    summary = {
        "success": False,
        "tasks": [
            {
                "symbol": picks[0],
                "success": True,
                "used_gesture": True,
                "attempts": 1,
                "rounds": 1,
                "sim_time_s": 30.0,
                "picked_correct": True,
                "picked_symbol": picks[0],
                "reason": "",
            }
        ],
        "crashed": ["observer exited with -9"],
        "error": "RuntimeError: process died: observer exited with -9",
        "mcap": None,
        "sim_time_s": 40.0,
        "wall_time_s": 12.0,
    }
    rows = session_rows(SessionKey("multi-task", 0), scenario, summary, tmp_path)
    assert [r["outcome"] for r in rows] == ["succeeded", "crashed"] + ["not_run"] * (len(picks) - 2)
    assert rows[1]["failed_process"] == "observer" and rows[1]["failure_side"] == "observer"
    assert rows[0]["success"] and not rows[1]["success"]
