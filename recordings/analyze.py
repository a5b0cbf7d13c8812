"""`anchoring analyze FILE [--out DIR]`: what happened in one session, judged from truth.

The report (a JSON-ready dict, see docs/recordings.md "analyze" for every field):

- ``recovery``: whether the file was complete, and how much of a truncated one was read.
- ``session``: simulation and wall time spanned, the agents.
- ``tasks``: per operator task, the observer's result, what the world says was picked (truth
  pick events) and whether that is the right object (``picked_correct``, the session
  summary's rule: None unless the task succeeded); per anchoring conversation of the task,
  its outcome, attempts and rounds (from the dialogue), simulation and wall time to anchor,
  and which object the observer anchored according to truth (the selection of its
  ``perception/gesture`` scene against the true object positions).
- ``predictions``: each PlanSummary (pointing plans of the GA, observation plans of the OA)
  with predicted success and times against what happened in that round.
- ``distance_m``: distance each robot travelled (truth), whole session and per task.
- ``messages``: per key count, bytes, rate and latency: the recorder's receive time minus
  its receive time of the Clock of the tick the message is stamped with (how long after its
  tick a message arrived; includes the sender's computing time at that tick).
- ``dialogue``: every link message in order (the sequence diagram's rows).
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from protocol.messages import (
    ConversationEnd,
    GestureStart,
    Message,
    ObservationResult,
    PleasePoint,
    PointingDone,
    ReadyToPoint,
    Replan,
    ShowRequest,
    TaskResult,
    TruthState,
)
from protocol.messages.foxglove import SceneUpdate
from recordings.reader import Recording
from recordings.session_data import Decoded, SessionData, holds, load_session, only

ANCHORED_MATCH_RADIUS_M = 0.25
"""The anchored object is the true object nearest the observer's selection, within this."""


def _s(ns: int | None) -> float | None:
    return None if ns is None else round(ns / 1e9, 3)


def _percentiles(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    array = np.asarray(values, dtype=float)
    return {
        "mean": round(float(array.mean()), 3),
        "p50": round(float(np.percentile(array, 50)), 3),
        "p95": round(float(np.percentile(array, 95)), 3),
        "max": round(float(array.max()), 3),
    }


# -- truth helpers --------------------------------------------------------------------------------
def robot_tracks(data: SessionData) -> dict[str, list[tuple[int, float, float, float]]]:
    """agent id -> [(stamp ns, x, y, yaw)] from truth (robot handles are ``robot-{agent}``)."""
    tracks: dict[str, list] = defaultdict(list)
    for item in data.truth:
        for body in item.message.bodies:
            if body.body_kind in ("gesturer", "observer"):
                agent = body.handle.removeprefix("robot-")
                tracks[agent].append((item.stamp_ns, body.x_m, body.y_m, body.yaw_rad))
    return dict(tracks)


def path_length_m(
    track: list[tuple[int, float, float, float]], start_ns: int | None = None, end_ns: int | None = None
) -> float:
    points = [
        (x, y)
        for stamp, x, y, _ in track
        if (start_ns is None or stamp >= start_ns) and (end_ns is None or stamp <= end_ns)
    ]
    return float(sum(math.dist(a, b) for a, b in zip(points, points[1:])))


def nearest_object(truth: TruthState | None, xy_m: tuple[float, float]) -> tuple[str | None, float | None]:
    """The symbol of the free object nearest ``xy_m`` in ``truth`` and its distance."""
    if truth is None:
        return None, None
    best = min(
        ((math.dist((b.x_m, b.y_m), xy_m), b.symbol) for b in truth.bodies if b.body_kind == "object"),
        default=(None, None),
    )
    return best[1], None if best[0] is None else round(best[0], 3)


def scene_selection(scene: SceneUpdate) -> dict | None:
    """The observer's selected cluster in its perception scene: the label's position when
    there is one (scene_message puts it over the selection), else the solid cube; with the
    candidates' centres and the pointing ray (origin, end) when drawn."""
    if not scene.entities:
        return None
    entity = scene.entities[0]
    candidates = [(c.pose.position.x, c.pose.position.y, c.pose.position.z) for c in entity.cubes]
    selected_xy, selected_index = None, None
    if entity.texts:
        p = entity.texts[0].pose.position
        selected_xy = (p.x, p.y)
        if candidates:
            selected_index = int(np.argmin([math.dist(c[:2], selected_xy) for c in candidates]))
    else:
        solid = [i for i, c in enumerate(entity.cubes) if c.color.a >= 0.75]
        if solid:
            selected_index = solid[0]
            selected_xy = candidates[selected_index][:2]
    ray = None
    if entity.lines and len(entity.lines[0].points) >= 2:
        a, b = entity.lines[0].points[0], entity.lines[0].points[-1]
        ray = ((a.x, a.y, a.z), (b.x, b.y, b.z))
    return {
        "candidates_m": candidates,
        "selected_index": selected_index,
        "selected_xy_m": selected_xy,
        "ray_m": ray,
        "label": entity.texts[0].text if entity.texts else "",
    }


# -- the dialogue -----------------------------------------------------------------------------------
def dialogue_rows(data: SessionData) -> list[dict]:
    t0_sim = data.sim_span_ns[0]
    t0_wall = data.wall_span_ns[0]
    rows = []
    for item in data.link:
        message = item.message
        rows.append(
            {
                "sim_s": _s(item.stamp_ns - t0_sim),
                "wall_s": _s(item.log_ns - t0_wall),
                "sender": message.header.sender,
                "receiver": data.keys.agent_of(item.key),
                "kind": getattr(message, "kind", type(message).__name__),
                "conversation_id": message.header.conversation_id,
                "round": getattr(message, "round", None),
                "attempt": getattr(message, "attempt", None),
                "detail": _detail(message),
            }
        )
    return rows


def _detail(message) -> str:
    fields = message.model_dump(exclude={"header", "kind", "round", "attempt"})
    return ", ".join(f"{k}={v}" for k, v in fields.items() if v not in (None, "", [], {}))


def _conversations(data: SessionData, start_ns: int, end_ns: int) -> dict[str, list[Decoded[Message]]]:
    by_id: dict[str, list[Decoded[Message]]] = defaultdict(list)
    for item in data.link:
        cid = item.message.header.conversation_id
        if cid and start_ns <= item.stamp_ns <= end_ns:
            by_id[cid].append(item)
    return by_id


def _gesture_truth(data: SessionData, items: list[Decoded[Message]], round_: int, attempt: int, symbol: str) -> dict:
    """What the arm truly pointed at when the gesturer said PointingDone for (round, attempt):
    ``pointed_symbol_truth`` (the object nearest the true ray in angle), ``pointed_angle_deg``
    and the requested symbol's ``target_angle_deg`` (recordings/gesture_truth.py); None where
    the recording has no such gesture or no truth."""
    from recordings.gesture_truth import pointed_object
    from world_sim.kinematics import default_gesturer_body

    out: dict = {"pointed_symbol_truth": None, "pointed_angle_deg": None, "target_angle_deg": None}
    done = next(
        (i for i in only(items, PointingDone) if (i.message.round, i.message.attempt) == (round_, attempt)),
        None,
    )
    start = next(
        (i.message for i in only(items, GestureStart) if (i.message.round, i.message.attempt) == (round_, attempt)),
        None,
    )
    truth = data.truth_at(done.stamp_ns) if done is not None else None
    if truth is None or start is None:
        return out
    pointed = pointed_object(truth, default_gesturer_body(), start.arm, symbol)
    if pointed is not None:
        out.update(
            pointed_symbol_truth=pointed.symbol,
            pointed_angle_deg=pointed.angle_deg,
            target_angle_deg=pointed.target_angle_deg,
        )
    return out


def conversation_report(data: SessionData, cid: str, items: list[Decoded[Message]], symbol: str) -> dict:
    first = items[0]
    ends = only(items, ConversationEnd)
    end = ends[0] if ends else None
    outcome = end.message.outcome if end else "unfinished"
    attempts = sorted({(i.message.round, i.message.attempt) for i in items if isinstance(i.message, PleasePoint)})
    rounds = max((getattr(i.message, "round", 0) or 0 for i in items), default=0)
    symbol = next((i.message.symbol for i in items if isinstance(i.message, ShowRequest)), symbol)
    observations = [
        {
            "round": i.message.round,
            "attempt": i.message.attempt,
            "success": i.message.success,
            "failure_reason": i.message.failure_reason,
            "sim_s": _s(i.stamp_ns - data.sim_span_ns[0]),
            **_gesture_truth(data, items, i.message.round, i.message.attempt, symbol),
        }
        for i in only(items, ObservationResult)
    ]
    report = {
        "conversation_id": cid,
        "symbol": symbol,
        "outcome": outcome,
        "reason": end.message.reason if end else "",
        "attempts": len(attempts),
        "rounds": rounds,
        "observations": observations,
        "sim_time_to_end_s": _s(end.stamp_ns - first.stamp_ns) if end else None,
        "wall_time_to_end_s": _s(end.log_ns - first.log_ns) if end else None,
        "sim_time_to_anchor_s": None,
        "wall_time_to_anchor_s": None,
        "anchored_symbol_truth": None,
        "anchored_correct": None,
        "anchored_distance_m": None,
    }
    if outcome == "anchored" and end is not None:
        report["sim_time_to_anchor_s"] = report["sim_time_to_end_s"]
        report["wall_time_to_anchor_s"] = report["wall_time_to_end_s"]
        success = [i for i in only(items, ObservationResult) if i.message.success]
        at_ns = success[-1].stamp_ns if success else end.stamp_ns
        observer = success[-1].message.header.sender if success else None
        scenes = [
            d
            for d in data.viz
            if holds(d, SceneUpdate)
            and d.key.endswith("/viz/perception/gesture")
            and first.stamp_ns <= d.stamp_ns <= at_ns
            and (observer is None or data.keys.agent_of(d.key) == observer)
        ]
        selection = scene_selection(scenes[-1].message) if scenes else None
        if selection and selection["selected_xy_m"] is not None:
            anchored, distance = nearest_object(data.truth_at(at_ns), selection["selected_xy_m"])
            if anchored is not None and distance is not None and distance <= ANCHORED_MATCH_RADIUS_M:
                report["anchored_symbol_truth"] = anchored
                report["anchored_correct"] = anchored == report["symbol"]
            report["anchored_distance_m"] = distance
    return report


# -- tasks ------------------------------------------------------------------------------------------
def task_reports(data: SessionData, tracks: dict[str, list]) -> list[dict]:
    results = {
        (data.keys.agent_of(r.key), r.message.task_id): r
        for r in data.task_results
        if isinstance(r.message, TaskResult)
    }
    reports = []
    t0 = data.sim_span_ns[0]
    for request in data.task_requests:
        task, agent = request.message, data.keys.agent_of(request.key)
        result = results.get((agent, task.task_id))
        end_ns = result.stamp_ns if result else (data.sim_span_ns[1] if data.clock else request.stamp_ns)
        picks = [
            e
            for e in data.truth_events
            if e.message.event == "pick" and e.message.agent_id == agent and request.stamp_ns <= e.stamp_ns <= end_ns
        ]
        picked = picks[-1].message.symbol if picks else _carried_symbol(data, agent, request.stamp_ns, end_ns)
        report = {
            "task_id": task.task_id,
            "agent": agent,
            "action": task.action,
            "symbol": task.symbol,
            "outcome": result.message.outcome if result else "no_result",
            "success": bool(result and result.message.outcome == "succeeded"),
            "reason": result.message.reason if result else "no TaskResult in the recording",
            "used_gesture": result.message.used_gesture if result else None,
            "attempts": result.message.attempts if result else None,
            "rounds": result.message.rounds if result else None,
            "sim_time_s": result.message.sim_time_s if result else None,
            "started_sim_s": _s(request.stamp_ns - t0),
            "ended_sim_s": _s(end_ns - t0),
            "wall_time_s": _s(result.log_ns - request.log_ns) if result else None,
            "picked_symbol": picked,
            "picked_correct": None,
            "distance_m": {a: round(path_length_m(t, request.stamp_ns, end_ns), 3) for a, t in sorted(tracks.items())},
            "conversations": [],
        }
        if report["success"]:
            report["picked_correct"] = picked == task.symbol
        conversations = _conversations(data, request.stamp_ns, end_ns)
        report["conversations"] = [
            conversation_report(data, cid, items, task.symbol or "") for cid, items in conversations.items()
        ]
        report["dialogue_attempts"] = sum(c["attempts"] for c in report["conversations"])
        report["dialogue_rounds"] = sum(c["rounds"] for c in report["conversations"])
        reports.append(report)
    return reports


CARRIED_LIFT_M = 0.1
"""An object this much higher than at the task's start is off the floor: on a robot's tray."""
CARRIED_REACH_M = 0.5
"""... and carried by the robot whose base centre is this near it (m)."""


def _carried_symbol(data: SessionData, agent: str | None, start_ns: int, end_ns: int) -> str | None:
    """What ``agent`` carries at ``end_ns`` by truth's states, when no pick event says so: the
    object lifted off the floor since ``start_ns`` and near the robot. Truth events are few and
    a recording may miss one (occluders seed 8 of 25 Dec 2026 recorded the truth states either
    side of the pick and not its event); None when the states show none or no such robot."""
    before, after = data.truth_at(start_ns), data.truth_at(end_ns)
    if before is None or after is None or agent is None:
        return None
    robot = next((b for b in after.bodies if b.handle == f"robot-{agent}"), None)
    if robot is None:
        return None
    start_z = {b.handle: b.z_m for b in before.bodies}
    carried = [
        b.symbol
        for b in after.bodies
        if b.body_kind == "object"
        and b.z_m - start_z.get(b.handle, b.z_m) > CARRIED_LIFT_M
        and math.dist((b.x_m, b.y_m), (robot.x_m, robot.y_m)) <= CARRIED_REACH_M
    ]
    return carried[0] if len(carried) == 1 else None


# -- predictions ----------------------------------------------------------------------------------
def prediction_reports(data: SessionData) -> list[dict]:
    reports = []
    for item in data.plans:
        plan = item.message
        agent = data.keys.agent_of(item.key) or plan.header.sender
        cid = plan.header.conversation_id
        later = [
            i for i in data.link if i.stamp_ns >= item.stamp_ns and (not cid or i.message.header.conversation_id == cid)
        ]
        in_round = [i for i in later if getattr(i.message, "round", None) == plan.round]
        observations = only(in_round, ObservationResult)
        success = next((i for i in observations if i.message.success), None)
        round_end = success or next(
            (
                i
                for i in later
                if isinstance(i.message, Replan | ConversationEnd)
                and (not isinstance(i.message, Replan) or i.message.round > plan.round)
            ),
            None,
        )
        if plan.planner == "pointing":
            arrived = next((i for i in in_round if isinstance(i.message, ReadyToPoint)), None)
        else:
            arrived = next((i for i in in_round if isinstance(i.message, PleasePoint)), None)
        ready = next((i.message for i in in_round if isinstance(i.message, ReadyToPoint)), None)
        reports.append(
            {
                "agent": agent,
                "planner": plan.planner,
                "symbol": plan.symbol,
                "round": plan.round,
                "conversation_id": cid,
                "sim_s": _s(item.stamp_ns - data.sim_span_ns[0]),
                "predicted_success": round(plan.predicted_success, 4),
                "max_success": None if plan.max_success is None else round(plan.max_success, 4),
                "ready_to_point_predicted_success": None
                if ready is None or ready.predicted_success is None
                else round(ready.predicted_success, 4),
                "predicted_t_total_s": round(plan.t_total_s, 3),
                "predicted_t_motion_s": round(plan.t_motion_s, 3),
                "plan_time_ms": round(plan.plan_time_ms, 1),
                "attempts_in_round": len(observations),
                "succeeded_in_round": success is not None,
                "first_attempt_succeeded": bool(observations) and observations[0].message.success,
                "actual_motion_s": _s(arrived.stamp_ns - item.stamp_ns) if arrived else None,
                "actual_total_s": _s(round_end.stamp_ns - item.stamp_ns) if round_end else None,
                "start": plan.start.model_dump(),
                "goal": plan.goal.model_dump(),
                "path": [(p.x_m, p.y_m) for p in plan.path],
                "max_success_goal": plan.max_success_goal.model_dump() if plan.max_success_goal else None,
                "stamp_ns": item.stamp_ns,
            }
        )
    return reports


def calibration(predictions: list[dict]) -> dict:
    """Predicted success against what happened on the first attempt, per planner (Brier score)."""
    out = {}
    for planner in sorted({p["planner"] for p in predictions}):
        rows = [p for p in predictions if p["planner"] == planner and p["attempts_in_round"] > 0]
        if not rows:
            continue
        predicted = np.array([p["predicted_success"] for p in rows])
        happened = np.array([1.0 if p["first_attempt_succeeded"] else 0.0 for p in rows])
        out[planner] = {
            "plans": len(rows),
            "mean_predicted_success": round(float(predicted.mean()), 4),
            "first_attempt_success_rate": round(float(happened.mean()), 4),
            "brier": round(float(np.mean((predicted - happened) ** 2)), 4),
        }
    return out


# -- messages -------------------------------------------------------------------------------------
def message_stats(data: SessionData) -> dict[str, dict]:
    per_key: dict[str, dict] = {}
    grouped: dict[str, list] = defaultdict(list)
    for message in data.recording.messages:
        grouped[message.key].append(message)
    for key in sorted(grouped):
        messages = grouped[key]
        logs = [m.log_time_ns for m in messages]
        span_s = (max(logs) - min(logs)) / 1e9
        latencies = []
        for m in messages:
            if m.undecodable or m.publish_time_ns == m.log_time_ns:
                continue
            tick = data.tick_log_ns(m.publish_time_ns)
            if tick is not None:
                latencies.append((m.log_time_ns - tick) / 1e6)
        per_key[key] = {
            "messages": len(messages),
            "schemas": sorted({m.schema_name for m in messages if m.schema_name}),
            "bytes": sum(len(m.data) for m in messages),
            "undecodable": sum(m.undecodable for m in messages),
            "rate_hz": round((len(messages) - 1) / span_s, 2) if len(messages) > 1 and span_s > 0 else 0.0,
            "latency_ms": _percentiles(latencies),
        }
    return per_key


# -- the report ---------------------------------------------------------------------------------
def analyze_recording(recording: Recording, out_dir: Path | None = None) -> dict:
    """The report of one recording; with ``out_dir``, also its figures and report.json there."""
    data = load_session(recording)
    tracks = robot_tracks(data)
    sim0, sim1 = data.sim_span_ns
    wall0, wall1 = data.wall_span_ns
    tasks = task_reports(data, tracks)
    predictions = prediction_reports(data)
    pick_tasks = [t for t in tasks if t["action"] == "pick_up"]
    report = {
        "file": str(recording.path),
        "recovery": {
            "complete": recording.complete,
            "error": recording.error,
            "messages": len(recording.messages),
            "recovered_bytes": recording.recovered_bytes,
            "total_bytes": recording.total_bytes,
            "decode_failures": dict(data.decode_failures),
        },
        "session": {
            "scenario": (data.scenario or {}).get("name"),
            "seed": (data.scenario or {}).get("seed"),
            "sim_time_s": _s(sim1 - sim0),
            "wall_time_s": _s(wall1 - wall0),
            "ticks": len(data.clock),
            "agents": sorted({r["sender"] for r in dialogue_rows(data)} | set(tracks)),
        },
        "success": bool(pick_tasks) and all(t["success"] and t["picked_correct"] for t in pick_tasks),
        "tasks": tasks,
        "predictions": predictions,
        "prediction_calibration": calibration(predictions),
        "distance_m": {agent: round(path_length_m(track), 3) for agent, track in sorted(tracks.items())},
        "messages": message_stats(data),
        "dialogue": dialogue_rows(data),
        "figures": [],
    }
    if out_dir is not None:
        import json

        from recordings.figures import write_figures

        out_dir.mkdir(parents=True, exist_ok=True)
        report["figures"] = [str(p) for p in write_figures(data, report, tracks, out_dir)]
        (out_dir / "report.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return report


def report_text(report: dict) -> str:
    """A few human lines of the report (the JSON has everything)."""
    rec = report["recovery"]
    s = report["session"]
    lines = [
        f"file:     {report['file']}",
        "status:   "
        + (
            "complete"
            if rec["complete"]
            else f"TRUNCATED ({rec['error']}): recovered {rec['messages']} messages, "
            f"{rec['recovered_bytes']} of {rec['total_bytes']} bytes"
        ),
        f"session:  {s['scenario']} (seed {s['seed']}), {s['sim_time_s']} s sim, {s['wall_time_s']} s wall, "
        f"{s['ticks']} ticks",
        f"success:  {report['success']}",
    ]
    for t in report["tasks"]:
        lines.append(
            f"task {t['task_id']}: {t['action']} {t['symbol']!r}: {t['outcome']}, gesture "
            f"{'used' if t['used_gesture'] else 'not used'}, {t['attempts']} attempts, {t['rounds']} rounds, "
            f"{t['sim_time_s']} s sim; picked {t['picked_symbol']!r} (correct: {t['picked_correct']})"
        )
        for c in t["conversations"]:
            lines.append(
                f"  conversation {c['conversation_id']}: {c['outcome']} after {c['attempts']} attempts, "
                f"{c['rounds']} rounds, {c['sim_time_to_end_s']} s sim / {c['wall_time_to_end_s']} s wall; "
                f"anchored by truth: {c['anchored_symbol_truth']!r} (correct: {c['anchored_correct']})"
            )
            for o in c["observations"]:
                if o.get("pointed_symbol_truth") is not None:
                    lines.append(
                        f"    gesture {o['round']}.{o['attempt']}: the arm pointed at {o['pointed_symbol_truth']!r} "
                        f"({o['pointed_angle_deg']} deg off the ray; the target {o['target_angle_deg']} deg); "
                        f"observed: {'success' if o['success'] else o['failure_reason']}"
                    )
    for p in report["predictions"]:
        lines.append(
            f"plan {p['agent']} {p['planner']} round {p['round']}: P {p['predicted_success']:.2f} "
            f"(first attempt {'succeeded' if p['first_attempt_succeeded'] else 'failed'}), t_total "
            f"{p['predicted_t_total_s']:.1f} s predicted / {p['actual_total_s']} s actual, t_motion "
            f"{p['predicted_t_motion_s']:.1f} s / {p['actual_motion_s']} s"
        )
    lines.append("distance: " + ", ".join(f"{a} {d:.2f} m" for a, d in report["distance_m"].items()))
    for figure in report["figures"]:
        lines.append(f"figure:   {figure}")
    return "\n".join(lines) + "\n"
