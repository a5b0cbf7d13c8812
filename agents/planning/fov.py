"""Field-of-view overlap P(O | pose) (Sec. V-C, eq 12) and its precomputed table.

Both fields of view are circular sectors on the floor: the gesturer's (61 deg, 1.5 m) with
its apex at the gesturer, facing +x of the gesturer's frame, and the observer's (57 deg,
1.5 m) with its apex at the observer, facing its heading beta. P(O) is the share of the
gesturer's sector's area inside the observer's sector, and the table keeps, per observer
cell, the maximum over beta at 1 deg resolution and the beta that attains it.

Vectorized by turning the maximization over beta into a circular box filter: the gesturer's
sector is sampled by a uniform point grid (``sample_spacing_m``); for each observer position
the in-range sample points are histogrammed by bearing into 1 deg bins; the overlap at
heading beta is the sum of the bins within half the observer's field of view of beta, i.e.
a circular moving sum, done for all 360 headings at once with a cumulative sum. The
approximation error is below half a degree of bearing and the sampling density.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from agents.planning.grid import GridSpec


@dataclass(frozen=True)
class FovParams:
    """Sector angles (deg) and ranges (m) of both agents, the beta step (deg) and the
    sampling density of the gesturer's sector (m). Defaults are the paper's."""

    ga_hfov_deg: float = 61.0
    ga_range_m: float = 1.5
    oa_hfov_deg: float = 57.0
    oa_range_m: float = 1.5
    heading_step_deg: float = 1.0
    sample_spacing_m: float = 0.02

    def __post_init__(self) -> None:
        for name in ("ga_hfov_deg", "ga_range_m", "oa_hfov_deg", "oa_range_m", "heading_step_deg", "sample_spacing_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive")
        if abs(360.0 / self.heading_step_deg - round(360.0 / self.heading_step_deg)) > 1e-9:
            raise ValueError("heading_step_deg must divide 360")


def ga_sector_samples(params: FovParams) -> np.ndarray:
    """Uniform grid points inside the gesturer's sector (GA frame, apex at origin), (M, 2) m."""
    r = params.ga_range_m
    step = params.sample_spacing_m
    xs = np.arange(step / 2, r, step)
    ys = np.arange(-r + step / 2, r, step)
    x, y = np.meshgrid(xs, ys)
    half = math.radians(params.ga_hfov_deg) / 2
    keep = (x**2 + y**2 <= r**2) & (np.abs(np.arctan2(y, x)) <= half)
    return np.stack([x[keep], y[keep]], axis=1)


def fov_overlap_at_heading(rel_xy: np.ndarray, heading_rad: np.ndarray, params: FovParams = FovParams()) -> np.ndarray:
    """Overlap share for observers at ``rel_xy`` (N, 2) in the GA frame with headings (N,)."""
    rel_xy = np.asarray(rel_xy, dtype=float).reshape(-1, 2)
    heading_rad = np.broadcast_to(np.asarray(heading_rad, dtype=float), (len(rel_xy),))
    samples = ga_sector_samples(params)
    delta = samples[None, :, :] - rel_xy[:, None, :]
    in_range = (delta**2).sum(axis=-1) <= params.oa_range_m**2
    bearing = np.arctan2(delta[..., 1], delta[..., 0]) - heading_rad[:, None]
    in_view = np.abs((bearing + np.pi) % (2 * np.pi) - np.pi) <= math.radians(params.oa_hfov_deg) / 2
    return (in_range & in_view).mean(axis=1)


def fov_overlap(rel_xy: np.ndarray, params: FovParams = FovParams(), batch: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Eq 12 for observers at ``rel_xy`` (N, 2), metres in the GA frame: the maximum overlap
    share over headings (N,) in [0, 1] and the heading beta attaining it (N,) rad in
    [-pi, pi), GA frame. Where the overlap is 0 everywhere, beta points at the gesturer."""
    rel_xy = np.asarray(rel_xy, dtype=float).reshape(-1, 2)
    samples = ga_sector_samples(params)
    n_bins = round(360.0 / params.heading_step_deg)
    step_rad = math.radians(params.heading_step_deg)
    half_bins = math.floor(params.oa_hfov_deg / 2 / params.heading_step_deg + 1e-9)
    window = 2 * half_bins + 1
    overlap = np.empty(len(rel_xy))
    beta = np.empty(len(rel_xy))
    for start in range(0, len(rel_xy), batch):
        chunk = rel_xy[start : start + batch]
        delta = samples[None, :, :] - chunk[:, None, :]
        in_range = (delta**2).sum(axis=-1) <= params.oa_range_m**2
        bins = np.rint(np.arctan2(delta[..., 1], delta[..., 0]) / step_rad).astype(np.int64) % n_bins
        flat = (np.arange(len(chunk))[:, None] * n_bins + bins)[in_range]
        hist = np.bincount(flat, minlength=len(chunk) * n_bins).reshape(len(chunk), n_bins)
        # Moving sum over bins [b - half, b + half] on the circle, for every b at once.
        padded = (
            np.concatenate([hist[:, -half_bins:], hist, hist[:, : window - half_bins - 1]], axis=1)
            if half_bins
            else hist
        )
        cums = np.concatenate([np.zeros((len(chunk), 1), dtype=np.int64), np.cumsum(padded, axis=1)], axis=1)
        moving = cums[:, window : window + n_bins] - cums[:, :n_bins]
        best_count = moving.max(axis=1, keepdims=True)
        overlap[start : start + len(chunk)] = best_count[:, 0] / len(samples)
        # Often a whole range of headings sees the same share (the GA's sector fits inside
        # the OA's). Take the tied heading nearest to the tied range's circular mean: the
        # middle of the range, which is also mirror-symmetric, unlike the first index.
        tied = moving == best_count
        bin_angle = np.arange(n_bins) * step_rad
        mean = np.arctan2((tied * np.sin(bin_angle)).sum(axis=1), (tied * np.cos(bin_angle)).sum(axis=1))
        distance = np.abs((bin_angle[None, :] - mean[:, None] + np.pi) % (2 * np.pi) - np.pi)
        best = np.argmin(np.where(tied, distance, np.inf), axis=1)
        beta_chunk = best * step_rad
        towards_ga = np.arctan2(-chunk[:, 1], -chunk[:, 0])
        beta_chunk = np.where(moving.max(axis=1) > 0, beta_chunk, towards_ga)
        beta[start : start + len(chunk)] = (beta_chunk + np.pi) % (2 * np.pi) - np.pi
    return overlap, beta


@dataclass(frozen=True)
class FovTable:
    """The precomputed eq-12 table around a gesturer at the origin facing +x.

    ``overlap`` and ``beta_rad`` have shape (ny, nx) over ``spec`` (GA frame). ``lookup``
    gives the nearest cell's values for any relative positions; outside the table the
    overlap is 0.
    """

    spec: GridSpec
    overlap: np.ndarray
    beta_rad: np.ndarray
    params: FovParams = field(default_factory=FovParams)

    def lookup(self, rel_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(overlap, beta_rad in the GA frame) for positions (..., 2) in the GA frame."""
        rel_xy = np.asarray(rel_xy, dtype=float)
        iy, ix, inside = self.spec.cells_of(rel_xy[..., 0], rel_xy[..., 1])
        overlap = np.where(inside, self.overlap[iy, ix], 0.0)
        beta = np.where(inside, self.beta_rad[iy, ix], np.arctan2(-rel_xy[..., 1], -rel_xy[..., 0]))
        return overlap, beta


def build_fov_table(params: FovParams = FovParams(), n_cells: int = 40, resolution_m: float = 0.15) -> FovTable:
    """The paper's table: ``n_cells`` x ``n_cells`` cells of ``resolution_m`` centred on the GA."""
    spec = _table_spec(n_cells, resolution_m)
    x_m, y_m = spec.cell_centers_m()
    overlap, beta = fov_overlap(np.stack([x_m.ravel(), y_m.ravel()], axis=1), params)
    return FovTable(spec, overlap.reshape(spec.shape), beta.reshape(spec.shape), params)


SHIPPED_FOV_TABLE = Path(__file__).with_name("data") / "fov_table.npz"
"""``build_fov_table()`` of the defaults, computed once (tools/ship_planning_tables.py): the
observer reads it at start-up instead of spending about half a second building it. A test
checks it against a fresh build."""


def _table_spec(n_cells: int, resolution_m: float) -> GridSpec:
    half = n_cells * resolution_m / 2
    return GridSpec(-half, -half, resolution_m, n_cells, n_cells)


def _table_key(params: FovParams, n_cells: int, resolution_m: float) -> str:
    return json.dumps({"params": asdict(params), "n_cells": n_cells, "resolution_m": resolution_m}, sort_keys=True)


def save_fov_table(table: FovTable, path: Path, n_cells: int, resolution_m: float) -> None:
    """Keep ``table`` (built by ``build_fov_table(table.params, n_cells, resolution_m)``) at ``path``."""
    key = _table_key(table.params, n_cells, resolution_m)
    np.savez_compressed(path, key=np.asarray(key), overlap=table.overlap, beta_rad=table.beta_rad)


def fov_table(
    params: FovParams = FovParams(), n_cells: int = 40, resolution_m: float = 0.15, shipped: Path = SHIPPED_FOV_TABLE
) -> FovTable:
    """``build_fov_table(params, n_cells, resolution_m)``, read from ``shipped`` when it holds
    that very table (same parameters), else built."""
    try:
        with np.load(shipped, allow_pickle=False) as kept:
            if str(kept["key"]) == _table_key(params, n_cells, resolution_m):
                return FovTable(_table_spec(n_cells, resolution_m), kept["overlap"], kept["beta_rad"], params)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        pass  # not shipped, or unreadable: build it, as it always could be
    return build_fov_table(params, n_cells, resolution_m)
