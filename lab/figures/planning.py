"""Paper figures 8, 12-16, 18, 19 and figures.json from the shipped paper scenarios.

Not part of the pure core: it reads scenario files and writes PNGs (matplotlib, Agg).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents.planning.candidates import CandidatePose
from agents.planning.detection_gp import DetectionModel
from agents.planning.fov import FovTable, build_fov_table
from agents.planning.gesture_plan import PointingPlan, plan_pointing
from agents.planning.grid import GridSpec, OccupancyGrid
from agents.planning.objective import count_local_minima
from agents.planning.observation_plan import ObservationPlan, plan_observation
from lab.figures.scenes import GesturerScene, ObserverScene, gesturer_scene, observer_scene

GA_SCENARIO = "paper_ga_5objects.yaml"
OA_SCENARIOS = tuple(f"paper_oa_case{i}.yaml" for i in range(1, 5))


def default_detection_model_path() -> Path:
    """The observer's calibrated P(D) model (``anchoring calibrate``) when it exists, else
    the planning package's synthetic stand-in."""
    from agents.observer.perception.params import MODELS_DIR
    from agents.planning.detection_gp import shipped_model_path

    calibrated = MODELS_DIR / "detection_model.json"
    return calibrated if calibrated.exists() else shipped_model_path()


def default_scenario_dir() -> Path:
    """The repository's scenarios/ folder (next to the packages in a source checkout)."""
    return Path(__file__).resolve().parents[2] / "scenarios"


@dataclass(frozen=True)
class GaCase:
    symbol: str
    plan: PointingPlan


@dataclass(frozen=True)
class OaCase:
    name: str
    arm: str
    plan: ObservationPlan


def _candidate_json(c: CandidatePose) -> dict:
    return {
        "cell_iy_ix": list(c.cell),
        "x_m": round(c.x_m, 4),
        "y_m": round(c.y_m, 4),
        "heading_rad": round(c.yaw_rad, 4),
        "heading_deg": round(math.degrees(c.yaw_rad), 1),
        "success": round(c.success, 5),
        "t_motion_s": round(c.t_motion_s, 3),
        "t_point_s": round(c.t_point_s, 3),
        "t_total_s": round(c.t_total_s, 3),
    }


def _case_json(plan: PointingPlan | ObservationPlan) -> dict:
    active = plan.objective.active
    p_max = float(plan.success[active].max())
    return {
        "optimum": _candidate_json(plan.best),
        "max_success": _candidate_json(plan.max_success),
        "stay": _candidate_json(plan.stay),
        "optimum_is_max_success_cell": plan.best.cell == plan.max_success.cell,
        "n_local_minima_t_total": count_local_minima(plan.t_total_s),
        "n_cells_within_1pct_of_max_success": int(np.count_nonzero(active & (plan.success >= 0.99 * p_max))),
        "n_active_cells": int(np.count_nonzero(active)),
        "t_avg_motion_s": round(plan.objective.t_avg_motion_s, 3),
        "n_avg": round(plan.objective.n_avg, 4),
        "t_rest_s": round(plan.objective.t_rest_s, 3),
    }


def compute_cases(
    scenario_dir: Path, detection_model: DetectionModel, fov_table: FovTable, progress: Callable[[str], None]
) -> tuple[GesturerScene, list[GaCase], list[ObserverScene], list[OaCase]]:
    from world_sim.scenario import load_scenario

    ga_scenario = load_scenario(scenario_dir / GA_SCENARIO)
    scene = gesturer_scene(ga_scenario)
    ga_cases: list[GaCase] = []
    for index, symbol in enumerate(scene.symbols):
        progress(f"GA plan for target {symbol!r}")
        ga_cases.append(GaCase(symbol, plan_pointing(scene.grid, scene.start_pose, scene.objects_xyz, index)))
    oa_cases: list[OaCase] = []
    oa_scenes: list[ObserverScene] = []
    for name in OA_SCENARIOS:
        oa_scene = observer_scene(load_scenario(scenario_dir / name))
        oa_scenes.append(oa_scene)
        for arm in ("right", "left"):
            progress(f"OA plan for {name} ({arm} arm)")
            plan = plan_observation(
                oa_scene.grid, oa_scene.start_pose, oa_scene.ga_pose, arm, detection_model, fov_table
            )
            oa_cases.append(OaCase(name.removesuffix(".yaml").removeprefix("paper_oa_"), arm, plan))
    return scene, ga_cases, oa_scenes, oa_cases


# ----------------------------------------------------------------------------- drawing


def _axes_m(ax, spec: GridSpec, title: str) -> None:
    ax.set_xlim(spec.x_min_m, spec.x_max_m)
    ax.set_ylim(spec.y_min_m, spec.y_max_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)


def _map(fig, ax, spec: GridSpec, values: np.ndarray, label: str, cmap: str = "viridis", vmin=None, vmax=None):
    shown = np.ma.masked_invalid(np.where(np.isfinite(values), values, np.nan))
    image = ax.imshow(
        shown, origin="lower", extent=spec.extent_m, cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest"
    )
    fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label=label)
    return image


def _occupied(ax, grid: OccupancyGrid) -> None:
    overlay = np.ma.masked_where(~grid.occupied, np.ones(grid.spec.shape))
    ax.imshow(
        overlay,
        origin="lower",
        extent=grid.spec.extent_m,
        cmap="Greys",
        vmin=0,
        vmax=1.4,
        alpha=0.55,
        interpolation="nearest",
    )


def _arrow(ax, x, y, yaw, colour, length=0.3, label=None) -> None:
    ax.annotate(
        "",
        xy=(x + length * math.cos(yaw), y + length * math.sin(yaw)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 2},
    )
    if label:
        ax.plot([], [], color=colour, lw=2, label=label)


def _path(ax, path, colour="black") -> None:
    xs, ys = [p[0] for p in path], [p[1] for p in path]
    ax.plot(xs, ys, color=colour, lw=1.5)


def _objects(ax, objects_xyz: np.ndarray, target: int | None = None) -> None:
    ax.plot(objects_xyz[:, 0], objects_xyz[:, 1], "kx", ms=7, mew=2)
    if target is not None:
        ax.plot(objects_xyz[target, 0], objects_xyz[target, 1], "o", mfc="none", mec="red", ms=12, mew=2)


def _ga_marker(ax, ga_pose, fov_deg=61.0, range_m=1.5) -> None:
    x, y, yaw = ga_pose
    ax.plot([x], [y], marker="*", color="magenta", ms=14, mec="k")
    for side in (-1, 1):
        a = yaw + side * math.radians(fov_deg / 2)
        ax.plot(
            [x, x + range_m * math.cos(a)], [y, y + range_m * math.sin(a)], color="red" if side > 0 else "blue", lw=1
        )


def draw_all(
    out: Path,
    scene: GesturerScene,
    ga_cases: list[GaCase],
    oa_scenes: list[ObserverScene],
    oa_cases: list[OaCase],
    fov_table: FovTable,
    synthetic: bool,
    progress: Callable[[str], None],
) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[str] = []

    def save(fig, name: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(name)
        progress(f"wrote {out / name}")

    spec = scene.grid.spec
    n_ga = len(ga_cases)
    synth_note = " (synthetic P(D) data)" if synthetic else " (calibrated P(D))"

    # Fig. 8: FOV overlap table and best heading.
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    _map(fig, axes[0], fov_table.spec, fov_table.overlap, "P(O): share of the GA's FOV seen", "gray", 0, 1)
    beta_deg = np.where(fov_table.overlap > 0, np.degrees(fov_table.beta_rad), np.nan)
    _map(fig, axes[1], fov_table.spec, beta_deg, "best OA heading beta (deg, CCW from +x)", "twilight", -180, 180)
    for ax, title in zip(
        axes, ("Fig. 8 (left): max FOV overlap P(O|cell), eq 12", "Fig. 8 (right): optimal OA heading beta")
    ):
        _ga_marker(ax, (0.0, 0.0, 0.0))
        _axes_m(ax, fov_table.spec, title)
    save(fig, "fig08_fov_overlap.png")

    def ga_panels(
        name: str,
        title: str,
        values: Callable[[GaCase], np.ndarray],
        label: str,
        extra=None,
        cmap="viridis",
        vmin=None,
        vmax=None,
    ):
        fig, axes = plt.subplots(1, n_ga, figsize=(4.2 * n_ga, 4.0))
        for ax, case in zip(np.atleast_1d(axes), ga_cases):
            _map(fig, ax, spec, values(case), label, cmap, vmin, vmax)
            _occupied(ax, scene.grid)
            _objects(ax, scene.objects_xyz, case.plan.target_index)
            if extra:
                extra(ax, case)
            _axes_m(ax, spec, f"{title}: target {case.symbol!r}")
        save(fig, name)

    ga_panels(
        "fig12_success_maps.png", "Fig. 12 P(s), eq 3", lambda c: c.plan.success, "P(s) (probability)", vmin=0, vmax=1
    )

    # Fig. 13: lattice paths to many cells and the motion-time map (target-independent).
    plan0 = ga_cases[0].plan
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    t_any = plan0.t_motion_any_heading_s
    reach = np.isfinite(t_any)
    heading_any = np.argmin(plan0.motion.cost_s, axis=2)
    for iy in range(2, spec.ny, 5):
        for ix in range(2, spec.nx, 5):
            if reach[iy, ix]:
                _path(axes[0], plan0.motion.path_to(iy, ix, int(heading_any[iy, ix])), "tab:blue")
    _occupied(axes[0], scene.grid)
    _objects(axes[0], scene.objects_xyz)
    _arrow(axes[0], *scene.start_pose, "green")
    _axes_m(axes[0], spec, "Fig. 13 (left): time-optimal lattice paths (16 headings)")
    _map(fig, axes[1], spec, t_any, "t_motion (s)")
    _occupied(axes[1], scene.grid)
    _arrow(axes[1], *scene.start_pose, "green")
    _axes_m(axes[1], spec, "Fig. 13 (right): motion time to each cell, eq 5")
    save(fig, "fig13_motion_cost.png")

    ga_panels("fig14_t_point.png", "Fig. 14 t_point", lambda c: c.plan.t_point_s, "t_point (s)")

    def optimum_overlay(ax, case) -> None:
        plan = case.plan
        _path(ax, plan.best.path)
        _arrow(ax, *scene.start_pose, "green")
        _arrow(ax, plan.best.x_m, plan.best.y_m, plan.best.yaw_rad, "red")
        ax.plot(plan.max_success.x_m, plan.max_success.y_m, marker="P", color="orange", ms=10, mec="k", ls="none")

    ga_panels(
        "fig15_t_total.png",
        "Fig. 15 t_total, eq 4",
        lambda c: c.plan.t_total_s,
        "t_total (s)",
        optimum_overlay,
        "viridis_r",
    )

    # Fig. 16: P(D and O) per arm, from case 1's scene (it does not depend on the start).
    oa_spec = oa_cases[0].plan.spec
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, case in zip(axes, oa_cases[:2]):
        _map(fig, ax, oa_spec, case.plan.success, "P(D and O) (probability)", "magma", 0, 1)
        _occupied(ax, oa_scenes[0].grid)
        _ga_marker(ax, case.plan.ga_pose)
        _objects(ax, oa_scenes[0].objects_xyz)
        _axes_m(ax, oa_spec, f"Fig. 16: P(D and O), GA points with its {case.arm} arm{synth_note}")
    save(fig, "fig16_observation_success.png")

    for fig_no, arm in (("18", "right"), ("19", "left")):
        cases = [c for c in oa_cases if c.arm == arm]
        fig, axes = plt.subplots(1, len(cases), figsize=(4.4 * len(cases), 4.2))
        for ax, case, oa_scene in zip(axes, cases, oa_scenes):
            plan = case.plan
            _map(fig, ax, oa_spec, plan.t_total_s, "t_total (s)", "viridis_r")
            _occupied(ax, oa_scene.grid)
            _ga_marker(ax, plan.ga_pose)
            _objects(ax, oa_scene.objects_xyz)
            _path(ax, plan.best.path)
            _arrow(ax, *oa_scene.start_pose, "green", length=0.45)
            _arrow(ax, plan.best.x_m, plan.best.y_m, plan.best.yaw_rad, "red", length=0.45)
            ax.plot(plan.max_success.x_m, plan.max_success.y_m, marker="P", color="orange", ms=10, mec="k", ls="none")
            _axes_m(ax, oa_spec, f"Fig. {fig_no}: OA t_total, {case.name}, {arm} arm{synth_note}")
        save(fig, f"fig{fig_no}_oa_t_total_{arm}_arm.png")
    return written


def make_figures(
    out: Path, scenario_dir: Path, detection_model: DetectionModel, progress: Callable[[str], None] = print
) -> dict:
    """Compute every case, write the PNGs and figures.json into ``out``; returns the JSON."""
    out.mkdir(parents=True, exist_ok=True)
    progress("building the FOV table (eq 12)")
    fov_table = build_fov_table()
    scene, ga_cases, oa_scenes, oa_cases = compute_cases(scenario_dir, detection_model, fov_table, progress)
    files = draw_all(out, scene, ga_cases, oa_scenes, oa_cases, fov_table, detection_model.synthetic, progress)
    ga_json = [{"figure": "fig15", "scenario": GA_SCENARIO, "case": c.symbol, **_case_json(c.plan)} for c in ga_cases]
    oa_json = [
        {
            "figure": "fig18" if c.arm == "right" else "fig19",
            "scenario": f"paper_oa_{c.name}.yaml",
            "case": c.name,
            "arm": c.arm,
            **_case_json(c.plan),
        }
        for c in oa_cases
    ]
    summary = {
        "ga_cases_with_several_near_equal_success_optima": [
            c["case"] for c in ga_json if c["n_cells_within_1pct_of_max_success"] > 1
        ],
        "cases_where_optimum_is_not_max_success_cell": [
            f"{c['case']}" + (f" ({c['arm']} arm)" if "arm" in c else "")
            for c in ga_json + oa_json
            if not c["optimum_is_max_success_cell"]
        ],
        "oa_cases_with_multiple_local_minima": [
            f"{c['case']} ({c['arm']} arm)" for c in oa_json if c["n_local_minima_t_total"] > 1
        ],
    }
    document = {
        "detection_model": {
            "synthetic": detection_model.synthetic,
            "source": detection_model.source,
            "mirrored": detection_model.mirrored,
        },
        "figures": files,
        "ga_cases": ga_json,
        "oa_cases": oa_json,
        "qualitative_checks": summary,
    }
    (out / "figures.json").write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    progress(f"wrote {out / 'figures.json'}")
    return document
