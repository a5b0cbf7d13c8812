"""`anchoring calibrate`: the gesture-detection experiment, the GP fit, the object-model
study, figures, and the model files the observer ships (agents/observer/models/)."""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from agents.observer.perception.params import MODELS_DIR, PerceptionParams, save_object_model_params

DEMO_SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"
DETECTION_MODEL_FILE = "detection_model.json"
DETECTION_TRIALS_FILE = "detection_trials.csv"
GESTURE_TRIALS_FILE = "gesture_trials.csv"
OBJECT_PARAMS_FILE = "object_model_params.json"
FIGURES = ("fig5_detection_trials.png", "fig6_detection_model.png", "object_model_distances.png")


@dataclass(frozen=True)
class CalibrationSettings:
    """What to run: scenario, seed, workers, image size, how many trials and views."""

    out_dir: Path
    scenario: Path = DEMO_SCENARIO
    seed: int = 0
    workers: int = 2
    size_px: tuple[int, int] = (320, 240)
    trials_per_cell: int = 10
    study_views: int = 200
    test_views: int = 100
    gesture: bool = True
    objects: bool = True
    install_dir: Path | None = MODELS_DIR


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def gesture_summary(results) -> dict:
    """Headline numbers of a set of gesture trials."""
    seen = [r for r in results if r.seen]
    visible = [r for r in seen if r.target_in_view]
    errors = np.array([r.ray_error_deg for r in seen])
    return {
        "trials": len(results),
        "success_rate": float(np.mean([r.success for r in results])) if results else float("nan"),
        "seen_rate": len(seen) / len(results) if results else float("nan"),
        "ray_error_deg_median": float(np.median(errors)) if len(errors) else float("nan"),
        "ray_error_deg_p90": float(np.percentile(errors, 90)) if len(errors) else float("nan"),
        "selection_trials": len(visible),
        "selection_accuracy": float(np.mean([r.pipeline_correct for r in visible])) if visible else float("nan"),
        "gesture_ms_median": float(np.median([r.gesture_ms for r in results])) if results else float("nan"),
    }


def run_gesture(settings: CalibrationSettings) -> dict:
    from agents.planning.detection_gp import fit_detection_model, save_detection_model, save_trials
    from lab.observer_calibration import gesture_trials as gt
    from lab.observer_calibration.figures import plot_model, plot_trials
    from world_sim.scenario import load_scenario

    out = settings.out_dir
    symbols = tuple(o.symbol for o in load_scenario(settings.scenario).objects)
    specs = [s for s in gt.trial_grid(settings.seed, symbols) if s.repeat < settings.trials_per_cell]
    _log(f"calibration: {len(specs)} gesture trials on {settings.workers} worker(s) ...")
    start = time.perf_counter()
    results = gt.run_trials(specs, str(settings.scenario), settings.seed, settings.workers, size_px=settings.size_px)
    elapsed = time.perf_counter() - start
    gt.write_results(results, out / GESTURE_TRIALS_FILE)
    trials = gt.planning_trials(results)
    save_trials(trials, out / DETECTION_TRIALS_FILE)
    _log(f"calibration: trials done in {elapsed:.0f} s; fitting the detection GP (one per arm) ...")
    start = time.perf_counter()
    source = f"anchoring calibrate: {len(results)} trials, scenario {settings.scenario.name}, seed {settings.seed}"
    model = fit_detection_model(trials, mirror=False, source=source)
    fit_s = time.perf_counter() - start
    save_detection_model(model, out / DETECTION_MODEL_FILE)
    plot_trials(results, out / FIGURES[0])
    plot_model(model, out / FIGURES[1])
    summary = gesture_summary(results)
    summary.update({"wall_s": elapsed, "gp_fit_s": fit_s})
    for arm in ("right", "left"):
        gp = model.right if arm == "right" else model.left
        if gp is not None:  # a model fitted without mirroring has both arms
            summary[f"gp_{arm}"] = asdict(gp.hyper)
    return summary


def run_objects(settings: CalibrationSettings) -> dict:
    from lab.observer_calibration.figures import plot_distances
    from lab.observer_calibration.reid import choose_params, reid_score, render_views, study_bins

    _log(f"calibration: object models, {settings.study_views} study views ...")
    study_frames = render_views(str(settings.scenario), settings.seed, settings.study_views, settings.size_px)
    studies = study_bins(study_frames)
    chosen = choose_params(studies)
    _log(f"calibration: chose {chosen.bins} bins, theta {chosen.theta}; {settings.test_views} new views to score ...")
    test_frames = render_views(str(settings.scenario), settings.seed + 1000, settings.test_views, settings.size_px)
    score = reid_score(study_frames, test_frames, replace(PerceptionParams(), object_model=chosen))
    evidence = {
        "study_views": settings.study_views,
        "per_bins": [
            {
                "bins": s.bins,
                "same_pairs": len(s.same),
                "different_pairs": len(s.different),
                "same_p95": float(np.percentile(s.same, 95)),
                "different_p5": float(np.percentile(s.different, 5)),
                "best_threshold": s.threshold,
                "balanced_error": s.balanced_error,
                "margin_ratio": s.margin_ratio,
            }
            for s in studies
        ],
        "reid_on_new_views": asdict(score),
    }
    save_object_model_params(chosen, settings.out_dir / OBJECT_PARAMS_FILE, evidence)
    plot_distances(studies, chosen.bins, chosen.theta, settings.out_dir / FIGURES[2])
    return {"bins": chosen.bins, "theta": chosen.theta, "reid_precision": score.precision, "reid_recall": score.recall}


def _shown_path(path: Path) -> str:
    """A path relative to the repository when it is inside it (summaries are shipped)."""
    root = DEMO_SCENARIO.parents[1]
    try:
        return str(Path(path).resolve().relative_to(root))
    except ValueError:
        return str(path)


def calibrate(settings: CalibrationSettings) -> dict:
    """Run what ``settings`` asks for, write everything to ``out_dir``, install the model
    files (and figures) into ``install_dir`` unless it is None. Returns the summary."""
    settings.out_dir.mkdir(parents=True, exist_ok=True)
    summary: dict = {
        "scenario": _shown_path(settings.scenario),
        "seed": settings.seed,
        "size_px": list(settings.size_px),
    }
    if settings.gesture:
        summary["gesture"] = run_gesture(settings)
    if settings.objects:
        summary["objects"] = run_objects(settings)
    (settings.out_dir / "calibration_summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    if settings.install_dir is not None:
        install = Path(settings.install_dir)
        (install / "figures").mkdir(parents=True, exist_ok=True)
        names = []
        if settings.gesture:
            names += [DETECTION_MODEL_FILE, DETECTION_TRIALS_FILE, GESTURE_TRIALS_FILE]
        if settings.objects:
            names += [OBJECT_PARAMS_FILE]
        for name in names:
            shutil.copyfile(settings.out_dir / name, install / name)
        for name in FIGURES:
            if (settings.out_dir / name).exists():
                shutil.copyfile(settings.out_dir / name, install / "figures" / name)
        # A partial run (--skip-gesture / --skip-objects) updates its part of the summary only.
        installed = install / "calibration_summary.json"
        merged = json.loads(installed.read_text(encoding="utf-8")) if installed.exists() else {}
        merged.update(summary)
        installed.write_text(json.dumps(merged, indent=2) + "\n", encoding="utf-8")
        _log(f"calibration: installed model files into {install}")
    return summary
