"""Expected-time objective (eqs 4, 6, 7, 8), shared by the gesturer (eq 4) and observer (eq 13).

    t_total(x_k) = t_motion(x_k) + t_point(x_k) + (1 - P(s | x_k)) t_rest
    t_avg-mot    = sum_k P(s|x_k) t_motion(x_k) / sum_k P(s|x_k)         (6)
    n_avg        = 1 / (1 - mean_k P(not s | x_k))                         (7)
    t_rest       = t_avg-mot * n_avg                                       (8)

The sums run over the *active* cells: reachable (finite motion time) and with P(s) > 0
(the paper's "active cells with P(D and O) > 0", Sec. VII-B). Eq 7 is the paper's formula
as printed: strictly, the expected number of further attempts of a geometric series is
p / (1 - p), not 1 / (1 - p); the paper's 1 / (1 - p) is kept (it only scales t_rest).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class NoPlan:
    """A planner's typed "nothing to plan" (``reason`` says why): no cell is active, or the
    input cannot be planned from (a start outside the grid or not finite, degenerate objects;
    agents/planning/inputs.py). The ``try_`` entries never raise for such input."""

    reason: str


NO_ACTIVE_CELL = "no reachable cell with positive success probability"


def active_cells(
    success: np.ndarray, t_motion_s: np.ndarray, t_point_s: np.ndarray, min_success: float = 0.0
) -> np.ndarray:
    """The cells the objective runs over: reachable, with a finite pointing time and P(s) above
    ``min_success``."""
    return np.isfinite(t_motion_s) & np.isfinite(t_point_s) & (np.asarray(success, dtype=float) > min_success)


@dataclass(frozen=True)
class ExpectedTime:
    """Per-cell expected total time (s; inf where inactive) and the scalars behind it."""

    t_total_s: np.ndarray
    active: np.ndarray
    t_avg_motion_s: float
    n_avg: float
    t_rest_s: float


def expected_time(
    success: np.ndarray, t_motion_s: np.ndarray, t_point_s: np.ndarray, min_success: float = 0.0
) -> ExpectedTime:
    """Eqs 4/13 and 6-8 over maps of one shape. Cells with P(s) <= ``min_success`` or an
    infinite motion time are inactive (t_total = inf). Raises ValueError if none is active.
    """
    success = np.asarray(success, dtype=float)
    if not (success.shape == np.shape(t_motion_s) == np.shape(t_point_s)):
        raise ValueError("success, t_motion_s and t_point_s must have the same shape")
    active = active_cells(success, t_motion_s, t_point_s, min_success)
    if not active.any():
        raise ValueError(NO_ACTIVE_CELL)
    p = success[active]
    t_avg_motion_s = float(np.sum(p * t_motion_s[active]) / np.sum(p))
    n_avg = float(1.0 / (1.0 - np.mean(1.0 - p)))
    t_rest_s = t_avg_motion_s * n_avg
    t_total = np.where(active, t_motion_s + t_point_s + (1.0 - success) * t_rest_s, np.inf)
    return ExpectedTime(t_total, active, t_avg_motion_s, n_avg, t_rest_s)


def total_at(success: float, t_motion_s: float, t_point_s: float, t_rest_s: float) -> float:
    """Eq 4 for a single pose (used for the 'stay' baseline)."""
    return t_motion_s + t_point_s + (1.0 - success) * t_rest_s


def argmin_cell(values: np.ndarray) -> tuple[int, int]:
    """(iy, ix) of the smallest finite value (first in row-major order on ties)."""
    if not np.isfinite(values).any():
        raise ValueError("no finite value")
    iy, ix = np.unravel_index(int(np.argmin(np.where(np.isfinite(values), values, np.inf))), values.shape)
    return int(iy), int(ix)


def count_local_minima(values: np.ndarray, rel_tol: float = 1e-9) -> int:
    """Number of local minima of a map over its finite cells (8-neighbourhood).

    A minimum is a cell, or a connected flat plateau counted once, no higher than any finite
    neighbour and not draining into a lower cell through a plateau cell.
    Infinite cells (obstacles, inactive) are walls, not neighbours.
    """
    finite = np.isfinite(values)
    if not finite.any():
        return 0
    filled = np.where(finite, values, np.inf)
    neighbour_min = ndimage.minimum_filter(filled, size=3, mode="constant", cval=np.inf)
    tol = rel_tol * max(1.0, float(np.max(np.abs(filled[finite]))))
    candidate = finite & (filled <= neighbour_min + tol)
    # Adjacent candidates are equal (each is <= the other), so every label is one flat
    # plateau. It is a minimum unless a cell of the same value next to it is not a candidate
    # (that cell has a lower neighbour, so the plateau drains through it).
    labels, n_labels = ndimage.label(candidate, structure=np.ones((3, 3)))
    if n_labels == 0:
        return 0
    ny, nx = values.shape
    pad_labels = np.pad(labels, 1)
    pad_values = np.pad(filled, 1, constant_values=np.inf)
    draining = finite & ~candidate
    spoiled: set[int] = set()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy == dx == 0:
                continue
            near_label = pad_labels[1 + dy : 1 + dy + ny, 1 + dx : 1 + dx + nx]
            near_value = pad_values[1 + dy : 1 + dy + ny, 1 + dx : 1 + dx + nx]
            with np.errstate(invalid="ignore"):  # inf - inf next to walls: not a hit
                hit = draining & (near_label > 0) & (np.abs(near_value - filled) <= tol)
            spoiled.update(np.unique(near_label[hit]).tolist())
    return int(n_labels - len(spoiled))
