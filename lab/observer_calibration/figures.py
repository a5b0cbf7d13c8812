"""Figures of the calibration: trial outcomes (paper Fig. 5), the fitted detection model
(Fig. 6) and the object-model distance distributions. matplotlib, written as PNG files.

Polar maps put the gesturer at the centre facing up (alpha = 0 up, counter-clockwise, so its
left is on the left of the page), the distance to the observer as the radius in metres.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lab.observer_calibration.gesture_trials import DIRECTIONS_DEG, DISTANCES_M, TrialResult


def _polar_axes(fig, position: int, title: str):
    ax = fig.add_subplot(position, projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(1)
    ax.set_title(title, pad=14)
    return ax


def _radius_labels(ax) -> None:
    """Distance labels in metres along one spoke, readable on dark and light cells."""
    ax.set_rlabel_position(202.5)
    ax.set_yticks([0.4, 0.8, 1.2])
    ax.set_yticklabels(["0.4 m", "0.8 m", "1.2 m"], color="white", fontsize=8, fontweight="bold")


def _cell_edges() -> tuple[np.ndarray, np.ndarray]:
    step = np.deg2rad(22.5)
    theta = np.deg2rad(np.array(DIRECTIONS_DEG)) - step / 2
    theta = np.append(theta, theta[-1] + step)
    radius = np.array(DISTANCES_M) - 0.05
    return theta, np.append(radius, radius[-1] + 0.1)


def success_table(results: list[TrialResult], arm: str) -> np.ndarray:
    """(distances, directions) success rate of one arm's trials."""
    table = np.full((len(DISTANCES_M), len(DIRECTIONS_DEG)), np.nan)
    for i, d in enumerate(DISTANCES_M):
        for j, a in enumerate(DIRECTIONS_DEG):
            cell = [r.success for r in results if r.arm == arm and r.distance_m == d and r.direction_deg == a]
            if cell:
                table[i, j] = np.mean(cell)
    return table


def plot_trials(results: list[TrialResult], path: Path) -> None:
    """Fig. 5: success per (distance, view direction) for each arm, as a polar map and as
    success rate against view direction per distance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 10))
    theta, radius = _cell_edges()
    for column, arm in enumerate(("right", "left")):
        table = success_table(results, arm)
        ax = _polar_axes(fig, 221 + column, f"{arm} arm: observed success rate")
        mesh = ax.pcolormesh(theta, radius, table, cmap="viridis", vmin=0.0, vmax=1.0, shading="flat")
        _radius_labels(ax)
        fig.colorbar(mesh, ax=ax, fraction=0.046, pad=0.08, label="success rate (10 trials per cell)")
        line_ax = fig.add_subplot(223 + column)
        for i, d in enumerate(DISTANCES_M):
            if d >= 0.6:
                line_ax.plot(DIRECTIONS_DEG, table[i], marker="o", ms=3, label=f"{d:.1f} m")
        line_ax.set_xlabel("view direction alpha of the observer around the gesturer (deg, CCW, 0 = in front)")
        line_ax.set_ylabel("success rate")
        line_ax.set_xticks(np.arange(0, 361, 45))
        line_ax.set_ylim(-0.05, 1.05)
        line_ax.set_title(f"{arm} arm, by direction")
        line_ax.legend(fontsize=7, ncol=3)
    n = len(results)
    fig.suptitle(f"Gesture-detection calibration: {n} trials (success = gesture seen and its ray selects the target)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_model(model, path: Path) -> None:
    """Fig. 6: the fitted P(D | d, alpha) of each arm, as a polar map and against direction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 10))
    directions = np.deg2rad(np.linspace(0.0, 360.0, 145))
    distances = np.linspace(0.05, 1.5, 59)
    grid_d, grid_a = np.meshgrid(distances, directions, indexing="ij")
    for column, arm in enumerate(("right", "left")):
        p = model.predict_success(grid_d, grid_a, arm)
        ax = _polar_axes(fig, 221 + column, f"{arm} arm: GP P(D | d, alpha)")
        mesh = ax.pcolormesh(directions, distances, p, cmap="viridis", vmin=0.0, vmax=1.0, shading="nearest")
        _radius_labels(ax)
        fig.colorbar(mesh, ax=ax, fraction=0.046, pad=0.08, label="P(D)")
        line_ax = fig.add_subplot(223 + column)
        for d in (0.6, 0.8, 1.0, 1.2, 1.4):
            line_ax.plot(
                np.rad2deg(directions),
                model.predict_success(np.full_like(directions, d), directions, arm),
                label=f"{d:.1f} m",
            )
        line_ax.set_xlabel("view direction alpha (deg, CCW, 0 = in front of the gesturer)")
        line_ax.set_ylabel("P(D)")
        line_ax.set_xticks(np.arange(0, 361, 45))
        line_ax.set_ylim(-0.05, 1.05)
        line_ax.set_title(f"{arm} arm, by direction")
        line_ax.legend(fontsize=8)
    fig.suptitle("Gesture-detection model fitted on the calibration trials (GP classification, probit link)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_distances(studies, chosen_bins: int, theta: float, path: Path) -> None:
    """Same-object vs different-object L2 distances at the chosen bin count, and the best
    balanced error of every bin count."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chosen = next(s for s in studies if s.bins == chosen_bins)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    edges = np.linspace(0.0, np.sqrt(2.0), 60)
    left.hist(chosen.same, bins=edges, alpha=0.6, density=True, label=f"same object ({len(chosen.same)} pairs)")
    left.hist(
        chosen.different,
        bins=edges,
        alpha=0.6,
        density=True,
        label=f"different objects ({len(chosen.different)} pairs)",
    )
    left.axvline(theta, color="k", linestyle="--", label=f"theta = {theta:.3f}")
    left.set_xlabel(f"L2 distance between rg-chromaticity histograms ({chosen_bins} x {chosen_bins} bins)")
    left.set_ylabel("density")
    left.legend(loc="upper center")
    left.set_title("Demo objects across viewpoints and lighting")
    bins = [s.bins for s in studies]
    right.plot(bins, [100 * s.balanced_error for s in studies], marker="o", label="balanced error at best threshold")
    right.set_xlabel("bins per chromaticity axis")
    right.set_ylabel("balanced error (%)")
    twin = right.twinx()
    twin.plot(bins, [s.margin_ratio for s in studies], marker="s", color="tab:orange", label="margin ratio")
    twin.set_ylabel("p5(different) / p95(same)")
    right.set_title("Choice of bin count")
    right.legend(loc="center left")
    twin.legend(loc="center right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
