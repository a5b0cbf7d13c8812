"""Figures of one analyzed session (matplotlib, Agg backend: no display needed).

- ``sequence.png``: the dialogue as a sequence diagram, one lane per agent (and the operator),
  one row per message in the order received, the simulation time of each row on the left.
- ``trajectories.png``: each plan's cost map (the ``t_total`` grid when published, else
  another grid of that plan) with the true trajectories of both robots during the plan's
  round, the planned path, start, goal and max-success goal, and the objects (truth).
- ``overview.png``: the whole session's true trajectories over the workspace.
- ``predictions.png``: predicted success and t_total per plan against what happened.
- ``messages.png``: messages per key and their latency after their tick.
"""

from __future__ import annotations

import base64
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from protocol.messages import Grid, TaskRequest, TaskResult
from recordings.session_data import SessionData, only

ROBOT_COLOURS = {"gesturer": "tab:blue", "observer": "tab:orange"}


def grid_array(grid: Grid) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """A float32 foxglove.Grid as (rows, cols) values and its imshow extent (world metres)."""
    raw = grid.data if isinstance(grid.data, bytes | bytearray) else base64.b64decode(grid.data)
    rows = len(raw) // grid.row_stride
    values = np.frombuffer(raw[: rows * grid.row_stride], dtype="<f4").reshape(rows, grid.row_stride // 4)
    values = values[:, : grid.column_count]
    x0, y0 = grid.pose.position.x, grid.pose.position.y
    return values, (x0, x0 + grid.column_count * grid.cell_size.x, y0, y0 + rows * grid.cell_size.y)


def _object_colour(specs: dict, symbol: str | None):
    rgba = specs.get(symbol, {}).get("color_rgba")
    return tuple(rgba[:3]) if rgba else (0.4, 0.4, 0.4)


def _draw_objects(ax, data: SessionData, stamp_ns: int) -> None:
    truth = data.truth_at(stamp_ns)
    if truth is None:
        return
    specs = data.object_specs()
    for body in truth.bodies:
        if body.body_kind == "object":
            ax.scatter(
                [body.x_m], [body.y_m], s=60, color=_object_colour(specs, body.symbol), edgecolor="black", zorder=4
            )
            ax.annotate(body.symbol, (body.x_m, body.y_m), textcoords="offset points", xytext=(5, 5), fontsize=7)


def _draw_tracks(ax, tracks: dict, start_ns: int | None = None, end_ns: int | None = None) -> None:
    for agent, track in sorted(tracks.items()):
        points = [
            (x, y) for t, x, y, _ in track if (start_ns is None or t >= start_ns) and (end_ns is None or t <= end_ns)
        ]
        if not points:
            continue
        xy = np.array(points)
        colour = ROBOT_COLOURS.get(agent, "tab:gray")
        ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=3, alpha=0.9, label=f"{agent} (truth)", zorder=3)
        ax.scatter(xy[-1:, 0], xy[-1:, 1], marker="s", color=colour, zorder=5)


def _workspace_limits(ax, data: SessionData) -> None:
    workspace = (data.scenario or {}).get("workspace")
    if isinstance(workspace, dict):
        ax.set_xlim(workspace.get("x_min_m", -2), workspace.get("x_max_m", 2))
        ax.set_ylim(workspace.get("y_min_m", -2), workspace.get("y_max_m", 2))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def sequence_figure(data: SessionData, report: dict, path: Path) -> Path:
    rows = []
    for item in data.link:
        m = item.message
        round_, attempt = getattr(m, "round", None), getattr(m, "attempt", None)
        label = getattr(m, "kind", type(m).__name__) + ("" if round_ is None else f" r{round_}")
        label += "" if attempt is None else f"a{attempt}"
        for name in ("success", "accepted", "outcome"):
            if getattr(m, name, None) is not None:
                label += f" {name}={getattr(m, name)}"
        rows.append((item.stamp_ns, item.log_ns, m.header.sender, data.keys.agent_of(item.key), label))
    for item in data.task_requests + data.task_results:
        m = item.message
        if isinstance(m, TaskRequest):
            rows.append(
                (item.stamp_ns, item.log_ns, m.header.sender, data.keys.agent_of(item.key), f"TaskRequest {m.symbol}")
            )
        elif isinstance(m, TaskResult):
            rows.append((item.stamp_ns, item.log_ns, m.header.sender, "operator", f"TaskResult {m.outcome}"))
    rows.sort(key=lambda r: (r[0], r[1]))
    agents = sorted({r[2] for r in rows} | {r[3] for r in rows if r[3]}, key=lambda a: (a != "operator", a))
    lanes = {agent: i for i, agent in enumerate(agents)}
    height = max(3.0, 0.32 * len(rows) + 1.5)
    fig, ax = plt.subplots(figsize=(8, height))
    for lane in lanes.values():
        ax.axvline(lane, color="0.8", lw=1, zorder=0)
    t0 = data.sim_span_ns[0]
    for index, (stamp, _, sender, receiver, label) in enumerate(rows):
        y = -index
        a, b = lanes.get(sender, 0), lanes.get(receiver, lanes.get(sender, 0))
        ax.annotate(
            "", xy=(b, y), xytext=(a, y), arrowprops={"arrowstyle": "->", "color": "tab:blue" if a < b else "tab:red"}
        )
        ax.text((a + b) / 2, y + 0.12, label, ha="center", va="bottom", fontsize=7)
        ax.text(-0.6, y, f"{(stamp - t0) / 1e9:7.2f} s", ha="right", va="center", fontsize=7, family="monospace")
    ax.set_xticks(list(lanes.values()), list(lanes.keys()))
    ax.xaxis.tick_top()
    ax.set_yticks([])
    ax.set_xlim(-1.6, max(len(lanes) - 0.5, 1.5))
    ax.set_ylim(-len(rows) - 0.5, 1.0)
    for side in ("left", "right", "bottom"):
        ax.spines[side].set_visible(False)
    ax.set_title(f"dialogue ({len(rows)} messages; simulation time on the left)", fontsize=9, pad=20)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plan_grid(data: SessionData, agent: str, stamp_ns: int) -> tuple[str, Grid] | None:
    candidates = [d for d in only(data.viz, Grid) if data.keys.agent_of(d.key) == agent and d.stamp_ns == stamp_ns]
    if not candidates:
        return None
    preferred = sorted(candidates, key=lambda d: (not d.key.endswith(("t_total", "total_time")), d.key))[0]
    return preferred.key.rsplit("/viz/", 1)[-1], preferred.message


def trajectories_figure(data: SessionData, report: dict, tracks: dict, path: Path) -> Path:
    plans = report["predictions"]
    count = max(1, len(plans))
    columns = min(count, 2)
    rows = math.ceil(count / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.2 * columns, 5.6 * rows), squeeze=False)
    if not plans:
        ax = axes[0][0]
        _draw_tracks(ax, tracks)
        _draw_objects(ax, data, data.sim_span_ns[0])
        _workspace_limits(ax, data)
        ax.set_title("no plans in the recording: trajectories only", fontsize=9)
    for ax, plan in zip(axes.flat, plans):
        stamp = plan["stamp_ns"]
        found = _plan_grid(data, plan["agent"], stamp)
        if found is not None:
            name, grid = found
            values, extent = grid_array(grid)
            finite = values[np.isfinite(values)]
            vmax = float(np.percentile(finite, 95)) if finite.size else 1.0
            image = ax.imshow(values, origin="lower", extent=extent, cmap="viridis", vmax=vmax, alpha=0.85, zorder=1)
            fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label=f"{name} ({grid.fields[0].name})")
        end_s = plan["actual_total_s"]
        end_ns = stamp + int(end_s * 1e9) if end_s is not None else None
        _draw_tracks(ax, tracks, stamp, end_ns)
        _draw_objects(ax, data, stamp)
        if plan["path"]:
            xy = np.array(plan["path"])
            ax.plot(xy[:, 0], xy[:, 1], ":", color="black", lw=1.2, label="planned path", zorder=4)
        ax.scatter(
            [plan["start"]["x_m"]],
            [plan["start"]["y_m"]],
            marker="o",
            color="white",
            edgecolor="black",
            zorder=6,
            label="start",
        )
        ax.scatter(
            [plan["goal"]["x_m"]],
            [plan["goal"]["y_m"]],
            marker="*",
            s=160,
            color="red",
            edgecolor="black",
            zorder=6,
            label="goal",
        )
        if plan["max_success_goal"]:
            g = plan["max_success_goal"]
            ax.scatter(
                [g["x_m"]],
                [g["y_m"]],
                marker="P",
                s=80,
                color="magenta",
                edgecolor="black",
                zorder=6,
                label="max-success goal",
            )
        _workspace_limits(ax, data)
        ax.set_title(
            f"{plan['agent']} {plan['planner']} plan, round {plan['round']}: P {plan['predicted_success']:.2f}, "
            f"t_total {plan['predicted_t_total_s']:.1f} s (actual {end_s} s)",
            fontsize=8,
        )
        ax.legend(fontsize=6, loc="upper right")
    for ax in list(axes.flat)[len(plans) :] if plans else []:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def overview_figure(data: SessionData, report: dict, tracks: dict, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6, 6))
    _draw_tracks(ax, tracks)
    _draw_objects(ax, data, data.sim_span_ns[0])
    _workspace_limits(ax, data)
    ax.set_title("whole session: true trajectories, objects at the start", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def predictions_figure(report: dict, path: Path) -> Path:
    plans = report["predictions"]
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    labels = [f"{p['agent']}\n{p['planner']} r{p['round']}" for p in plans]
    x = np.arange(len(plans))
    left.bar(x - 0.2, [p["predicted_success"] for p in plans], 0.4, label="predicted P(success)")
    left.bar(
        x + 0.2, [1.0 if p["first_attempt_succeeded"] else 0.0 for p in plans], 0.4, label="first attempt succeeded"
    )
    left.set_xticks(x, labels, fontsize=7)
    left.set_ylim(0, 1.05)
    left.legend(fontsize=7)
    left.set_title("success: predicted vs what happened", fontsize=9)
    right.bar(x - 0.2, [p["predicted_t_total_s"] for p in plans], 0.4, label="predicted t_total (s)")
    right.bar(x + 0.2, [p["actual_total_s"] or 0.0 for p in plans], 0.4, label="plan to end of round (s, sim)")
    right.set_xticks(x, labels, fontsize=7)
    right.legend(fontsize=7)
    right.set_title("time: predicted vs simulation time taken", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def messages_figure(report: dict, path: Path) -> Path:
    stats = report["messages"]
    keys = sorted(stats)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, max(3.0, 0.25 * len(keys) + 1)), sharey=True)
    y = np.arange(len(keys))
    left.barh(y, [stats[k]["messages"] for k in keys], color="tab:gray")
    left.set_xscale("log")
    left.set_yticks(y, [k.split("/", 1)[-1] for k in keys], fontsize=7)
    left.set_xlabel("messages")
    p50 = [(stats[k]["latency_ms"] or {}).get("p50", np.nan) for k in keys]
    p95 = [(stats[k]["latency_ms"] or {}).get("p95", np.nan) for k in keys]
    right.barh(y - 0.2, p50, 0.4, label="p50")
    right.barh(y + 0.2, p95, 0.4, label="p95")
    right.set_xlabel("latency after its tick's Clock (ms, wall)")
    right.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_figures(data: SessionData, report: dict, tracks: dict, out_dir: Path) -> list[Path]:
    return [
        sequence_figure(data, report, out_dir / "sequence.png"),
        trajectories_figure(data, report, tracks, out_dir / "trajectories.png"),
        overview_figure(data, report, tracks, out_dir / "overview.png"),
        predictions_figure(report, out_dir / "predictions.png"),
        messages_figure(report, out_dir / "messages.png"),
    ]
