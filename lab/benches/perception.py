"""`anchoring bench perception`: what the observer's perception costs and how good it is.

- ``gesture_ms_320`` / ``gesture_ms_640``: one during-gesture frame through the whole
  per-frame pipeline (cloud, floor, clustering, temporal differencing, line fit), median of
  repeated runs, interleaved across sizes, on frames rendered by the simulator at a typical
  observation pose. The
  reference cloud is built once per gesture and not counted. At 640 x 480 the pipeline
  samples every second pixel (PerceptionParams.max_cloud_width_px = 320);
  ``gesture_ms_640_every_pixel`` is the same frame with every pixel back-projected. Goal: >= 30 Hz at 320 x 240;
  the paper's system ran at about 3.3 Hz (``speedup_vs_paper`` = 303 ms / gesture_ms_320).
  The machine's 1-minute load average is reported with the numbers: the cores are shared,
  and ``gesture_cpu_ms_320`` (this process's CPU time per frame) is less sensitive to that.
- ``selection_accuracy``: on a seeded sample of the calibration trials (448 of 4480), among those where the
  gesture was seen and the target was in view, the share where the full pipeline selected
  the target's cluster (judged from truth).
- ``reid_precision`` / ``reid_recall``: models built from one set of views of the demo
  objects, searched for in new views (new poses and lighting) with the shipped bins and theta.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time
from dataclasses import replace

import numpy as np

from lab.observer_calibration.run import DEMO_SCENARIO, gesture_summary

PAPER_GESTURE_MS = 1000.0 / 3.3


def _log(progress: bool, message: str) -> None:
    if progress:
        print(message, file=sys.stderr, flush=True)


def gesture_scene(width_px: int, height_px: int, full_resolution: bool = False):
    """A typical observation at one image size, ready to time: the OA 1.1 m from the GA,
    45 deg to its right, the right arm pointing at the car. Returns a callable that runs the
    per-frame pipeline once; ``full_resolution`` back-projects every pixel instead of
    sampling down to the configured cloud width."""
    from agents.observer.perception.params import shipped_params
    from agents.observer.perception.pipeline import gesture_reference, observe_frame
    from lab.observer_calibration.sim_access import point_arm_at, positioning_pose, rest_arms, to_rgbd_frame
    from world_sim.scenario import load_scenario
    from world_sim.sim import World

    params = shipped_params()
    if full_resolution:
        params = replace(params, max_cloud_width_px=width_px)
    with World.from_scenario(load_scenario(DEMO_SCENARIO)) as world:
        ga, oa = world.gesturer_id, world.observer_id
        world.set_robot_pose(ga, 0.0, 0.0, 0.0, check=False)
        world.set_object_pose("car", 0.55, -0.35, 0.3, check=False)
        alpha = math.radians(-45.0)
        world.set_robot_pose(oa, 1.1 * math.cos(alpha), 1.1 * math.sin(alpha), alpha + math.pi, check=False)
        rest_arms(world)
        world.step()
        before = [to_rgbd_frame(world.render(oa, width_px, height_px))]
        point_arm_at(world, "right", world.object_centroid_world("car"))
        world.step()
        during = to_rgbd_frame(world.render(oa, width_px, height_px))
        ga_pose = positioning_pose(world, ga)
    rng = np.random.default_rng(0)
    reference = gesture_reference(before, ga_pose, params, rng)
    _, detection = observe_frame(reference, during, ga_pose, params, rng)
    if not detection.seen:
        raise RuntimeError(f"bench scene: the gesture was not seen ({detection.failure}); the bench is invalid")
    return lambda: observe_frame(reference, during, ga_pose, params, rng)


def gesture_frame_ms(repeats: int) -> dict[str, float]:
    """Median per-frame wall time per configuration, measured in interleaved rounds so that
    the load of a shared machine weighs on every configuration alike, and the median CPU
    time of this process per frame at 320 x 240 (less sensitive to other jobs)."""
    scenes = {
        "gesture_ms_320": gesture_scene(320, 240),
        "gesture_ms_640": gesture_scene(640, 480),
        "gesture_ms_640_every_pixel": gesture_scene(640, 480, full_resolution=True),
    }
    samples: dict[str, list[float]] = {name: [] for name in scenes}
    cpu_320: list[float] = []
    for _ in range(repeats):
        for name, run in scenes.items():
            start, start_cpu = time.perf_counter(), time.process_time()
            run()
            samples[name].append((time.perf_counter() - start) * 1000.0)
            if name == "gesture_ms_320":
                cpu_320.append((time.process_time() - start_cpu) * 1000.0)
    timing = {name: statistics.median(values) for name, values in samples.items()}
    timing["gesture_cpu_ms_320"] = statistics.median(cpu_320)
    return timing


def run_bench(trials: int = 448, views: int = 60, workers: int = 2, repeats: int = 30, progress: bool = True) -> dict:
    from agents.observer.perception.params import shipped_params
    from lab.observer_calibration import gesture_trials as gt
    from lab.observer_calibration.reid import reid_score, render_views
    from world_sim.scenario import load_scenario

    _log(progress, "bench perception: gesture pipeline timing ...")
    timing = gesture_frame_ms(repeats)
    ms_320 = timing["gesture_ms_320"]
    _log(progress, f"bench perception: {trials} calibration trials ...")
    symbols = tuple(o.symbol for o in load_scenario(DEMO_SCENARIO).objects)
    grid = gt.trial_grid(0, symbols)
    pick = np.random.default_rng(123).choice(len(grid), size=min(trials, len(grid)), replace=False)
    specs = [grid[i] for i in sorted(pick)]
    results = gt.run_trials(specs, str(DEMO_SCENARIO), 0, workers, progress=progress)
    summary = gesture_summary(results)
    _log(progress, f"bench perception: object re-identification on {views} + {views} views ...")
    params = shipped_params()
    model_frames = render_views(str(DEMO_SCENARIO), 5000, views, progress=progress)
    test_frames = render_views(str(DEMO_SCENARIO), 6000, views, progress=progress)
    score = reid_score(model_frames, test_frames, params)
    return {
        **{name: round(value, 3) for name, value in timing.items()},
        "gesture_hz_320": round(1000.0 / ms_320, 1),
        "goal_hz_320": 30.0,
        "speedup_vs_paper": round(PAPER_GESTURE_MS / ms_320, 1),
        "selection_accuracy": round(summary["selection_accuracy"], 4),
        "selection_trials": summary["selection_trials"],
        "detection_success_rate": round(summary["success_rate"], 4),
        "ray_error_deg_median": round(summary["ray_error_deg_median"], 2),
        "sampled_trials": len(results),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "reid_precision": round(score.precision, 4),
        "reid_recall": round(score.recall, 4),
        "reid_queries": score.queries,
        "object_model_bins": params.object_model.bins,
        "object_model_theta": params.object_model.theta,
    }
