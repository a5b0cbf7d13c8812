"""An overview image of a world: top-down map, perspective view, both robots' cameras.

For a person checking a scenario (``anchoring world --scenario S --snapshot out.png``); no bus.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from world_sim.camera import Intrinsics
from world_sim.sim import World


def look_at(eye_m: np.ndarray, target_m: np.ndarray) -> np.ndarray:
    """cam2world (OpenCV optical frame) of a camera at ``eye_m`` looking at ``target_m``, z up."""
    eye, target = np.asarray(eye_m, float), np.asarray(target_m, float)
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    cam2world = np.eye(4)
    cam2world[:3, 0], cam2world[:3, 1], cam2world[:3, 2], cam2world[:3, 3] = right, down, forward, eye
    return cam2world


def perspective_view(world: World, width_px: int = 640, height_px: int = 480) -> np.ndarray:
    """An RGB image of the whole workspace from a raised corner."""
    ws = world.scenario.workspace
    centre = np.array([(ws.x_min_m + ws.x_max_m) / 2, (ws.y_min_m + ws.y_max_m) / 2, 0.0])
    span = max(ws.x_max_m - ws.x_min_m, ws.y_max_m - ws.y_min_m)
    eye = centre + np.array([-0.55 * span, -0.75 * span, 0.6 * span])
    frame = world.render_view(look_at(eye, centre), Intrinsics.from_hfov(width_px, height_px, 55.0))
    return frame.rgb


def _draw_top_down(axes, world: World) -> None:
    from matplotlib.patches import Circle, Polygon, Rectangle, Wedge

    ws = world.scenario.workspace
    axes.add_patch(
        Rectangle(
            (ws.x_min_m, ws.y_min_m), ws.x_max_m - ws.x_min_m, ws.y_max_m - ws.y_min_m, fill=False, lw=1.5, color="0.3"
        )
    )
    for structure in world.scenario.structures:  # the prior map's walls and pillars
        footprint = structure.footprint()
        if structure.shape == "cylinder":
            patch = Circle((footprint.x_m, footprint.y_m), min(footprint.length_m, footprint.width_m) / 2)
        else:
            patch = Polygon(footprint.corners_m(), closed=True)
        patch.set(facecolor=structure.color_rgba[:3], edgecolor="0.2", lw=0.8, hatch="//")
        axes.add_patch(patch)
    truth = world.truth()
    for obj in truth["objects"]:
        spec = world.scenario.object_by_symbol(obj["symbol"])
        radius = 0.5 * math.hypot(obj["size_m"][0], obj["size_m"][1])
        axes.add_patch(Circle((obj["x_m"], obj["y_m"]), radius, color=spec.color_rgba[:3], ec="k", lw=0.5))
        axes.annotate(obj["symbol"], (obj["x_m"], obj["y_m"]), xytext=(6, 6), textcoords="offset points", fontsize=8)
    for agent_id, robot in truth["robots"].items():
        spec = world.scenario.gesturer if robot["role"] == "gesturer" else world.scenario.observer
        colour = "tab:blue" if robot["role"] == "gesturer" else "tab:orange"
        x, y, yaw = robot["x_m"], robot["y_m"], robot["yaw_rad"]
        fov = spec.camera.hfov_deg
        axes.add_patch(
            Wedge((x, y), 1.5, math.degrees(yaw) - fov / 2, math.degrees(yaw) + fov / 2, color=colour, alpha=0.12)
        )
        axes.add_patch(Circle((x, y), spec.footprint_radius_m, fill=False, color=colour, lw=1.5))
        axes.arrow(
            x, y, 0.35 * math.cos(yaw), 0.35 * math.sin(yaw), width=0.025, color=colour, length_includes_head=True
        )
        axes.annotate(
            f"{agent_id} ({'GA' if robot['role'] == 'gesturer' else 'OA'})",
            (x, y),
            xytext=(8, -14),
            textcoords="offset points",
            fontsize=8,
            color=colour,
        )
    margin = 0.2
    axes.set_xlim(ws.x_min_m - margin, ws.x_max_m + margin)
    axes.set_ylim(ws.y_min_m - margin, ws.y_max_m + margin)
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.grid(alpha=0.3)
    axes.set_title("top-down (footprints, 1.5 m camera wedges)")


def write_snapshot(world: World, path: str | Path, title: str | None = None) -> Path:
    """Write a PNG: top-down map, perspective view, the GA's and the OA's camera images."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(2, 2, figsize=(12, 9.5))
    _draw_top_down(axes[0, 0], world)
    axes[0, 1].imshow(perspective_view(world))
    axes[0, 1].set_title("perspective")
    ga, oa = world.render(world.gesturer_id), world.render(world.observer_id)
    axes[1, 0].imshow(ga.rgb)
    axes[1, 0].set_title(f"GA camera ({world.scenario.gesturer.camera.hfov_deg:g} deg HFOV)")
    axes[1, 1].imshow(oa.rgb)
    axes[1, 1].set_title(f"OA camera RGB ({world.scenario.observer.camera.hfov_deg:g} deg HFOV)")
    for ax in (axes[0, 1], axes[1, 0], axes[1, 1]):
        ax.set_xticks([])
        ax.set_yticks([])
    figure.suptitle(title or f"scenario {world.scenario.name!r} at t = {world.stamp_s:.2f} s")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path
