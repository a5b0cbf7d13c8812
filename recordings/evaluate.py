"""`anchoring evaluate FILE`: re-run the observer's pure perception on a recording, judge it
against truth, and say whether it would decide as the observer did.

Two depths, depending on what the recording holds (docs/recordings.md, "evaluate"):

- **frames**: ``anchoring.PerceptionInput`` messages on the observer's ``viz/perception/input``
  key carry the camera frames a decision ran on. The whole pipeline runs again:
  ``observe_gesture`` on the frames from before and during each gesture, and
  ``find_object_by_models`` on each detection frame with the models the re-run gestures
  built (or those of ``--store``). Each decision draws from the generator the observer drew
  from (perception/randomness.py: the seed, the step and the decision's stamp), so with the
  observer's seed a re-run is the very same computation: ``identical`` when outcome and
  selected centre equal the recorded ones exactly. Re-run outcome and selected object are
  also compared within ``SAME_OBJECT_RADIUS_M`` (``same_outcome``, ``same_object``: other
  seeds, other parameters), and the selected object with truth.
- **scene**: without frames (camera frames travel as query replies, which the recorder does
  not see), the observer's ``perception/gesture`` scenes still hold its pointing ray and the
  candidate clusters (as boxes). Then only the selection step runs again
  (``select_pointed`` on the ray and the box centres), and the recorded choice is judged
  against truth: which object it was, how far the seen ray was from the true arm direction,
  and whether the ray picks the requested object among the true object centres.

The report's ``same_decisions`` is True when every re-run decided as recorded (``identical``
counts the exact ones); the command exits 1 when one did not.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from protocol.messages import ObservationResult, PerceptionInput, TruthState
from protocol.messages.foxglove import SceneUpdate
from recordings.analyze import ANCHORED_MATCH_RADIUS_M, nearest_object, scene_selection
from recordings.gesture_truth import most_raised_arm, true_pointing_ray
from recordings.reader import Recording
from recordings.session_data import SessionData, load_session, only

SAME_OBJECT_RADIUS_M = 0.1
"""A re-run selection is the same object as the recorded one when their centres are this close."""


def _xy(value) -> tuple[float, float] | None:
    if value is None:
        return None
    return (float(value[0]), float(value[1]))


def _scenario_model(data: SessionData):
    from world_sim.scenario import ScenarioError, parse_scenario

    if data.scenario is None:
        return None
    try:
        return parse_scenario(data.scenario, source="recording attachment")
    except (ScenarioError, ValueError):
        return None


class _Truth:
    """Truth lookups: object centres, the true pointing ray of the gesturer's raised arm."""

    def __init__(self, data: SessionData) -> None:
        from world_sim.kinematics import default_gesturer_body, default_observer_body
        from world_sim.scene_viz import SceneViz

        self.data = data
        scenario = _scenario_model(data)
        self.scene = None
        if scenario is not None:
            self.scene = SceneViz(
                scenario,
                default_gesturer_body(math.radians(scenario.gesturer.camera.pitch_deg)),
                default_observer_body(math.radians(scenario.observer.camera.pitch_deg)),
            )

    def at(self, stamp_ns: int) -> TruthState | None:
        return self.data.truth_at(stamp_ns)

    def objects(self, stamp_ns: int) -> tuple[list[str | None], np.ndarray]:
        truth = self.at(stamp_ns)
        bodies = [b for b in (truth.bodies if truth else []) if b.body_kind == "object" and b.held_by is None]
        return [b.symbol for b in bodies], np.array([[b.x_m, b.y_m, b.z_m] for b in bodies]).reshape(-1, 3)

    def arm_direction(self, stamp_ns: int) -> np.ndarray | None:
        """Unit direction of the most raised arm of the gesturer (truth), or None."""
        truth = self.at(stamp_ns)
        if truth is None or self.scene is None:
            return None
        body = self.scene.gesturer_body
        ray = true_pointing_ray(truth, body, most_raised_arm(truth, body))
        return None if ray is None else ray[1]

    def judge(self, stamp_ns: int, xy_m: tuple[float, float] | None, symbol: str) -> dict:
        if xy_m is None:
            return {"selected_symbol_truth": None, "right_object": None}
        found, distance = nearest_object(self.at(stamp_ns), xy_m)
        if found is None or distance is None or distance > ANCHORED_MATCH_RADIUS_M:
            return {"selected_symbol_truth": None, "right_object": False, "distance_to_nearest_m": distance}
        return {"selected_symbol_truth": found, "right_object": found == symbol, "distance_to_nearest_m": distance}

    def ray_checks(
        self, stamp_ns: int, origin: np.ndarray, direction: np.ndarray, symbol: str, selection_params
    ) -> dict:
        from agents.observer.perception.gesture import PointingRay
        from agents.observer.perception.selection import select_pointed

        out: dict = {"ray_error_deg": None, "ray_selects_target_by_truth": None}
        true_direction = self.arm_direction(stamp_ns)
        if true_direction is not None:
            cosine = float(np.clip(direction @ true_direction, -1.0, 1.0))
            out["ray_error_deg"] = round(math.degrees(math.acos(cosine)), 2)
        symbols, centres = self.objects(stamp_ns)
        if len(symbols):
            ray = PointingRay(origin_m=origin, direction=direction, shoulder_end_m=origin - 0.1 * direction)
            by_truth = select_pointed(ray, centres, selection_params)
            selected = by_truth.index if by_truth.selected else None
            out["ray_selects_target_by_truth"] = selected is not None and symbols[selected] == symbol
        return out


def _same_object(a: tuple[float, float] | None, b: tuple[float, float] | None) -> bool | None:
    if a is None and b is None:
        return True
    if a is None or b is None:
        return False
    return math.dist(a, b) <= SAME_OBJECT_RADIUS_M


# -- frames: the full pipeline ------------------------------------------------------------------------
def _after_ambiguous(results: list, stamp_ns: int, sender: str) -> bool:
    """Whether the attempt a decision stamped ``stamp_ns`` by ``sender`` belongs to came after
    an ``ambiguous`` attempt of its round: the ObservationResult answering it (the first of
    the sender's at or after the stamp) has an earlier ambiguous one of the same conversation
    and round. The observer then takes a pick below ActivityParams.decisive_probability for
    ambiguous too (docs/observer.md, ObserveGesture)."""
    answer = next((r for r in results if r.stamp_ns >= stamp_ns and r.message.header.sender == sender), None)
    if answer is None:
        return False
    conversation, round_ = answer.message.header.conversation_id, answer.message.round
    return any(
        r.stamp_ns < answer.stamp_ns
        and r.message.header.sender == sender
        and r.message.header.conversation_id == conversation
        and r.message.round == round_
        and r.message.failure_reason == "ambiguous"
        for r in results
    )


def _evaluate_inputs(data: SessionData, truth: _Truth, params, seed: int, stored_models: dict) -> tuple[list, list]:
    from agents.observer.activities.base import ActivityParams
    from agents.observer.perception.object_model import ObjectModel
    from agents.observer.perception.pipeline import ObservationOutcome, find_object_by_models, observe_gesture
    from agents.observer.perception.randomness import perception_rng
    from agents.observer.world_link import frame_from_message

    decisive = ActivityParams().decisive_probability
    results = only(data.link, ObservationResult)
    models: dict[str, list] = {s: list(m) for s, m in stored_models.items()}
    gestures, detections = [], []
    t0 = data.sim_span_ns[0]
    for item in data.perception_inputs:
        message: PerceptionInput = item.message
        ga = message.ga_pose
        before = [frame_from_message(f, f.header.stamp_ns) for f in message.frames_before]
        during = [frame_from_message(f, f.header.stamp_ns) for f in message.frames_during]
        recorded_xy = None if message.selected_xy_m is None else (message.selected_xy_m.x_m, message.selected_xy_m.y_m)
        set_aside = tuple((p.x_m, p.y_m) for p in message.set_aside_xy_m or ())
        row = {
            "source": "frames",
            "sim_s": round((item.stamp_ns - t0) / 1e9, 3),
            "symbol": message.symbol,
            "round": message.round,
            "attempt": message.attempt,
            "recorded": {
                "outcome": message.decision,
                "selected_xy_m": recorded_xy,
                **truth.judge(item.stamp_ns, recorded_xy, message.symbol),
            },
        }
        if message.step == "gesture":
            if ga is None or not before:
                row["re_run"] = None
                row["note"] = "not re-run: no gesturer pose or no reference frame recorded"
                gestures.append(row)
                continue
            rng = perception_rng(seed, "gesture", message.header.stamp_ns)
            result = observe_gesture(before, during, ga, params, rng, set_aside)
            xy = None if result.target is None else _xy(result.target.centroid_m)
            outcome = result.outcome.value
            row["re_run"] = {
                "outcome": outcome,
                "selected_xy_m": xy,
                "confidence": round(result.detection.confidence, 3),
                "frames_seen": result.frames_seen,
                "candidates": len(result.objects),
                **truth.judge(item.stamp_ns, xy, message.symbol),
            }
            if result.detection.ray is not None:
                row["re_run"].update(
                    truth.ray_checks(
                        item.stamp_ns,
                        result.detection.ray.origin_m,
                        result.detection.ray.direction,
                        message.symbol,
                        params.selection,
                    )
                )
            # the model the observer stored: not one of a pick it took for ambiguous after all
            undecided = (
                result.selection is not None
                and result.selection.probability < decisive
                and _after_ambiguous(results, item.stamp_ns, message.header.sender)
            )
            if result.outcome is ObservationOutcome.SUCCESS and result.histogram is not None and not undecided:
                models.setdefault(message.symbol, []).append(ObjectModel(message.symbol, result.histogram))
            gestures.append(row)
        else:
            available = models.get(message.symbol, [])
            if not available:
                row["re_run"] = None
                row["note"] = (
                    f"not re-run: no model of {message.symbol!r} (none anchored in this recording; see --store)"
                )
                detections.append(row)
                continue
            rng = perception_rng(seed, "detection", message.header.stamp_ns)
            search = find_object_by_models(during[-1], available, ga, params, rng, set_aside)
            xy = None if search.target is None else _xy(search.target.centroid_m)
            outcome = "found" if search.found else "not_found"
            row["re_run"] = {
                "outcome": outcome,
                "selected_xy_m": xy,
                "candidates": len(search.objects),
                **truth.judge(item.stamp_ns, xy, message.symbol),
            }
            detections.append(row)
        rerun = row["re_run"]
        row["same_outcome"] = rerun["outcome"] == message.decision
        row["same_object"] = _same_object(recorded_xy, rerun["selected_xy_m"])
        row["identical"] = row["same_outcome"] and rerun["selected_xy_m"] == recorded_xy
    return gestures, detections


# -- scene: the selection step, and truth -------------------------------------------------------------
def _evaluate_scenes(data: SessionData, truth: _Truth, params) -> tuple[list, list]:
    from agents.observer.activities.base import ActivityParams
    from agents.observer.perception.gesture import PointingRay
    from agents.observer.perception.selection import select_pointed

    decisive = ActivityParams().decisive_probability
    t0 = data.sim_span_ns[0]
    results = only(data.link, ObservationResult)
    gestures, detections = [], []
    for item in data.viz:
        if not isinstance(item.message, SceneUpdate):
            continue
        is_gesture = item.key.endswith("/viz/perception/gesture")
        is_detection = item.key.endswith("/viz/perception/detection")
        if not (is_gesture or is_detection):
            continue
        selection = scene_selection(item.message)
        if selection is None:
            continue
        agent = data.keys.agent_of(item.key)
        recorded_xy = _xy(selection["selected_xy_m"])
        if is_detection:
            symbol = selection["label"] or None
            row = {
                "source": "scene",
                "sim_s": round((item.stamp_ns - t0) / 1e9, 3),
                "symbol": symbol,
                "recorded": {
                    "outcome": "found" if recorded_xy else "not_found",
                    "selected_xy_m": recorded_xy,
                    "candidates": len(selection["candidates_m"]),
                    **(truth.judge(item.stamp_ns, recorded_xy, symbol) if symbol else {}),
                },
                "re_run": None,
                "note": "not re-run: the colour models need the frames (no PerceptionInput recorded)",
            }
            detections.append(row)
            continue
        answer = next((r for r in results if r.stamp_ns >= item.stamp_ns and r.message.header.sender == agent), None)
        symbol = selection["label"].split(" (")[0] if selection["label"] else None
        if symbol is None:  # not selected: the symbol is the conversation's
            symbol = next(
                (
                    getattr(d.message, "symbol", None)
                    for d in reversed(data.link)
                    if d.stamp_ns <= item.stamp_ns and getattr(d.message, "symbol", None)
                ),
                None,
            )
        recorded_outcome = None
        if answer is not None:
            recorded_outcome = "success" if answer.message.success else (answer.message.failure_reason or "failed")
        row = {
            "source": "scene",
            "sim_s": round((item.stamp_ns - t0) / 1e9, 3),
            "symbol": symbol,
            "round": answer.message.round if answer else None,
            "attempt": answer.message.attempt if answer else None,
            "recorded": {
                "outcome": recorded_outcome,
                "selected_xy_m": recorded_xy,
                "candidates": len(selection["candidates_m"]),
                **truth.judge(item.stamp_ns, recorded_xy, symbol or ""),
            },
            "re_run": None,
        }
        if selection["ray_m"] is not None and selection["candidates_m"]:
            origin, end = (np.asarray(p, dtype=float) for p in selection["ray_m"])
            direction = (end - origin) / max(np.linalg.norm(end - origin), 1e-12)
            ray = PointingRay(origin_m=origin, direction=direction, shoulder_end_m=origin - 0.1 * direction)
            centres = np.asarray(selection["candidates_m"], dtype=float)
            chosen = select_pointed(ray, centres, params.selection)
            # after an ambiguous attempt of the round the observer takes a pick below the
            # decisive probability for ambiguous too
            undecided = (
                chosen.selected
                and chosen.probability < decisive
                and _after_ambiguous(results, item.stamp_ns, agent or "")
            )
            selected = chosen.selected and not undecided
            xy = _xy(centres[chosen.index]) if selected else None
            rerun = {
                "step": "selection",
                "outcome": "success"
                if selected
                else (
                    "ambiguous"
                    if undecided or (chosen.reason is not None and chosen.reason.value == "low_probability")
                    else "target_not_in_view"
                ),
                "selected_index": chosen.index if selected else None,
                "probability": round(chosen.probability, 3),
                "selected_xy_m": xy,
                **truth.judge(item.stamp_ns, xy, symbol or ""),
            }
            rerun.update(truth.ray_checks(item.stamp_ns, origin, direction, symbol or "", params.selection))
            row["re_run"] = rerun
            row["same_outcome"] = recorded_outcome is None or rerun["outcome"] == recorded_outcome
            row["same_object"] = (
                (chosen.index == selection["selected_index"])
                if selected and recorded_xy
                else (not selected and recorded_xy is None)
            )
            row["note"] = "selection re-run on the recorded ray and the candidate boxes' centres (no frames recorded)"
        else:
            row["note"] = "not re-run: no pointing ray was seen"
        gestures.append(row)
    return gestures, detections


def evaluate_recording(recording: Recording, seed: int = 0, store_path=None, params=None) -> dict:
    """The evaluation report (see the module doc); ``params`` defaults to the observer's shipped ones."""
    from agents.observer.activities.base import ActivityParams
    from agents.observer.perception.params import shipped_params

    data = load_session(recording)
    truth = _Truth(data)
    params = params or shipped_params()
    stored = _stored_models(store_path) if store_path else {}
    if data.perception_inputs:
        mode = "frames"
        gestures, detections = _evaluate_inputs(data, truth, params, seed, stored)
    else:
        mode = "scene"
        gestures, detections = _evaluate_scenes(data, truth, params)
    rows = gestures + detections
    rerun = [r for r in rows if r.get("re_run")]
    differing = [r for r in rerun if not (r.get("same_outcome") and r.get("same_object"))]
    right = [r for r in rerun if r["re_run"].get("right_object") is not None]
    return {
        "file": str(recording.path),
        "recovery": {
            "complete": recording.complete,
            "error": recording.error,
            "messages": len(recording.messages),
            "recovered_bytes": recording.recovered_bytes,
            "total_bytes": recording.total_bytes,
        },
        "mode": mode,
        "perception_inputs": len(data.perception_inputs),
        "gestures": gestures,
        "detections": detections,
        "re_run": len(rerun),
        "same_decisions": not differing,
        "identical": sum(bool(r.get("identical")) for r in rerun),
        "differing": [
            {
                "sim_s": r["sim_s"],
                "symbol": r["symbol"],
                "recorded": r["recorded"]["outcome"],
                "re_run": r["re_run"]["outcome"],
            }
            for r in differing
        ],
        "re_run_right_object": sum(bool(r["re_run"]["right_object"]) for r in right),
        "re_run_judged": len(right),
        "recorded_right_object": sum(bool(r["recorded"].get("right_object")) for r in rows),
        "params": {
            "selection_kappa": params.selection.kappa,
            "min_probability": params.selection.min_probability,
            "decisive_probability": ActivityParams().decisive_probability,
            "object_model_bins": params.object_model.bins,
            "theta": params.object_model.theta,
        },
    }


def _stored_models(path) -> dict:
    """symbol -> ObjectModels of an observer's anchor store file (any agent id)."""
    import json

    from agents.observer.anchor_store import AnchorStore
    from agents.observer.perception.object_model import ObjectModel

    document = json.loads(Path(path).read_text(encoding="utf-8"))
    agent_id = (document.get("content") or document).get("agent_id", "observer")
    store = AnchorStore.open(path, agent_id)
    return {s: [ObjectModel(s, r.model.arrays["histogram"]) for r in store.models(s)] for s in store.symbols()}


def evaluation_text(report: dict) -> str:
    rec = report["recovery"]
    lines = [
        f"file:     {report['file']}"
        + (
            ""
            if rec["complete"]
            else f" (TRUNCATED: {rec['error']}; recovered {rec['messages']} messages, {rec['recovered_bytes']} of "
            f"{rec['total_bytes']} bytes)"
        ),
        f"mode:     {report['mode']} ({report['perception_inputs']} PerceptionInput messages)",
    ]
    for kind in ("gestures", "detections"):
        for row in report[kind]:
            recorded, rerun = row["recorded"], row.get("re_run")
            text = (
                f"{kind[:-1]} at {row['sim_s']} s sim, {row['symbol']!r}: recorded {recorded['outcome']} "
                f"({recorded.get('selected_symbol_truth')!r} by truth)"
            )
            if rerun:
                text += (
                    f"; re-run {rerun['outcome']} ({rerun.get('selected_symbol_truth')!r} by truth); "
                    f"same decision: {bool(row.get('same_outcome') and row.get('same_object'))}"
                )
                if rerun.get("ray_error_deg") is not None:
                    text += f"; ray error {rerun['ray_error_deg']} deg"
            else:
                text += f"; {row.get('note', 'not re-run')}"
            lines.append(text)
    lines.append(
        f"re-run {report['re_run']} decision(s): "
        + ("all the same as recorded" if report["same_decisions"] else f"{len(report['differing'])} differ")
        + f" ({report['identical']} identical)"
        + f"; right object by truth: {report['re_run_right_object']} of {report['re_run_judged']}"
    )
    return "\n".join(lines) + "\n"
