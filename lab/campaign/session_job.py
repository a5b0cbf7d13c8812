"""One campaign session, as a Dask task: generate the scenario, run it, turn it into rows.

The session is anchoring/session.py's SessionRunner (its own router on a free port, so
sessions never see each other's messages), with a wall-clock bound, a stop flag polled from
the campaign (a Dask Event, so Ctrl-C reaches sessions on any worker) and every process it
starts listed in ``processes.json`` (so the campaign can stop them even if the worker dies).
Whatever happens, the job returns rows: a crash, a hang or an exception of the runner itself
is a row with its reason, never an exception out of the job.
"""

from __future__ import annotations

import json
import os
import socket
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

from lab.campaign.rows import COLUMNS, failure_side, reason_class
from lab.campaign.spec import SessionKey

PROCESSES_FILE = "processes.json"


@dataclass(frozen=True)
class SessionJob:
    key: SessionKey
    session_dir: str
    wall_base_s: float = 120.0
    wall_per_sim_s: float = 2.0
    stop_event: str | None = None
    warm: bool = True  # fork the session's processes from a warm launcher where possible


def _stop_flag(name: str | None):
    """A callable that says whether the campaign asked to stop (None outside a Dask worker)."""
    if name is None:
        return None
    try:
        from distributed import Event, get_worker

        get_worker()
    except (ImportError, ValueError):
        return None
    event = Event(name)

    def should_stop() -> bool:
        try:
            return bool(event.is_set())
        except Exception:  # noqa: BLE001 - a scheduler gone away means the campaign is gone: stop
            return True

    return should_stop


def _record_process(session_dir: Path):
    listed: list[dict] = []

    def on_start(process) -> None:
        listed.append({"name": process.name, "pid": process.pid, "argv": process.argv})
        partial = session_dir / f".{PROCESSES_FILE}.partial"
        partial.write_text(json.dumps(listed), encoding="utf-8")
        os.replace(partial, session_dir / PROCESSES_FILE)

    return on_start


def run_session(job: SessionJob) -> dict:
    """Run one session; returns ``{"rows": [...], "summary": {...}}`` (never raises)."""
    key = job.key
    session_dir = Path(job.session_dir)
    session_dir.mkdir(parents=True, exist_ok=True)
    began = time.monotonic()
    try:
        return _run(job, session_dir)
    except Exception as error:  # noqa: BLE001 - the runner's own failure becomes a row, never a lost session
        (session_dir / "job-error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        summary = {"success": False, "error": f"campaign job: {type(error).__name__}: {error}", "crashed": []}
        row = _base_row(key, session_dir, summary, time.monotonic() - began)
        row.update(success=False)
        row.update(_outcome_fields("crashed", summary["error"], "session", None))
        return {"rows": [_full(row)], "summary": summary}


def _run(job: SessionJob, session_dir: Path) -> dict:
    from anchoring.processes import WarmLauncher
    from anchoring.session import SessionConfig, SessionRunner, WallBound, write_summary
    from lab.families.generate import generate_yaml

    key = job.key
    scenario_path = session_dir / "scenario.yaml"
    scenario_path.write_text(generate_yaml(key.family, key.seed), encoding="utf-8")
    log = open(session_dir / "session.log", "a", encoding="utf-8")  # noqa: SIM115 - closed below
    try:

        def say(line: str) -> None:
            log.write(f"{line}\n")
            log.flush()

        runner = SessionRunner(
            SessionConfig(
                scenario_path=scenario_path,
                out_dir=session_dir,
                gesturer_args=["--planner", key.gesturer_planner],
                observer_args=["--planner", key.observer_planner, "--store", str(session_dir / "anchors.json")],
                wall_bound=WallBound(job.wall_base_s, job.wall_per_sim_s),
                should_stop=_stop_flag(job.stop_event),
                on_start=_record_process(session_dir),
                launcher=WarmLauncher() if job.warm and WarmLauncher.usable() else None,
            ),
            say,
        )
        summary = runner.run()
    finally:
        log.close()
    write_summary(summary, session_dir / "summary.json")
    rows = session_rows(key, runner.scenario, summary, session_dir)
    return {"rows": rows, "summary": summary}


def _base_row(key: SessionKey, session_dir: Path, summary: dict, wall_s: float) -> dict:
    timings = summary.get("timings_s") or {}
    running = timings.get("running")
    sim_s = summary.get("sim_time_s")
    peaks = summary.get("peak_rss_mb") or {}
    return {
        **asdict(key),
        "session": key.name,
        "task_index": 1,
        "symbol": "",
        "session_success": bool(summary.get("success")),
        "session_sim_time_s": sim_s,
        "session_wall_s": summary.get("wall_time_s", round(wall_s, 2)),
        "startup_s": timings.get("startup"),
        "running_wall_s": running,
        "stopping_s": timings.get("stopping"),
        "session_rtf": round(sim_s / running, 3) if sim_s and running else None,
        "peak_rss_mb": round(sum(peaks.values()), 1) if peaks else None,
        "session_dir": str(session_dir),
        "mcap": summary.get("mcap"),
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def _outcome_fields(
    outcome: str,
    reason: str,
    failed_process: str | None,
    anchored_correct: bool | None,
    picked_correct: bool | None = None,
    gesture_pointed_correct: bool | None = None,
) -> dict:
    return {
        "outcome": outcome,
        "reason": reason,
        "reason_class": reason_class(reason),
        "failed_process": failed_process,
        "failure_side": failure_side(
            outcome, failed_process, reason, anchored_correct, picked_correct, gesture_pointed_correct
        ),
    }


def session_rows(key: SessionKey, scenario, summary: dict, session_dir: Path) -> list[dict]:
    """One row per observer task of the scenario (pick_up, place, bring), from the summary and
    the recording; a place or bring is judged from truth's place event (anchoring.session)."""
    from lab.campaign.extract import extract_tasks
    from world_sim.scenario import AGENT_ACTIONS

    picks = [(t.action, t.symbol) for t in scenario.tasks if t.action in AGENT_ACTIONS]
    outcomes = summary.get("tasks", [])
    extracts, _ = ([], None)
    mcap = Path(summary["mcap"]) if summary.get("mcap") else None
    if mcap is not None and mcap.exists():
        extracts, _ = extract_tasks(mcap)
    crashed = [entry.split(" exited", 1)[0] for entry in summary.get("crashed", [])]
    ending = (
        "crashed"
        if crashed
        else "hung"
        if summary.get("hung")
        else "interrupted"
        if summary.get("interrupted")
        else "no_result"
    )
    ending_reason = "; ".join(summary.get("crashed", [])) or summary.get("error") or "no TaskResult"
    rows = []
    base = _base_row(key, session_dir, summary, summary.get("wall_time_s", 0.0))
    for index, (action, symbol) in enumerate(picks):
        row = {**base, "task_index": index + 1, "action": action, "symbol": symbol or ""}
        extract = extracts[index] if index < len(extracts) else None
        if index < len(outcomes):
            done = outcomes[index]
            outcome = extract.outcome if extract else ("succeeded" if done["success"] else "failed")
            row.update(
                success=bool(done["success"] and done["picked_correct"]),
                picked_correct=done["picked_correct"],
                symbol=symbol or done.get("symbol") or "",
                picked_symbol=done["picked_symbol"],
                used_gesture=done["used_gesture"],
                attempts=done["attempts"],
                rounds=done["rounds"],
                time_to_result_s=round(done["sim_time_s"], 3),
            )
            wrong = "picked the wrong object (truth)" if action == "pick_up" else "not put down right (truth)"
            reason = done["reason"] or (wrong if done["picked_correct"] is False else "")
            row.update(
                _outcome_fields(
                    outcome,
                    reason,
                    None,
                    extract.anchored_correct if extract else None,
                    done["picked_correct"],
                    extract.gesture_pointed_correct if extract else None,
                )
            )
        elif index == len(outcomes) and (crashed or summary.get("error") or not outcomes or outcomes[-1]["success"]):
            row.update(success=False)
            row.update(_outcome_fields(ending, ending_reason, crashed[0] if crashed else None, None))
        else:
            row.update(success=False)
            row.update(_outcome_fields("not_run", "an earlier task of the session failed", None, None))
        if extract is not None:
            row.update(
                time_to_anchor_s=extract.time_to_anchor_s,
                anchored_correct=extract.anchored_correct,
                gesture_pointed_correct=extract.gesture_pointed_correct,
                first_attempt_succeeded=extract.first_attempt_succeeded,
                task_wall_s=extract.task_wall_s,
                ga_predicted_success=extract.ga_predicted_success,
                ga_predicted_t_total_s=extract.ga_predicted_t_total_s,
                ga_actual_t_total_s=extract.ga_actual_t_total_s,
                oa_predicted_success=extract.oa_predicted_success,
                oa_predicted_t_total_s=extract.oa_predicted_t_total_s,
                oa_actual_t_total_s=extract.oa_actual_t_total_s,
            )
        rows.append(row)
    return [_full(row) for row in rows]


def reread_session(row: dict) -> list[dict]:
    """A finished session's rows derived again from what it left in its folder (summary.json,
    scenario.yaml, the recording), so a campaign written by an older classifier or extractor
    is judged by the current one without running again. ``row`` is any of its old rows; the
    worker that ran it is kept. FileNotFoundError when the folder lacks the summary or the
    scenario."""
    from world_sim.scenario import load_scenario

    session_dir = Path(row["session_dir"])
    summary = json.loads((session_dir / "summary.json").read_text(encoding="utf-8"))
    scenario = load_scenario(session_dir / "scenario.yaml")
    key = SessionKey(row["family"], row["seed"], row["gesturer_planner"], row["observer_planner"])
    return [{**new, "worker": row["worker"]} for new in session_rows(key, scenario, summary, session_dir)]


def _full(row: dict) -> dict:
    """Every column, None where the session gave no value (as the Parquet files read back)."""
    return {column: row.get(column) for column in COLUMNS}
