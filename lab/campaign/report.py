"""From rows to report.json, report.md and plots (``anchoring campaign report DIR`` rebuilds them).

A task counts when it ran (outcome other than ``not_run``); it is a success when the observer
succeeded and truth says it picked the right object. Rates carry 95 % Wilson intervals
(lab/campaign/stats.py). ``overall``, ``families.<name>`` and, where several planner pairs
ran, ``planners.<g>/<o>`` and ``families.<name>.planners.<g>/<o>`` each hold the same fields,
so scripts can read any level the same way.
"""

from __future__ import annotations

import json
import textwrap
from collections import Counter
from pathlib import Path

import numpy as np

from lab.campaign.rows import classified
from lab.campaign.stats import brier, percentile, reliability_bins, wilson

SIDES = ("gesturer", "observer")
"""The sides issues 14 and 15 set goals on: the share of sessions with a task failed on each."""


def _planners(row: dict) -> str:
    return f"{row['gesturer_planner']}/{row['observer_planner']}"


def group_stats(rows: list[dict]) -> dict:
    ran = [r for r in rows if r["outcome"] != "not_run"]
    successes = sum(bool(r["success"]) for r in ran)
    low, high = wilson(successes, len(ran))
    sessions = {r["session"] for r in rows}
    session_ok = {r["session"] for r in rows if r["session_success"]}
    crashed = {r["session"] for r in rows if r["outcome"] == "crashed"}
    hung = {r["session"] for r in rows if r["outcome"] == "hung"}
    anchor = [
        r["time_to_anchor_s"] for r in ran if r["time_to_anchor_s"] is not None and r["anchored_correct"] is not False
    ]
    result = [r["time_to_result_s"] for r in ran if r["success"] and r["time_to_result_s"] is not None]
    reasons = Counter(r["reason_class"] or r["outcome"] for r in ran if not r["success"])
    sides = Counter(r["failure_side"] or "none" for r in ran if not r["success"])
    attempts = [r["attempts"] for r in ran if r["attempts"] is not None]
    rounds = [r["rounds"] for r in ran if r["rounds"] is not None]
    side_sessions = {}
    for side in SIDES:
        failed = {r["session"] for r in ran if not r["success"] and r["failure_side"] == side}
        side_low, side_high = wilson(len(failed), len(sessions))
        side_sessions[side] = {
            "sessions": len(failed),
            "rate": round(len(failed) / len(sessions), 4) if sessions else None,
            "wilson_low": side_low,
            "wilson_high": side_high,
        }
    return {
        "sessions": len(sessions),
        "tasks": len(ran),
        "not_run": len(rows) - len(ran),
        "successes": successes,
        "success_rate": round(successes / len(ran), 4) if ran else None,
        "wilson_low": low,
        "wilson_high": high,
        "session_success_rate": round(len(session_ok) / len(sessions), 4) if sessions else None,
        "crashes": len(crashed),
        "hangs": len(hung),
        "anchored": len(anchor),
        "time_to_anchor_median_s": percentile(anchor, 50),
        "time_to_anchor_p90_s": percentile(anchor, 90),
        "time_to_result_median_s": percentile(result, 50),
        "attempts_mean": round(float(np.mean(attempts)), 3) if attempts else None,
        "rounds_mean": round(float(np.mean(rounds)), 3) if rounds else None,
        "reasons": dict(reasons.most_common()),
        "failure_sides": dict(sides.most_common()),
        "side_sessions": side_sessions,
    }


def calibration(rows: list[dict]) -> dict:
    """The paper's models against what happened: predicted success of the first attempt
    (the gesturer's ReadyToPoint, the observer's planned P(D and O)) against whether the first
    gesture was seen, and predicted t_total against the simulated time of that round."""
    out = {}
    for agent, prefix in (("gesturer", "ga"), ("observer", "oa")):
        pairs = [
            (r[f"{prefix}_predicted_success"], bool(r["first_attempt_succeeded"]))
            for r in rows
            if r[f"{prefix}_predicted_success"] is not None and r["first_attempt_succeeded"] is not None
        ]
        ratios = [
            r[f"{prefix}_actual_t_total_s"] / r[f"{prefix}_predicted_t_total_s"]
            for r in rows
            if r[f"{prefix}_actual_t_total_s"] is not None and (r[f"{prefix}_predicted_t_total_s"] or 0) > 0
        ]
        predicted, happened = [p for p, _ in pairs], [h for _, h in pairs]
        out[agent] = {
            "attempts": len(pairs),
            "mean_predicted_success": round(float(np.mean(predicted)), 4) if predicted else None,
            "first_attempt_success_rate": round(float(np.mean(happened)), 4) if happened else None,
            "brier": brier(predicted, happened),
            "reliability": reliability_bins(predicted, happened),
            "t_total_rounds": len(ratios),
            "t_total_ratio_median": percentile(ratios, 50),
            "t_total_ratio_p25": percentile(ratios, 25),
            "t_total_ratio_p75": percentile(ratios, 75),
        }
    return out


def build_report(rows: list[dict]) -> dict:
    rows = [classified(r) for r in rows]
    planner_pairs = sorted({_planners(r) for r in rows})
    several = len(planner_pairs) > 1
    families = {}
    for family in sorted({r["family"] for r in rows}):
        mine = [r for r in rows if r["family"] == family]
        families[family] = group_stats(mine)
        if several:
            families[family]["planners"] = {
                p: group_stats([r for r in mine if _planners(r) == p]) for p in planner_pairs
            }
    report = {
        "rows": len(rows),
        "planner_pairs": planner_pairs,
        "overall": group_stats(rows),
        "families": families,
        "calibration": calibration(rows),
    }
    if several:
        report["planners"] = {p: group_stats([r for r in rows if _planners(r) == p]) for p in planner_pairs}
    return report


def _rate(stats: dict) -> str:
    if stats["success_rate"] is None:
        return "-"
    return f"{stats['success_rate']:.2f} [{stats['wilson_low']:.2f}, {stats['wilson_high']:.2f}]"


def _s(value) -> str:
    return "-" if value is None else f"{value:.1f}"


def report_markdown(report: dict) -> str:
    lines = [
        "# Campaign report",
        "",
        f"{report['rows']} task rows; planners (gesturer/observer): {', '.join(report['planner_pairs'])}.",
        "Success: the observer succeeded and truth says it picked the right object; rates with 95 % Wilson "
        "intervals over the tasks that ran; times are simulated seconds.",
        "",
        "| family | planners | sessions | tasks | success rate [95 % CI] | sessions ok | crashes | hangs "
        "| anchor median / p90 s | attempts | rounds |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def row(name: str, planners: str, s: dict) -> str:
        ok = "-" if s["session_success_rate"] is None else f"{s['session_success_rate']:.2f}"
        attempts = "-" if s["attempts_mean"] is None else f"{s['attempts_mean']:.2f}"
        rounds = "-" if s["rounds_mean"] is None else f"{s['rounds_mean']:.2f}"
        return (
            f"| {name} | {planners} | {s['sessions']} | {s['tasks']} | {_rate(s)} | {ok} | {s['crashes']} "
            f"| {s['hangs']} | {_s(s['time_to_anchor_median_s'])} / {_s(s['time_to_anchor_p90_s'])} "
            f"| {attempts} | {rounds} |"
        )

    every = "all" if len(report["planner_pairs"]) > 1 else report["planner_pairs"][0] if report["planner_pairs"] else ""
    for family, stats in report["families"].items():
        lines.append(row(family, every, stats))
        for pair, sub in stats.get("planners", {}).items():
            lines.append(row(family, pair, sub))
    lines.append(row("**overall**", every, report["overall"]))
    lines += ["", "## Failure reasons (tasks that ran and failed)", "", "| reason | tasks |", "|---|---|"]
    lines += [f"| {reason} | {count} |" for reason, count in report["overall"]["reasons"].items()] or ["| - | 0 |"]
    lines += ["", "| failure side | tasks |", "|---|---|"]
    lines += [f"| {side} | {count} |" for side, count in report["overall"]["failure_sides"].items()] or ["| - | 0 |"]
    lines += [
        "",
        "## Sessions with a failure on each side",
        "",
        "Sessions with at least one task failed on that side (`failure_side`, docs/experiments.md), over all the"
        " family's sessions, 95 % Wilson intervals; issues 14 and 15 aim under 0.02 on every family.",
        "",
        "| family | sessions | " + " | ".join(f"{side}-side sessions [95 % CI]" for side in SIDES) + " |",
        "|---|---|" + "---|" * len(SIDES),
    ]

    def sides_row(name: str, s: dict) -> str:
        cells = []
        for side in SIDES:
            entry = s["side_sessions"][side]
            rate = "-" if entry["rate"] is None else f"{entry['rate']:.2f}"
            cells.append(f"{entry['sessions']} = {rate} [{entry['wilson_low']:.2f}, {entry['wilson_high']:.2f}]")
        return f"| {name} | {s['sessions']} | " + " | ".join(cells) + " |"

    lines += [sides_row(family, stats) for family, stats in report["families"].items()]
    lines.append(sides_row("**overall**", report["overall"]))
    lines += [
        "",
        "## The paper's models against the runs",
        "",
        "| agent | first attempts | mean predicted success | first-attempt success | Brier | rounds timed "
        "| simulated / predicted t_total: median [p25, p75] |",
        "|---|---|---|---|---|---|---|",
    ]
    for agent, c in report["calibration"].items():
        mean = "-" if c["mean_predicted_success"] is None else f"{c['mean_predicted_success']:.2f}"
        rate = "-" if c["first_attempt_success_rate"] is None else f"{c['first_attempt_success_rate']:.2f}"
        score = "-" if c["brier"] is None else f"{c['brier']:.3f}"
        ratio = (
            "-"
            if c["t_total_ratio_median"] is None
            else f"{c['t_total_ratio_median']:.2f} [{c['t_total_ratio_p25']:.2f}, {c['t_total_ratio_p75']:.2f}]"
        )
        lines.append(f"| {agent} | {c['attempts']} | {mean} | {rate} | {score} | {c['t_total_rounds']} | {ratio} |")
    lines += ["", "Plots: `plots/success_rate.png`, `plots/time_to_anchor.png`, `plots/failure_reasons.png`, "]
    lines[-1] += "`plots/reliability.png`."
    return "\n".join(lines) + "\n"


def write_plots(rows: list[dict], report: dict, plots_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plots_dir.mkdir(parents=True, exist_ok=True)
    written = []
    groups = []
    for family, stats in report["families"].items():
        if "planners" in stats:
            groups += [(f"{family}\n{pair}", sub) for pair, sub in stats["planners"].items()]
        else:
            groups.append((family, stats))
    groups = [(name, s) for name, s in groups if s["success_rate"] is not None]
    fig, ax = plt.subplots(figsize=(max(5.0, 0.9 * len(groups) + 2), 3.6))
    if groups:
        rates = [s["success_rate"] for _, s in groups]
        low = [s["success_rate"] - s["wilson_low"] for _, s in groups]
        high = [s["wilson_high"] - s["success_rate"] for _, s in groups]
        ax.bar(range(len(groups)), rates, yerr=[low, high], capsize=4, color="#4c72b0")
        ax.set_xticks(range(len(groups)), [name for name, _ in groups], fontsize=7)
        for i, (_, s) in enumerate(groups):
            ax.text(i, min(s["wilson_high"] + 0.02, 0.95), f"n={s['tasks']}", ha="center", fontsize=7)
    ax.set_ylim(0, 1)
    ax.set_ylabel("task success rate (95 % Wilson)")
    ax.set_title("success per family")
    fig.tight_layout()
    written.append(plots_dir / "success_rate.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    families = sorted({r["family"] for r in rows})
    data = [
        [r["time_to_anchor_s"] for r in rows if r["family"] == f and r["time_to_anchor_s"] is not None]
        for f in families
    ]
    fig, ax = plt.subplots(figsize=(max(5.0, 0.9 * len(families) + 2), 3.6))
    if any(data):
        ax.boxplot([d or [np.nan] for d in data], tick_labels=families)
    ax.set_ylabel("simulated time to anchor (s)")
    ax.set_title("time to anchor (anchored tasks)")
    ax.tick_params(axis="x", labelsize=7)
    fig.tight_layout()
    written.append(plots_dir / "time_to_anchor.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    reasons = list(report["overall"]["reasons"].items())[:12]
    fig, ax = plt.subplots(figsize=(9.0, 0.55 * len(reasons) + 1.2))
    if reasons:
        ax.barh(range(len(reasons)), [c for _, c in reasons], color="#c44e52")
        labels = [textwrap.fill(r, 60, max_lines=3, placeholder=" ...") for r, _ in reasons]
        ax.set_yticks(range(len(reasons)), labels, fontsize=7)
        ax.invert_yaxis()
    ax.set_xlabel("failed tasks")
    ax.set_title("failure reasons")
    fig.tight_layout()
    written.append(plots_dir / "failure_reasons.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    written.append(write_reliability(rows, report["calibration"], plots_dir / "reliability.png"))
    return written


def write_reliability(rows: list[dict], calib: dict, path: Path) -> Path:
    """Reliability diagram (predicted success against first-attempt success, with Brier) and
    predicted against simulated t_total, for both agents."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(9.0, 4.0))
    left.plot([0, 1], [0, 1], color="grey", lw=0.8, ls="--")
    for (agent, prefix), colour in zip((("gesturer", "ga"), ("observer", "oa")), ("#1f77b4", "#ff7f0e")):
        bins = calib[agent]["reliability"]
        if bins:
            x = [b["mean_predicted"] for b in bins]
            y = [b["observed"] for b in bins]
            err = [[b["observed"] - b["wilson_low"] for b in bins], [b["wilson_high"] - b["observed"] for b in bins]]
            left.errorbar(
                x, y, yerr=err, marker="o", capsize=3, color=colour, label=f"{agent} (Brier {calib[agent]['brier']})"
            )
        pairs = [
            (r[f"{prefix}_predicted_t_total_s"], r[f"{prefix}_actual_t_total_s"])
            for r in rows
            if r[f"{prefix}_predicted_t_total_s"] is not None and r[f"{prefix}_actual_t_total_s"] is not None
        ]
        if pairs:
            right.scatter(*zip(*pairs), s=14, color=colour, label=agent, alpha=0.7)
    left.set_xlim(0, 1)
    left.set_ylim(0, 1)
    left.set_xlabel("predicted success of the first attempt")
    left.set_ylabel("observed first-attempt success")
    left.set_title("reliability")
    left.legend(fontsize=7, loc="upper left")
    top = max([1.0, *right.get_xlim(), *right.get_ylim()])
    right.plot([0, top], [0, top], color="grey", lw=0.8, ls="--")
    right.set_xlabel("predicted t_total (s)")
    right.set_ylabel("simulated time of the round (s)")
    right.set_title("predicted against simulated time")
    if right.collections:
        right.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(out_dir: Path, rows: list[dict]) -> dict:
    """report.json, report.md, rows.parquet and plots/ in ``out_dir``; returns the report."""
    from lab.campaign.rows import write_table

    report = build_report(rows)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_table(rows, out_dir / "rows.parquet")
    report["plots"] = [str(p.relative_to(out_dir)) for p in write_plots(rows, report, out_dir / "plots")]
    (out_dir / "report.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    (out_dir / "report.md").write_text(report_markdown(report), encoding="utf-8")
    return report
