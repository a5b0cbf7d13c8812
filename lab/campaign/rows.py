"""One row per task: its schema, failure classes, and the Parquet files that hold the rows.

Parquet (pyarrow) rather than CSV: the columns are typed (a missing time is null, not an empty
string; booleans stay booleans), the file carries its schema, and pyarrow, DuckDB, pandas or
polars read it as it is. Each finished session writes its own file under ``rows/``, written to
a temporary name and renamed, so a campaign killed at any moment keeps every finished row and
never a half-written one, and ``--resume`` sees what is done from the file names.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

SCHEMA = pa.schema(
    [
        ("family", pa.string()),
        ("seed", pa.int64()),
        ("gesturer_planner", pa.string()),
        ("observer_planner", pa.string()),
        ("session", pa.string()),
        ("task_index", pa.int32()),
        ("action", pa.string()),  # pick_up, place or bring (protocol 1.2, P-9.5)
        ("symbol", pa.string()),
        # outcome: succeeded | failed | rejected (TaskResult), crashed | hung | interrupted |
        # not_run (an earlier task of the session failed) | no_result
        ("outcome", pa.string()),
        ("success", pa.bool_()),  # the observer succeeded and truth agrees (the right object picked / placed there)
        ("picked_correct", pa.bool_()),
        ("picked_symbol", pa.string()),
        ("used_gesture", pa.bool_()),
        ("attempts", pa.int32()),
        ("rounds", pa.int32()),
        ("time_to_anchor_s", pa.float64()),  # simulated, ShowRequest to ConversationEnd(anchored)
        ("time_to_result_s", pa.float64()),  # simulated, TaskRequest to TaskResult
        ("anchored_correct", pa.bool_()),  # truth: the object the observer selected is the symbol's
        # truth: the decisive gesture's arm pointed at the symbol (recordings/gesture_truth.py)
        ("gesture_pointed_correct", pa.bool_()),
        ("first_attempt_succeeded", pa.bool_()),
        ("ga_predicted_success", pa.float64()),  # ReadyToPoint.predicted_success, round 1
        ("ga_predicted_t_total_s", pa.float64()),  # the gesturer's PlanSummary, round 1
        ("ga_actual_t_total_s", pa.float64()),  # simulated, that plan to the end of its round
        ("oa_predicted_success", pa.float64()),  # the observer's planned P(D and O), round 1
        ("oa_predicted_t_total_s", pa.float64()),
        ("oa_actual_t_total_s", pa.float64()),
        ("reason", pa.string()),
        ("reason_class", pa.string()),
        ("failed_process", pa.string()),  # the process that died, or null
        ("failure_side", pa.string()),  # gesturer | observer | world | session | null (success)
        ("session_success", pa.bool_()),
        # machine-dependent (wall clock, memory, paths): everything above is the same on a re-run
        ("session_wall_s", pa.float64()),
        ("session_sim_time_s", pa.float64()),  # the operator's clock at the end: +-1 tick by timing
        ("startup_s", pa.float64()),
        ("running_wall_s", pa.float64()),
        ("stopping_s", pa.float64()),
        ("session_rtf", pa.float64()),
        ("peak_rss_mb", pa.float64()),
        ("task_wall_s", pa.float64()),
        ("session_dir", pa.string()),
        ("mcap", pa.string()),
        ("worker", pa.string()),
    ]
)
COLUMNS: tuple[str, ...] = tuple(SCHEMA.names)
MACHINE_FIELDS = frozenset(COLUMNS[COLUMNS.index("session_wall_s") :])
"""Fields that differ between two runs of the same (family, seed, planners)."""


def reason_class(reason: str) -> str:
    """A failure reason without its numbers and repetitions, for the histogram: the observer's
    replanning wrapper, coordinates, durations and counts are what vary between sessions."""
    text = re.sub(r"\s*\(replanned \d+ times\)", "", reason or "").strip()
    text = re.sub(r"\(-?\d+(\.\d+)?, -?\d+(\.\d+)?\)", "(x, y)", text)
    text = re.sub(r"-?\d+(\.\d+)?", "#", text)
    text = re.sub(r"'[a-z][a-z0-9_-]*'", "'SYMBOL'", text)
    text = re.sub(r"\s+", " ", text)
    return text[:160] if text else ""


GESTURER_MARKS = ("gesturer", "refused", "not_found", "readytopoint", "pointing pose", "pointingdone", "showreply")


def failure_side(
    outcome: str,
    failed_process: str | None,
    reason: str,
    anchored_correct: bool | None,
    picked_correct: bool | None = None,
    gesture_pointed_correct: bool | None = None,
) -> str | None:
    """Which side a failure is on, as issues 14 and 15 count them: the process that died; the
    gesturer's when truth says its decisive gesture pointed at another object (whatever the
    observer then did) or when the reason's head names it; else the observer's. "anchoring"
    only for a wrong object anchored from a gesture the recording cannot judge (no truth).
    None for a success (succeeded, and truth agrees with what was anchored and picked)."""
    if outcome == "succeeded" and anchored_correct is not False and picked_correct is not False:
        return None
    if failed_process:
        return failed_process
    if outcome in ("hung", "interrupted", "no_result", "not_run"):
        return "session"
    if gesture_pointed_correct is False:
        return "gesturer"
    if anchored_correct is False:
        return "observer" if gesture_pointed_correct else "anchoring"
    if outcome == "succeeded":
        return "observer"  # anchored right (or by its stored model), then picked another object
    # The head names what failed; the details after it may mention the gesturer only as a place
    # ("pick-up failed: ...; gesturer at (x, y)" is the observer's pick-up).
    head = reason.lower().split(": ", 1)[0]
    return "gesturer" if any(mark in head for mark in GESTURER_MARKS) else "observer"


def classified(row: dict) -> dict:
    """The row with ``reason_class`` and ``failure_side`` recomputed from its raw fields, so a
    report always uses the current classifier, whenever the rows were written."""
    failed = row["outcome"] != "not_run" and not row["success"]
    return {
        **row,
        "reason_class": reason_class(row["reason"] or "") if failed else "",
        "failure_side": failure_side(
            row["outcome"],
            row["failed_process"],
            row["reason"] or "",
            row["anchored_correct"],
            row["picked_correct"],
            row.get("gesture_pointed_correct"),
        )
        if failed or row["outcome"] == "not_run"
        else None,
    }


def write_rows(rows_dir: Path, name: str, rows: list[dict]) -> Path:
    """One session's rows as ``rows_dir/name.parquet``, atomically."""
    rows_dir.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist([{c: row.get(c) for c in COLUMNS} for row in rows], schema=SCHEMA)
    final = rows_dir / f"{name}.parquet"
    partial = rows_dir / f".{name}.parquet.partial"
    pq.write_table(table, partial)
    os.replace(partial, final)
    return final


def finished_sessions(rows_dir: Path) -> set[str]:
    """Names of the sessions whose rows are written."""
    return {p.stem for p in rows_dir.glob("*.parquet")} if rows_dir.is_dir() else set()


def read_rows(rows_dir: Path) -> list[dict]:
    """Every row of every session file, sorted by family, seed, planners and task."""
    files = sorted(rows_dir.glob("*.parquet")) if rows_dir.is_dir() else []
    if not files:
        return []
    table = pa.concat_tables([pq.read_table(f, schema=SCHEMA) for f in files])
    rows = table.to_pylist()
    rows.sort(key=lambda r: (r["family"], r["seed"], r["gesturer_planner"], r["observer_planner"], r["task_index"]))
    return rows


def write_table(rows: list[dict], path: Path) -> None:
    """All rows in one Parquet file (``rows.parquet`` next to the report)."""
    table = pa.Table.from_pylist([{c: row.get(c) for c in COLUMNS} for row in rows], schema=SCHEMA)
    partial = path.with_name(f".{path.name}.partial")
    pq.write_table(table, partial)
    os.replace(partial, path)
