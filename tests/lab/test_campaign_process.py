"""Campaigns end to end: real sessions (every process of each), on a Dask LocalCluster of
real worker processes; resume, a crashed session, Ctrl-C, bad arguments. Everything a test
starts is stopped; every process a session listed is checked to be gone."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from anchoring.processes import anchoring_command, free_tcp_port
from lab.campaign.rows import MACHINE_FIELDS, read_rows
from lab.campaign.runner import _alive_anchoring
from lab.campaign.session_job import SessionJob, run_session
from lab.campaign.spec import SessionKey

pytestmark = [pytest.mark.process, pytest.mark.slow]


def _campaign(*args: str, timeout_s: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        anchoring_command("campaign", *args),
        capture_output=True,
        text=True,
        timeout=timeout_s,
        stdin=subprocess.DEVNULL,
    )


def _listed_pids(out: Path) -> list[int]:
    pids = []
    for listing in out.glob("sessions/*/processes.json"):
        pids += [int(p["pid"]) for p in json.loads(listing.read_text())]
    return pids


def _assert_all_stopped(out: Path) -> None:
    alive = [pid for pid in _listed_pids(out) if _alive_anchoring(pid)]
    assert not alive, f"processes of a session still running: {alive}"


def test_a_tiny_campaign_on_a_local_dask_cluster_then_resumed(tmp_path):
    out = tmp_path / "campaign"
    first = _campaign("run", "--family", "demo-like,near-target", "--n", "1", "--workers", "2", "--out", str(out))
    assert first.returncode == 0, first.stderr
    assert "2/2 done" in first.stderr
    report = json.loads((out / "report.json").read_text())
    for level in (report["overall"], report["families"]["demo-like"], report["families"]["near-target"]):
        assert {"sessions", "tasks", "success_rate", "wilson_low", "wilson_high", "crashes", "reasons"} <= set(level)
    assert report["overall"]["sessions"] == 2 and report["overall"]["crashes"] == 0
    rows = pq.read_table(out / "rows.parquet").to_pylist()
    assert {r["family"] for r in rows} == {"demo-like", "near-target"}
    assert all(r["session_sim_time_s"] > 0 and r["startup_s"] > 0 for r in rows)
    # run by Dask worker processes (which one takes which session is the scheduler's choice)
    assert all(r["worker"] and int(r["worker"].rsplit(":", 1)[1]) != os.getpid() for r in rows)
    for name in ("success_rate", "time_to_anchor", "failure_reasons", "reliability"):
        assert (out / "plots" / f"{name}.png").stat().st_size > 0
    assert (out / "report.md").read_text().startswith("# Campaign report")
    _assert_all_stopped(out)
    # every watched gesture is judged by truth, and re-reading the sessions' folders gives the
    # very rows the run wrote
    assert all(r["gesture_pointed_correct"] is not None for r in rows if r["used_gesture"])
    reread = _campaign("report", str(out), "--reread", timeout_s=120)
    assert reread.returncode == 0, reread.stderr
    assert "[2/2] re-reading" in reread.stderr
    assert pq.read_table(out / "rows.parquet").to_pylist() == rows
    before = {p.name: p.stat().st_mtime_ns for p in (out / "rows").glob("*.parquet")}

    resumed = subprocess.Popen(
        anchoring_command("campaign", "run", "--family", "demo-like", "--n", "2", "--workers", "1", "--out", str(out))
        + ["--resume"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
    )
    # Meanwhile: the same (family, seed, planners) gives the same row apart from wall times.
    redo = run_session(SessionJob(SessionKey("demo-like", 0), str(tmp_path / "redo")))
    original = [r for r in read_rows(out / "rows") if r["family"] == "demo-like" and r["seed"] == 0]
    strip = lambda row: {k: v for k, v in row.items() if k not in MACHINE_FIELDS}
    differing = [
        {k: (a[k], b[k]) for k in strip(a) if a[k] != b[k]}
        for a, b in zip(redo["rows"], original)
        if strip(a) != strip(b)
    ]
    assert len(redo["rows"]) == len(original) and not differing, differing
    try:
        _, stderr = resumed.communicate(timeout=300)
    finally:
        resumed.kill()
    again = subprocess.CompletedProcess(resumed.args, resumed.returncode, "", stderr)
    assert again.returncode == 0, again.stderr
    assert "resuming: 1 of 2 sessions already have rows" in again.stderr
    after = {p.name: p.stat().st_mtime_ns for p in (out / "rows").glob("*.parquet")}
    assert set(after) == set(before) | {"demo-like-1-expected-time-expected-time.parquet"}
    assert all(after[name] == stamp for name, stamp in before.items())  # finished rows untouched
    _assert_all_stopped(out)

    without_resume = _campaign("run", "--family", "demo-like", "--n", "1", "--out", str(out))
    assert without_resume.returncode == 2 and "--resume" in without_resume.stderr


def test_a_session_whose_process_is_killed_becomes_a_crash_row(tmp_path):
    session_dir = tmp_path / "s"

    def kill_the_observer() -> None:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            try:
                listed = json.loads((session_dir / "processes.json").read_text())
                log = (session_dir / "observer.log").read_text()
            except (OSError, ValueError):
                listed, log = [], ""
            observer = next((p for p in listed if p["name"] == "observer"), None)
            if observer is not None and "ready" in log:
                os.kill(observer["pid"], signal.SIGKILL)
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_the_observer)
    killer.start()
    result = run_session(SessionJob(SessionKey("demo-like", 2), str(session_dir)))
    killer.join()
    first = result["rows"][0]
    assert first["outcome"] == "crashed" and first["failed_process"] == "observer"
    assert "observer exited with -9" in first["reason"] and not first["success"]
    assert all(r["outcome"] == "not_run" for r in result["rows"][1:])
    pids = [p["pid"] for p in json.loads((session_dir / "processes.json").read_text())]
    assert not [pid for pid in pids if _alive_anchoring(pid)]


def test_ctrl_c_stops_every_process_of_every_running_session(tmp_path):
    out = tmp_path / "campaign"
    log = open(tmp_path / "campaign.log", "wb")  # noqa: SIM115 - closed below
    campaign = subprocess.Popen(
        anchoring_command("campaign", "run", "--family", "demo-like", "--n", "3", "--workers", "1", "--out", str(out)),
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
        # as from a terminal, even when the tests themselves run with SIGINT ignored (a
        # background job): an ignored SIGINT is inherited, and Python then never raises Ctrl-C
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    output = lambda: (tmp_path / "campaign.log").read_text(errors="replace")
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:  # until a session's observer is up
            logs = list(out.glob("sessions/*/observer.log"))
            if logs and "ready" in logs[0].read_text():
                break
            assert campaign.poll() is None, output()
            time.sleep(0.05)
        os.killpg(campaign.pid, signal.SIGINT)  # Ctrl-C: the whole foreground group, Dask workers too
        assert campaign.wait(timeout=120) == 130, output()
        _assert_all_stopped(out)
        assert _listed_pids(out)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(campaign.pid, signal.SIGKILL)
        campaign.wait()
        log.close()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--family", "no-such", "--n", "2"], "--family: unknown no-such"),
        (["--family", "demo-like", "--n", "0"], "--n: at least 1"),
        (["--family", "demo-like", "--n", "1", "--gesturer-planner", "fastest"], "--gesturer-planner: unknown"),
        (["--family", "demo-like", "--n", "1", "--scheduler", "tcp://127.0.0.1:PORT"], "--scheduler: cannot reach"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2_before_anything_starts(tmp_path, args, message):
    args = [a.replace("PORT", str(free_tcp_port())) for a in args]
    done = _campaign("run", *args, "--out", str(tmp_path / "c"), timeout_s=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [done.stderr.strip()] and message in done.stderr
    assert not (tmp_path / "c" / "sessions").exists()


def test_an_unwritable_output_folder_is_one_line_and_exit_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    done = _campaign("run", "--family", "demo-like", "--n", "1", "--out", str(blocker / "c"), timeout_s=120)
    assert done.returncode == 2 and "--out: cannot write" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_report_rebuilds_from_the_rows(tmp_path):
    from lab.campaign.rows import write_rows
    from tests.lab.test_campaign_core import _row

    write_rows(tmp_path / "rows", "a", [_row(seed=0), _row(seed=1, success=False)])
    done = _campaign("report", str(tmp_path), timeout_s=120)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "report.json").read_text())["overall"]["tasks"] == 2


def test_an_existing_dask_cluster_runs_the_sessions(tmp_path):
    """--scheduler: the sessions run on that cluster's (daemonic) workers, as fresh processes."""
    from distributed import LocalCluster

    out = tmp_path / "campaign"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        done = _campaign(
            "run", "--family", "similar-colour", "--n", "1", "--scheduler", cluster.scheduler_address, "--out", str(out)
        )
    assert done.returncode == 0, done.stderr
    assert cluster.scheduler_address in done.stderr
    rows = read_rows(out / "rows")
    assert rows and rows[0]["session_sim_time_s"] > 0 and rows[0]["outcome"] != "crashed"
    _assert_all_stopped(out)
