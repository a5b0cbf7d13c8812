"""Object models: normalized rg-chromaticity histograms (paper eq 14, Sec. VI-B-2).

r = R / (R + G + B), g = G / (R + G + B) discards intensity, so a model survives changes of
brightness; the 2-D histogram over [0, 1]^2 is normalized to unit sum and compared by L2
distance. A symbol may own several models (re-anchoring adds one when the first no longer
finds the object); a cluster matches a symbol when its distance to any of them is at most
theta. The bin count and theta are chosen from measured distance distributions
(`anchoring calibrate`, docs/perception.md, observer part) and shipped in agents/observer/models/.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def chromaticity(rgb: np.ndarray, min_intensity: float = 0.05) -> np.ndarray:
    """(K, 2) rg chromaticity of the (N, 3) colours in [0, 1] (or uint8) bright enough to
    have one: R + G + B at least ``min_intensity`` (on the 0..3 scale); dark points are dropped
    because their chromaticity is mostly noise."""
    rgb = np.asarray(rgb)
    colours = rgb.astype(np.float64) / 255.0 if rgb.dtype == np.uint8 else rgb.astype(np.float64)
    colours = colours.reshape(-1, 3)
    total = colours.sum(axis=1)
    bright = total >= min_intensity
    return colours[bright, :2] / total[bright, None]


def rg_histogram(rgb: np.ndarray, bins: int, min_intensity: float = 0.05) -> np.ndarray:
    """(bins, bins) histogram over r (rows) and g (columns), unit sum; all zeros when no
    point is bright enough to have a chromaticity."""
    if bins < 2:
        raise ValueError(f"bins must be at least 2, got {bins}")
    rg = chromaticity(rgb, min_intensity)
    histogram, _, _ = np.histogram2d(rg[:, 0], rg[:, 1], bins=bins, range=[[0.0, 1.0], [0.0, 1.0]])
    total = histogram.sum()
    return histogram / total if total > 0 else histogram


def histogram_distance(a: np.ndarray, b: np.ndarray) -> float:
    """L2 distance between two histograms of the same shape."""
    if a.shape != b.shape:
        raise ValueError(f"histograms differ in shape: {a.shape} vs {b.shape}")
    return float(np.linalg.norm(a - b))


@dataclass(frozen=True)
class ObjectModel:
    """One colour model of one symbol: a (bins, bins) rg histogram with unit sum."""

    symbol: str
    histogram: np.ndarray

    @property
    def bins(self) -> int:
        return int(self.histogram.shape[0])


@dataclass(frozen=True)
class ModelMatch:
    """Best model for one histogram: ``matched`` when its distance is at most ``theta``."""

    matched: bool
    symbol: str | None
    model_index: int | None
    distance: float
    theta: float


def match_histogram(histogram: np.ndarray, models: Sequence[ObjectModel], theta: float) -> ModelMatch:
    """The nearest of ``models`` (L2); a match only within ``theta``."""
    if not models:
        return ModelMatch(False, None, None, float("inf"), theta)
    distances = [histogram_distance(histogram, model.histogram) for model in models]
    best = int(np.argmin(distances))
    return ModelMatch(distances[best] <= theta, models[best].symbol, best, float(distances[best]), theta)
