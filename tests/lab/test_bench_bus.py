"""`anchoring bench bus` end to end, small: two processes, every field of its JSON, the ratio
as the median of its runs, and a cost for every stage of the bus's path (issue 19 item 5)."""

from __future__ import annotations

import statistics

import pytest


@pytest.mark.process
def test_the_bus_bench_reports_the_median_ratio_and_every_stage():
    from lab.benches.bus import run_bench_bus

    result = run_bench_bus(round_trips=100, flood_messages=200, blocks=2, runs=5)
    ratios = result["overhead_ratios"]
    assert isinstance(ratios, list) and len(ratios) == 5
    assert result["overhead_ratio"] == round(statistics.median(ratios), 3)
    assert set(result["ratios_compare"]) == {
        "overhead_ratio",
        "overhead_ratio_vs_raw_json",
        "overhead_ratio_floor",
        "overhead_ratio_spin_floor",
        "overhead_ratio_vs_raw_codec",
    }
    for name in ("floor", "spin_floor", "vs_raw_codec"):
        runs = result[f"overhead_ratios_{name}"]
        assert isinstance(runs, list) and len(runs) == 5
        assert result[f"overhead_ratio_{name}"] == round(statistics.median(runs), 3)
    stages = result["stages_us"]
    assert isinstance(stages, dict)
    costs = {"validate", "encode", "publish", "callback", "decode"}
    assert set(stages) == costs | {"queue", "oneway_raw", "oneway_bus"}
    assert all(stages[name] > 0 for name in costs | {"oneway_raw", "oneway_bus"})
    # queue is what the Bus adds to raw zenoh's one-way latency: a difference of two medians
    assert stages["queue"] == round(stages["oneway_bus"] - stages["oneway_raw"], 2)
    assert result["bus_flood_dropped"] == 0 and result["round_trips_each"] == 100
    # the job's Python time per side, hot in a loop and as it runs between waits (issue 19)
    job = result["job_us_per_side"]
    assert isinstance(job, dict) and job["sender"] > 0 and job["peer"] > 0
    assert result["job_us_sender_between_waits"] > 0 and result["raw_spin_rtt_p50_us"] > 0
