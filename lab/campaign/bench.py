"""`anchoring bench campaign`: throughput with one and two workers, and where a session's time goes.

Both worker counts run the same family with ``n`` sessions per worker (seeds 0...), on a
LocalCluster started beforehand (its start-up is reported apart, not in the throughput).
Per session, from its summary: start-up (first process started to the world's first tick),
the running part (first tick to the last task's result; the session RTF is simulated time
over it), stopping, and the sum of its processes' peak resident memory. Goals (issue 13):
start-up under 1.5 s, session RTF at least 10, throughput growing with workers while the
machine has cores.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np

GOALS = {"startup_s": 1.5, "session_rtf": 10.0}


def _mean(values: list) -> float | None:
    finite = [v for v in values if v is not None]
    return round(float(np.mean(finite)), 3) if finite else None


def run_campaign_benchmark(n: int, out_dir: Path, family: str = "demo-like") -> dict:
    import dask.config
    from distributed import Client, LocalCluster

    from lab.campaign.runner import RunOptions, run_campaign
    from lab.campaign.spec import CampaignSpec

    quiet = lambda line: None
    result: dict = {"family": family, "sessions_per_worker": n, "cores": os.cpu_count()}
    sessions: list[dict] = []
    firsts: list[bool] = []  # whether each session was the first its worker ran
    for workers in (1, 2):
        folder = out_dir / f"workers-{workers}"
        shutil.rmtree(folder, ignore_errors=True)
        began = time.monotonic()
        with dask.config.set({"distributed.worker.daemon": False}):  # workers fork warm processes
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0", memory_limit=0
            )
        client = Client(cluster)
        result[f"cluster_start_s_{workers}"] = round(time.monotonic() - began, 2)
        try:
            spec = CampaignSpec((family,), n * workers)
            run = run_campaign(spec, RunOptions(out_dir=folder, workers=workers, say=quiet), client)
        finally:
            client.close()
            cluster.close()
        result[f"sessions_per_hour_{workers}"] = round(run.finished / run.wall_s * 3600.0, 1)
        result[f"wall_s_{workers}"] = round(run.wall_s, 1)
        seen_workers: set[str] = set()
        for outcome in run.results:  # in the order they finished; a worker runs one at a time
            worker = outcome["rows"][0]["worker"] if outcome["rows"] else ""
            firsts.append(worker not in seen_workers)
            seen_workers.add(worker)
            sessions.append(outcome["summary"])
    result["scaling_ratio"] = round(result["sessions_per_hour_2"] / result["sessions_per_hour_1"], 3)
    timings = [s.get("timings_s") or {} for s in sessions]
    result["startup_s"] = _mean([t.get("startup") for t in timings])
    # A worker's first session also pays the warm launcher's imports (once per worker).
    result["startup_cold_s"] = _mean([t.get("startup") for t, cold in zip(timings, firsts) if cold])
    result["startup_warm_s"] = _mean([t.get("startup") for t, cold in zip(timings, firsts) if not cold])
    result["cpu_s_by_process"] = {
        name: _mean([(s.get("cpu_s") or {}).get(name) for s in sessions])
        for name in ("router", "recorder", "world", "gesturer", "observer")
    }
    result["running_wall_s"] = _mean([t.get("running") for t in timings])
    result["stopping_s"] = _mean([t.get("stopping") for t in timings])
    result["session_rtf"] = _mean(
        [s["sim_time_s"] / t["running"] for s, t in zip(sessions, timings) if t.get("running") and s.get("sim_time_s")]
    )
    result["sim_time_s"] = _mean([s.get("sim_time_s") for s in sessions])
    result["peak_rss_mb"] = _mean([sum((s.get("peak_rss_mb") or {}).values()) or None for s in sessions])
    result["peak_rss_mb_by_process"] = {
        name: _mean([(s.get("peak_rss_mb") or {}).get(name) for s in sessions])
        for name in ("router", "recorder", "world", "gesturer", "observer")
    }
    result["sessions_succeeded"] = sum(bool(s.get("success")) for s in sessions)
    result["sessions"] = len(sessions)
    result["goals"] = GOALS
    return result
