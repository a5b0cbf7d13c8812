"""The planner comparison: the same seeds under each planner pair, paired differences.

A pair of rows is the same (family, seed, task) under the reference planners (the first pair
given) and under another pair. Differences are reference minus other: a positive success
difference or a negative time difference favours the reference (the paper's expected-time
planners when they come first). Success pairs every task that ran under both; time to anchor
pairs only the tasks anchored under both, with the right object (the others are counted). Intervals: 95 % percentile
bootstrap over the pairs (lab/campaign/stats.py).
"""

from __future__ import annotations

import json
from pathlib import Path

from lab.campaign.report import _planners, calibration
from lab.campaign.stats import paired_difference


def _index(rows: list[dict], pair: str) -> dict[tuple, dict]:
    """Rows of ``pair`` that ran, by (family, seed, task); an anchoring of the wrong object
    (truth) has no time to anchor here."""
    return {
        (r["family"], r["seed"], r["task_index"]): {
            **r,
            "time_to_anchor_s": None if r["anchored_correct"] is False else r["time_to_anchor_s"],
        }
        for r in rows
        if _planners(r) == pair and r["outcome"] != "not_run"
    }


def paired(rows: list[dict], reference: str, other: str) -> dict:
    ref, alt = _index(rows, reference), _index(rows, other)
    common = sorted(set(ref) & set(alt))
    success = [float(bool(ref[k]["success"])) - float(bool(alt[k]["success"])) for k in common]
    both = [k for k in common if ref[k]["time_to_anchor_s"] is not None and alt[k]["time_to_anchor_s"] is not None]
    times = [ref[k]["time_to_anchor_s"] - alt[k]["time_to_anchor_s"] for k in both]
    only_ref = sum(1 for k in common if ref[k]["time_to_anchor_s"] is not None and alt[k]["time_to_anchor_s"] is None)
    only_alt = sum(1 for k in common if alt[k]["time_to_anchor_s"] is not None and ref[k]["time_to_anchor_s"] is None)
    return {
        "reference": reference,
        "other": other,
        "pairs": len(common),
        "success_rate_reference": round(sum(bool(ref[k]["success"]) for k in common) / len(common), 4)
        if common
        else None,
        "success_rate_other": round(sum(bool(alt[k]["success"]) for k in common) / len(common), 4) if common else None,
        "success_difference": paired_difference(success),
        "time_to_anchor_difference_s": paired_difference(times),
        "anchored_only_by_reference": only_ref,
        "anchored_only_by_other": only_alt,
    }


def build_comparison(rows: list[dict], planner_pairs: list[str]) -> dict:
    """Every other planner pair against the first, per family and overall, and the models'
    calibration per planner pair."""
    reference, others = planner_pairs[0], planner_pairs[1:]
    families = sorted({r["family"] for r in rows})
    return {
        "reference": reference,
        "method": "paired by (family, seed, task); reference minus other; 95 % percentile bootstrap",
        "overall": {other: paired(rows, reference, other) for other in others},
        "families": {
            f: {o: paired([r for r in rows if r["family"] == f], reference, o) for o in others} for f in families
        },
        "calibration": {p: calibration([r for r in rows if _planners(r) == p]) for p in planner_pairs},
    }


def _ci(d: dict, digits: int = 2) -> str:
    if d["mean"] is None:
        return "-"
    return f"{d['mean']:+.{digits}f} [{d['ci_low']:+.{digits}f}, {d['ci_high']:+.{digits}f}]"


def comparison_markdown(comparison: dict) -> str:
    lines = [
        "# Planner comparison",
        "",
        f"Reference: {comparison['reference']} (gesturer/observer). {comparison['method']}.",
        "",
        "| family | other planners | pairs | success ref / other | success difference [95 % CI] "
        "| anchored by both | time to anchor difference, s [95 % CI] | anchored only by ref / other |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for family, entries in [*comparison["families"].items(), ("**overall**", comparison["overall"])]:
        for other, c in entries.items():
            rates = (
                "-"
                if c["success_rate_reference"] is None
                else f"{c['success_rate_reference']:.2f} / {c['success_rate_other']:.2f}"
            )
            lines.append(
                f"| {family} | {other} | {c['pairs']} | {rates} | {_ci(c['success_difference'])} "
                f"| {c['time_to_anchor_difference_s']['pairs']} | {_ci(c['time_to_anchor_difference_s'], 1)} "
                f"| {c['anchored_only_by_reference']} / {c['anchored_only_by_other']} |"
            )
    lines += [
        "",
        "| planners | agent | first attempts | Brier | simulated / predicted t_total median [p25, p75] |",
        "|---|---|---|---|---|",
    ]
    for pair, calib in comparison["calibration"].items():
        for agent, c in calib.items():
            ratio = (
                "-"
                if c["t_total_ratio_median"] is None
                else f"{c['t_total_ratio_median']:.2f} [{c['t_total_ratio_p25']:.2f}, {c['t_total_ratio_p75']:.2f}]"
            )
            score = "-" if c["brier"] is None else f"{c['brier']:.3f}"
            lines.append(f"| {pair} | {agent} | {c['attempts']} | {score} | {ratio} |")
    return "\n".join(lines) + "\n"


def write_comparison(out_dir: Path, rows: list[dict], planner_pairs: list[str]) -> dict:
    comparison = build_comparison(rows, planner_pairs)
    (out_dir / "compare.json").write_text(json.dumps(comparison, indent=2) + "\n", encoding="utf-8")
    (out_dir / "compare.md").write_text(comparison_markdown(comparison), encoding="utf-8")
    return comparison
