"""What a session's summary does not say, read from its MCAP recording.

The summary has each task's TaskResult; the recording has the dialogue and the plans, so the
agents need no new outputs: the gesturer's predicted success (ReadyToPoint), both agents'
PlanSummary (the observer's planned P(D and O) and every predicted t_total), the simulated
time to anchor and whether the first gesture was seen. The decoding is `anchoring analyze`'s
(recordings/analyze.py), so the two never disagree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class TaskExtract:
    """One pick-up task as the recording tells it (simulated seconds; None where absent)."""

    symbol: str
    outcome: str
    picked_symbol: str | None
    picked_correct: bool | None
    time_to_anchor_s: float | None
    anchored_correct: bool | None
    gesture_pointed_correct: bool | None
    first_attempt_succeeded: bool | None
    task_wall_s: float | None
    ga_predicted_success: float | None
    ga_predicted_t_total_s: float | None
    ga_actual_t_total_s: float | None
    oa_predicted_success: float | None
    oa_predicted_t_total_s: float | None
    oa_actual_t_total_s: float | None


def _first(plans: list[dict], planner: str, start_s: float, end_s: float) -> dict | None:
    """The first round-1 plan of ``planner`` stamped within the task."""
    inside = [
        p for p in plans if p["planner"] == planner and p["round"] == 1 and start_s - 1e-6 <= p["sim_s"] <= end_s + 1e-6
    ]
    return min(inside, key=lambda p: p["sim_s"]) if inside else None


def extract_tasks(mcap_path: Path) -> tuple[list[TaskExtract], str | None]:
    """The recording's observer tasks (pick_up, place, bring) in order, and the reader's error
    for a damaged file."""
    from recordings.analyze import prediction_reports, robot_tracks, task_reports
    from recordings.reader import read_recording
    from recordings.session_data import load_session

    recording = read_recording(mcap_path)
    data = load_session(recording)
    tasks = [t for t in task_reports(data, robot_tracks(data)) if t["action"] in ("pick_up", "place", "bring")]
    plans = prediction_reports(data)
    out = []
    for task in tasks:
        start_s, end_s = task["started_sim_s"] or 0.0, task["ended_sim_s"] or 0.0
        anchored = next((c for c in task["conversations"] if c["outcome"] == "anchored"), None)
        first_conversation = task["conversations"][0] if task["conversations"] else None
        observations = first_conversation["observations"] if first_conversation else []
        pointing = _first(plans, "pointing", start_s, end_s)
        observation = _first(plans, "observation", start_s, end_s)
        out.append(
            TaskExtract(
                symbol=task["symbol"],
                outcome=task["outcome"],
                picked_symbol=task["picked_symbol"],
                picked_correct=task["picked_correct"],
                time_to_anchor_s=anchored["sim_time_to_anchor_s"] if anchored else None,
                anchored_correct=anchored["anchored_correct"] if anchored else None,
                gesture_pointed_correct=_gesture_pointed_correct(task),
                first_attempt_succeeded=observations[0]["success"] if observations else None,
                task_wall_s=task["wall_time_s"],
                ga_predicted_success=pointing["ready_to_point_predicted_success"] if pointing else None,
                ga_predicted_t_total_s=pointing["predicted_t_total_s"] if pointing else None,
                ga_actual_t_total_s=pointing["actual_total_s"] if pointing else None,
                oa_predicted_success=observation["predicted_success"] if observation else None,
                oa_predicted_t_total_s=observation["predicted_t_total_s"] if observation else None,
                oa_actual_t_total_s=observation["actual_total_s"] if observation else None,
            )
        )
    return out, recording.error


def _gesture_pointed_correct(task: dict) -> bool | None:
    """Whether truth says the task's decisive gesture pointed at its symbol: the anchoring
    one when a conversation anchored, else the last gesture watched; None without one."""
    anchored = [c for c in task["conversations"] if c["outcome"] == "anchored"]
    conversations = anchored or task["conversations"]
    gestures = [o for c in conversations for o in c["observations"] if o.get("pointed_symbol_truth") is not None]
    if anchored:
        gestures = [o for o in gestures if o["success"]] or gestures
    if not gestures:
        return None
    return gestures[-1]["pointed_symbol_truth"] == task["symbol"]
