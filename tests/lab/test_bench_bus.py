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
    stages = result["stages_us"]
    assert isinstance(stages, dict)
    assert set(stages) == {"validate", "encode", "publish", "callback", "queue", "decode"}
    assert all(value > 0 for value in stages.values())
    assert result["bus_flood_dropped"] == 0 and result["round_trips_each"] == 100
