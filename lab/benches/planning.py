"""`anchoring bench planning`: planner speed on the paper grids, against baselines measured
in the same run (see docs/planning.md for the numbers and their meaning)."""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from agents.planning.detection_gp import fit_detection_model, load_shipped_detection_model, synthetic_trials
from agents.planning.fov import build_fov_table
from agents.planning.gesture_plan import plan_pointing
from agents.planning.grid import Disc, GridSpec, build_occupancy
from agents.planning.lattice import MotionParams, motion_field
from agents.planning.observation_plan import plan_observation
from lab.benches.naive import heap_dijkstra, naive_per_cell_astar
from lab.figures.scenes import gesturer_scene, observer_scene


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - start) * 1e3)
    return statistics.median(samples)


def large_scene(seed: int = 0):
    """A 20 x 20 m grid at 0.05 m with 40 seeded random objects (the scaling case)."""
    rng = np.random.default_rng(seed)
    spec = GridSpec.from_bounds(0.0, 20.0, 0.0, 20.0, 0.05)
    xy = rng.uniform(1.0, 19.0, size=(40, 2))
    objects_xyz = np.column_stack([xy, np.full(len(xy), 0.05)])
    grid = build_occupancy(spec, [Disc(x, y, 0.08) for x, y in xy], 0.2)
    return grid, (0.5, 0.5, 0.0), objects_xyz


def run_benchmark(
    scenario_dir: Path, naive_cells: int | None = 400, progress: Callable[[str], None] = lambda s: None
) -> dict:
    from world_sim.scenario import load_scenario

    ga = gesturer_scene(load_scenario(scenario_dir / "paper_ga_5objects.yaml"))
    oa = observer_scene(load_scenario(scenario_dir / "paper_oa_case1.yaml"))
    model = load_shipped_detection_model()
    result: dict = {}

    progress("FOV table")
    result["fov_table_ms"] = _median_ms(build_fov_table, 3)
    table = build_fov_table()

    progress("GA plan on the paper grid")
    result["ga_plan_ms"] = _median_ms(lambda: plan_pointing(ga.grid, ga.start_pose, ga.objects_xyz, 2), 15)
    result["ga_motion_field_ms"] = _median_ms(lambda: motion_field(ga.grid, ga.start_pose, MotionParams()), 15)
    progress("OA plan on the paper grid")
    result["oa_plan_ms"] = _median_ms(
        lambda: plan_observation(oa.grid, oa.start_pose, oa.ga_pose, "right", model, table), 15
    )

    progress("GP fit on 4480 synthetic trials")
    trials = synthetic_trials(np.random.default_rng(0))
    start = time.perf_counter()
    fit_detection_model(trials)
    result["gp_fit_s"] = time.perf_counter() - start
    result["gp_fit_trials"] = len(trials)

    if naive_cells is not None and naive_cells < 1:
        raise ValueError(f"naive_cells must be at least 1, got {naive_cells}")
    spec = ga.grid.spec
    all_cells = [(iy, ix) for iy in range(spec.ny) for ix in range(spec.nx)]
    if naive_cells is not None and naive_cells < len(all_cells):
        rng = np.random.default_rng(1)
        cells = [all_cells[i] for i in rng.choice(len(all_cells), naive_cells, replace=False)]
    else:
        cells = all_cells
    progress(f"naive: one A* per cell on {len(cells)} of {len(all_cells)} cells (pure Python)")
    start = time.perf_counter()
    naive_per_cell_astar(ga.grid, ga.start_pose, MotionParams(), cells)
    measured_ms = (time.perf_counter() - start) * 1e3
    result["naive_astar_ms"] = measured_ms * len(all_cells) / len(cells)
    result["naive_astar_cells_measured"] = len(cells)
    result["naive_astar_cells_total"] = len(all_cells)
    result["naive_astar_extrapolated"] = len(cells) < len(all_cells)
    result["speedup_vs_naive"] = result["naive_astar_ms"] / result["ga_motion_field_ms"]
    result["speedup_vs_naive_full_plan"] = result["naive_astar_ms"] / result["ga_plan_ms"]
    progress("pure-Python single-source heap Dijkstra (same language as the naive A*)")
    result["heap_dijkstra_python_ms"] = _median_ms(lambda: heap_dijkstra(ga.grid, ga.start_pose, MotionParams()), 1)
    result["speedup_single_source_python"] = result["naive_astar_ms"] / result["heap_dijkstra_python_ms"]

    progress("GA plan on a 20 x 20 m grid at 0.05 m")
    grid, start_pose, objects_xyz = large_scene()
    result["ga_plan_large_ms"] = _median_ms(lambda: plan_pointing(grid, start_pose, objects_xyz, 0), 3)
    result["large_grid_cells"] = grid.spec.n_cells
    result["n_headings"] = 16
    result["goals"] = {
        "ga_plan_ms": "< 20",
        "oa_plan_ms": "< 20",
        "speedup_vs_naive": ">= 100",
        "ga_plan_large_ms": "< 2000",
    }
    result["goals_met"] = {
        "ga_plan_ms": result["ga_plan_ms"] < 20.0,
        "oa_plan_ms": result["oa_plan_ms"] < 20.0,
        "speedup_vs_naive": result["speedup_vs_naive"] >= 100.0,
        "ga_plan_large_ms": result["ga_plan_large_ms"] < 2000.0,
    }
    return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in result.items()}


def print_progress(message: str) -> None:
    print(f"[bench planning] {message}", file=sys.stderr, flush=True)
