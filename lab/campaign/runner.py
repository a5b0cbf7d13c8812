"""Run a campaign's sessions on Dask: an embedded LocalCluster by default, or ``--scheduler``.

Dask ``distributed`` rather than Ray: a session is one plain Python call that starts OS
processes, so a task queue with process workers is all it needs; ``dask scheduler`` and
``dask worker`` start a cluster on any set of machines with the same package installed, the
LocalCluster needs no set-up at all, and nothing else of Ray (object store, actors, GPUs)
would be used.

The driver submits every session not yet done, K at a time (one thread per worker process),
writes each finished session's rows at once (lab/campaign/rows.py), shows progress, and at the
end writes the report. Ctrl-C or SIGTERM: the campaign's Dask Event tells every running
session to stop its processes; then every process listed in a running session's
``processes.json`` that is still alive is stopped (on this machine); finished rows stay, and
``--resume`` carries on.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import sys
import time
import uuid
from collections.abc import Callable
from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from lab.campaign.rows import finished_sessions, write_rows
from lab.campaign.session_job import PROCESSES_FILE, SessionJob, run_session
from lab.campaign.spec import CampaignSpec, SessionKey, SpecError

STOP_GRACE_S = 60.0  # wall time running sessions get to stop their processes after Ctrl-C
SCHEDULER_TIMEOUT_S = 5.0


@dataclass
class RunOptions:
    out_dir: Path
    workers: int = 1
    scheduler: str | None = None
    resume: bool = False
    wall_base_s: float = 120.0
    wall_per_sim_s: float = 2.0
    say: Callable[[str], None] = field(default=lambda line: print(line, file=sys.stderr, flush=True))


@dataclass
class CampaignResult:
    sessions: int
    skipped: int
    finished: int
    failed: int
    interrupted: bool
    wall_s: float
    results: list[dict] = field(default_factory=list)


def default_workers() -> int:
    """Half the cores (a session keeps about one and a half busy), at least one."""
    return max(1, (os.cpu_count() or 2) // 2)


def check_out_dir(out_dir: Path, resume: bool, sessions: list[SessionKey]) -> None:
    """SpecError unless ``out_dir`` is writable, and holds no rows unless resuming."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / f".write-test-{os.getpid()}"
        probe.write_text("ok")
        probe.unlink()
    except OSError as error:
        raise SpecError(f"--out: cannot write to {out_dir}: {error.strerror or error}") from None
    done = finished_sessions(out_dir / "rows")
    if done and not resume:
        raise SpecError(f"--out: {out_dir} already holds rows of {len(done)} sessions; add --resume or pick another")


def connect(options: RunOptions):
    """A Dask client: to ``options.scheduler`` (SpecError if unreachable), else to a new
    LocalCluster of ``options.workers`` worker processes. Returns (client, cluster or None)."""
    from distributed import Client, LocalCluster

    if options.scheduler:
        try:
            return Client(options.scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s"), None
        except (OSError, TimeoutError, ValueError) as error:
            raise SpecError(f"--scheduler: cannot reach {options.scheduler}: {error}") from None
    import dask.config

    with dask.config.set({"distributed.worker.daemon": False}):  # workers fork warm processes
        cluster = LocalCluster(
            n_workers=options.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            memory_limit=0,  # the sessions' memory is in their own processes, not the worker's
            silence_logs=logging.ERROR,
        )
    return Client(cluster), cluster


def _format_s(seconds: float) -> str:
    seconds = round(seconds)
    return (
        f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"
        if seconds >= 3600
        else f"{seconds // 60}:{seconds % 60:02d}"
    )


class Progress:
    """One line: done, failed, running, time left; rewritten in place on a terminal, else
    printed on every change and at most every 30 s otherwise."""

    def __init__(self, total: int, concurrency: int, say: Callable[[str], None], tty: bool) -> None:
        self.total, self.concurrency, self.say, self.tty = total, concurrency, say, tty
        self.done = self.failed = 0
        self.started = time.monotonic()
        self._last_line = ""
        self._last_time = 0.0

    def line(self) -> str:
        remaining = self.total - self.done
        running = min(remaining, self.concurrency)
        elapsed = time.monotonic() - self.started
        if self.done:
            left = f"about {_format_s(elapsed / self.done * remaining)} left"
        else:
            left = "time left: after the first session"
        return (
            f"[campaign] {self.done}/{self.total} done, {self.failed} failed, {running} running, "
            f"{_format_s(elapsed)} elapsed, {left}"
        )

    def show(self, force: bool = False) -> None:
        line = self.line()
        now = time.monotonic()
        if self.tty:
            sys.stderr.write("\r" + line.ljust(len(self._last_line)))
            sys.stderr.flush()
        elif force or line.split(", ")[:2] != self._last_line.split(", ")[:2] or now - self._last_time > 30.0:
            self.say(line)
            self._last_time = now
        self._last_line = line

    def finish(self) -> None:
        if self.tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _alive_anchoring(pid: int) -> bool:
    """Whether ``pid`` is still one of our processes (not a recycled pid of something else)."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return b"anchoring.cli" in cmdline


def stop_leftovers(session_dirs: list[Path], grace_s: float = 10.0) -> list[int]:
    """SIGTERM, then SIGKILL after ``grace_s``, to the process group of every listed process
    of these sessions that is still alive; returns the pids that were stopped."""
    pids = []
    for session_dir in session_dirs:
        try:
            listed = json.loads((session_dir / PROCESSES_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        pids += [int(p["pid"]) for p in listed if _alive_anchoring(int(p["pid"]))]
    for pid in pids:
        with suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while any(_alive_anchoring(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    for pid in pids:
        if _alive_anchoring(pid):
            with suppress(ProcessLookupError, PermissionError):
                os.killpg(pid, signal.SIGKILL)
    return pids


def _worker_crash_result(key: SessionKey, session_dir: Path, error: BaseException) -> dict:
    from lab.campaign.session_job import _base_row, _full, _outcome_fields

    summary = {"success": False, "error": f"worker: {type(error).__name__}: {error}", "crashed": []}
    row = _base_row(key, session_dir, summary, 0.0)
    row.update(success=False)
    row.update(_outcome_fields("crashed", summary["error"], "worker", None))
    return {"rows": [_full(row)], "summary": summary}


def run_campaign(spec: CampaignSpec, options: RunOptions, client=None) -> CampaignResult:
    """Run every session of ``spec`` not yet done in ``options.out_dir``; SpecError before
    anything starts for a bad output folder or an unreachable scheduler."""
    from distributed import Event, wait

    sessions = spec.sessions()
    check_out_dir(options.out_dir, options.resume, sessions)
    rows_dir = options.out_dir / "rows"
    done_names = finished_sessions(rows_dir)
    todo = [key for key in sessions if key.name not in done_names]
    skipped = len(sessions) - len(todo)
    cluster = None
    if client is None and todo:
        client, cluster = connect(options)
    began = time.monotonic()
    result = CampaignResult(len(sessions), skipped, 0, 0, False, 0.0)
    if skipped:
        options.say(f"[campaign] resuming: {skipped} of {len(sessions)} sessions already have rows")
    if not todo:
        return result
    assert client is not None  # connected above: there is work to do
    stop_name = f"anchoring-campaign-stop-{uuid.uuid4().hex[:12]}"
    stop = Event(stop_name, client=client)
    by_future = {}
    try:
        # a synchronous Client returns its results (distributed types them as maybe-coroutines)
        nthreads = sum(cast("dict[str, int]", client.nthreads()).values()) or 1
        for key in todo:
            session_dir = options.out_dir / "sessions" / key.name
            if session_dir.exists():  # an unfinished earlier try: start it afresh
                shutil.rmtree(session_dir, ignore_errors=True)
            job = SessionJob(key, str(session_dir), options.wall_base_s, options.wall_per_sim_s, stop_name)
            future = client.submit(run_session, job, key=f"session-{key.name}-{uuid.uuid4().hex[:6]}", pure=False)
            by_future[future] = (key, session_dir)
        progress = Progress(len(todo), nthreads, options.say, sys.stderr.isatty())
        progress.show(force=True)
        pending = set(by_future)
        while pending:
            try:
                finished, pending = cast(
                    "tuple[set[Any], set[Any]]", wait(list(pending), timeout=1.0, return_when="FIRST_COMPLETED")
                )
                pending = set(pending)
            except TimeoutError:
                progress.show()
                continue
            for future in finished:
                key, session_dir = by_future[future]
                try:
                    outcome = future.result()
                except Exception as error:  # noqa: BLE001 - a lost worker is the session's crash, a row
                    stop_leftovers([session_dir])
                    outcome = _worker_crash_result(key, session_dir, error)
                write_rows(rows_dir, key.name, outcome["rows"])
                result.finished += 1
                result.failed += not outcome["summary"].get("success", False)
                result.results.append(outcome)
                progress.done, progress.failed = result.finished, result.failed
            progress.show()
        progress.finish()
    except KeyboardInterrupt:
        result.interrupted = True
        options.say("\n[campaign] stopping: every running session stops its processes; finished rows are kept")
        _stop_running(stop, by_future, rows_dir, result, options)
    finally:
        with suppress(Exception):  # closing after an interrupt may meet a half-closed cluster
            client.close()
        if cluster is not None:
            with suppress(Exception):
                cluster.close()
        unfinished = [d for k, d in by_future.values() if k.name not in finished_sessions(rows_dir)]
        stop_leftovers(unfinished)
    result.wall_s = time.monotonic() - began
    return result


def _session_processes_alive(session_dirs: list[Path]) -> bool:
    for session_dir in session_dirs:
        try:
            listed = json.loads((session_dir / PROCESSES_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if any(_alive_anchoring(int(p["pid"])) for p in listed):
            return True
    return False


def _stop_running(stop, by_future: dict, rows_dir: Path, result: CampaignResult, options: RunOptions) -> None:
    """Set the stop Event, cancel what has not started, and wait (up to STOP_GRACE_S) until
    the running sessions have stopped their processes or returned; run_campaign then stops
    whatever is left. Rows of interrupted sessions are not written (they did not finish)."""
    from distributed import wait

    deadline = time.monotonic() + STOP_GRACE_S
    try:
        stop.set()
        running = [f for f in by_future if not f.done()]
        for future in running:
            if future.status == "pending":
                future.cancel()
        running = [f for f in running if not f.cancelled()]
        while running and time.monotonic() < deadline:
            with suppress(TimeoutError):
                wait(running, timeout=0.5)
            running = [f for f in running if not f.done()]
            if not _session_processes_alive([by_future[f][1] for f in running]):
                break  # their processes are gone: stopped by their sessions, or with a dead worker
    except KeyboardInterrupt:
        options.say("[campaign] second interrupt: stopping the sessions' processes now")
    except Exception:  # noqa: BLE001 - a closed cluster: the processes are stopped in run_campaign
        pass
    for future, (key, _) in by_future.items():
        if future.done() and future.status == "finished" and key.name not in finished_sessions(rows_dir):
            outcome = future.result()
            if not any(r["outcome"] == "interrupted" for r in outcome["rows"]):
                write_rows(rows_dir, key.name, outcome["rows"])
                result.finished += 1
