"""The intervals of the reports, from scipy: Wilson for rates, bootstrap for paired differences.

- A success rate k / n gets the 95 % Wilson score interval (scipy.stats.binomtest): unlike the
  normal approximation it stays inside [0, 1] and is honest for small n and rates near 0 or 1.
- A paired difference (the same seeds under two planners) gets the mean of the per-seed
  differences and a 95 % percentile bootstrap interval over the pairs (scipy.stats.bootstrap,
  10 000 resamples, a fixed seed so the report is reproducible). Bootstrap rather than a paired
  t interval: success differences are -1/0/1 and time differences are skewed, so the t
  interval's normality does not hold at the campaign sizes run here.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 13


def wilson(successes: int, trials: int) -> tuple[float | None, float | None]:
    """The 95 % Wilson interval of successes / trials; (None, None) without trials."""
    if trials <= 0:
        return None, None
    interval = stats.binomtest(successes, trials).proportion_ci(confidence_level=CONFIDENCE, method="wilson")
    return round(float(interval.low), 4), round(float(interval.high), 4)


def percentile(values: list[float], q: float) -> float | None:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return round(float(np.percentile(finite, q)), 3) if finite else None


def paired_difference(differences: list[float]) -> dict:
    """Mean of paired differences with its 95 % bootstrap interval, and the pair count."""
    d = np.asarray([x for x in differences if x is not None and math.isfinite(x)], dtype=float)
    out = {"pairs": len(d), "mean": None, "ci_low": None, "ci_high": None}
    if len(d) == 0:
        return out
    out["mean"] = round(float(d.mean()), 4)
    if len(d) < 2 or np.all(d == d[0]):
        out["ci_low"] = out["ci_high"] = out["mean"]  # no spread: the bootstrap interval is the point
        return out
    result = stats.bootstrap(
        (d,),
        np.mean,
        confidence_level=CONFIDENCE,
        n_resamples=BOOTSTRAP_RESAMPLES,
        method="percentile",
        **_seeded(),
    )
    out["ci_low"] = round(float(result.confidence_interval.low), 4)
    out["ci_high"] = round(float(result.confidence_interval.high), 4)
    return out


def _seeded() -> dict:
    """The bootstrap's generator: ``rng`` from scipy 1.15 on, ``random_state`` before."""
    import inspect

    name = "rng" if "rng" in inspect.signature(stats.bootstrap).parameters else "random_state"
    return {name: np.random.default_rng(BOOTSTRAP_SEED)}


def brier(predicted: list[float], happened: list[bool]) -> float | None:
    if not predicted:
        return None
    p, y = np.asarray(predicted, dtype=float), np.asarray(happened, dtype=float)
    return round(float(np.mean((p - y) ** 2)), 4)


def reliability_bins(predicted: list[float], happened: list[bool], bins: int = 10) -> list[dict]:
    """Predicted probability against the observed frequency, in equal-width bins with data."""
    edges = np.linspace(0.0, 1.0, bins + 1)
    p, y = np.asarray(predicted, dtype=float), np.asarray(happened, dtype=float)
    out = []
    for i in range(bins):
        inside = (p >= edges[i]) & ((p < edges[i + 1]) if i < bins - 1 else (p <= edges[i + 1]))
        if inside.any():
            k, n = int(y[inside].sum()), int(inside.sum())
            low, high = wilson(k, n)
            out.append(
                {
                    "bin": [round(float(edges[i]), 2), round(float(edges[i + 1]), 2)],
                    "n": n,
                    "mean_predicted": round(float(p[inside].mean()), 4),
                    "observed": round(k / n, 4),
                    "wilson_low": low,
                    "wilson_high": high,
                }
            )
    return out
