"""Generalized distance transform (Felzenszwalb and Huttenlocher, "Distance transforms of
sampled functions", 2012) for the part scores of a deformable part model.

For a part response map R and a quadratic deformation cost, the best score of the part for
each anchor position p is

    D(p) = max_q  R(q) - a_y dy^2 - b_y dy - a_x dx^2 - b_x dx,    (dy, dx) = q - p,

with a_x, a_y > 0 (eq 2 of the paper with a diagonal precision; the linear terms absorb the
ideal offset mu). The cost is separable, so the 2-D transform is a 1-D transform along x
followed by one along y, each also returning the argmax so part placements are recoverable.

No library offers this: scipy.ndimage and OpenCV have distance transforms of binary images
only, and grey dilation takes a fixed structuring element, not one per row with an argmax.
So it is written here twice, both exact:

- ``lower_envelope_1d``: the linear-time lower envelope of parabolas, vectorized across all
  rows of a batch (the scan over columns is inherently sequential; every row advances in
  lockstep, and the final read-out is one global ``searchsorted``);
- ``windowed_1d``: the brute-force maximum over displacements |d| <= r, vectorized over the
  whole batch. It is exact whenever r reaches the bound ``displacement_bound`` derived from
  the response range: a displacement d can only win if a d^2 + b d <= max R - min R.

``gdt_1d`` picks the windowed form when that bound is small (the usual case for trained
parts, and much faster in numpy) and the lower envelope otherwise.
"""

from __future__ import annotations

import math

import numpy as np

_BIG = 1e30


def lower_envelope_1d(values: np.ndarray, quad: np.ndarray, lin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """D[r, p] = max_q values[r, q] - quad[r] (q-p)^2 - lin[r] (q-p), and its argmax q.

    ``values`` (rows, n) finite; ``quad`` (rows,) > 0; ``lin`` (rows,). Lower envelope of
    parabolas on the negated problem, with the linear term folded into the sampled function:
    -(values) + lin q is minimized with the pure quadratic a (p - q)^2, then lin p is added back.
    """
    values = np.asarray(values, dtype=np.float64)
    rows, n = values.shape
    quad = np.broadcast_to(np.asarray(quad, dtype=np.float64), (rows,))
    lin = np.broadcast_to(np.asarray(lin, dtype=np.float64), (rows,))
    if np.any(quad <= 0):
        raise ValueError("lower_envelope_1d: quadratic deformation costs must be > 0")
    sampled = -values + lin[:, None] * np.arange(n)[None, :]
    lifted = sampled + quad[:, None] * (np.arange(n, dtype=np.float64) ** 2)[None, :]
    row = np.arange(rows)
    vertex = np.zeros((rows, n), dtype=np.int64)
    bound = np.full((rows, n + 1), _BIG)
    bound[:, 0] = -_BIG
    top = np.zeros(rows, dtype=np.int64)
    for q in range(1, n):
        lifted_q = lifted[:, q]
        while True:
            v = vertex[row, top]
            crossing = (lifted_q - lifted[row, v]) / (2.0 * quad * (q - v))
            pop = crossing <= bound[row, top]
            if not pop.any():
                break
            top[pop] -= 1
        top += 1
        vertex[row, top] = q
        bound[row, top] = crossing
        bound[row, top + 1] = _BIG
    # Read-out: for each p the active parabola is the last one whose left bound is < p.
    column = np.arange(n + 1)[None, :]
    clipped = np.clip(bound, -1.0, n + 1.0)
    clipped[column > top[:, None]] = n + 1.0
    stride = n + 3.0
    flat = (clipped + stride * row[:, None]).ravel()
    points = (np.arange(n, dtype=np.float64)[None, :] + stride * row[:, None]).ravel()
    count = np.searchsorted(flat, points, side="left").reshape(rows, n) - (n + 1) * row[:, None]
    winner = vertex[row[:, None], count - 1]
    p = np.arange(n)[None, :]
    best = -(quad[:, None] * (p - winner) ** 2 + sampled[row[:, None], winner]) + lin[:, None] * p
    return best, winner


def displacement_bound(values: np.ndarray, quad: np.ndarray, lin: np.ndarray) -> int:
    """Largest |q - p| that can be the argmax of any row (from a d^2 + b d <= range of R)."""
    spread = float(np.max(values) - np.min(values)) if values.size else 0.0
    quad = np.asarray(quad, dtype=np.float64)
    lin = np.abs(np.asarray(lin, dtype=np.float64))
    reach = (lin + np.sqrt(lin * lin + 4.0 * quad * spread)) / (2.0 * quad)
    return math.ceil(float(np.max(reach))) if reach.size else 0


def windowed_1d(values: np.ndarray, quad: np.ndarray, lin: np.ndarray, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """The same transform restricted to |q - p| <= radius (exact if radius >= the bound)."""
    values = np.asarray(values, dtype=np.float64)
    rows, n = values.shape
    quad = np.broadcast_to(np.asarray(quad, dtype=np.float64), (rows,))[:, None]
    lin = np.broadcast_to(np.asarray(lin, dtype=np.float64), (rows,))[:, None]
    best = values.copy()
    winner = np.broadcast_to(np.arange(n), (rows, n)).copy()
    for d in range(1, min(radius, n - 1) + 1):
        for step in (d, -d):
            candidate = np.full((rows, n), -np.inf)
            if step > 0:
                candidate[:, : n - step] = values[:, step:]
            else:
                candidate[:, -step:] = values[:, : n + step]
            candidate -= quad * step * step + lin * step
            better = candidate > best
            best = np.where(better, candidate, best)
            winner = np.where(better, np.arange(n) + step, winner)
    return best, winner


def gdt_1d(values: np.ndarray, quad: np.ndarray, lin: np.ndarray, max_window: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Exact 1-D transform along the last axis; windowed when provably enough, else envelope."""
    radius = displacement_bound(values, quad, lin)
    if radius <= max_window:
        return windowed_1d(values, quad, lin, radius)
    return lower_envelope_1d(values, quad, lin)


def gdt_2d(
    responses: np.ndarray, quad_yx: np.ndarray, lin_yx: np.ndarray, max_window: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """2-D transform of a batch of part response maps.

    ``responses`` (B, H, W); ``quad_yx`` and ``lin_yx`` (B, 2) as (y, x) coefficients.
    Returns the transformed maps (B, H, W) and the argmax row and column (B, H, W) int.
    """
    responses = np.asarray(responses, dtype=np.float64)
    batch, height, width = responses.shape
    quad_yx = np.asarray(quad_yx, dtype=np.float64).reshape(batch, 2)
    lin_yx = np.asarray(lin_yx, dtype=np.float64).reshape(batch, 2)
    along_x, col = gdt_1d(
        responses.reshape(batch * height, width),
        np.repeat(quad_yx[:, 1], height),
        np.repeat(lin_yx[:, 1], height),
        max_window,
    )
    along_x = along_x.reshape(batch, height, width)
    col = col.reshape(batch, height, width)
    by_column = along_x.transpose(0, 2, 1).reshape(batch * width, height)
    along_y, row = gdt_1d(by_column, np.repeat(quad_yx[:, 0], width), np.repeat(lin_yx[:, 0], width), max_window)
    best = along_y.reshape(batch, width, height).transpose(0, 2, 1)
    row = row.reshape(batch, width, height).transpose(0, 2, 1)
    col = np.take_along_axis(col, row, axis=1)
    return best, row, col


def bounded_gdt_2d(
    responses: np.ndarray, quad_yx: np.ndarray, lin_yx: np.ndarray, radius: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``gdt_2d`` with displacements limited to |dy|, |dx| <= radius (separable: a square window)."""
    responses = np.asarray(responses, dtype=np.float64)
    batch, height, width = responses.shape
    quad_yx = np.asarray(quad_yx, dtype=np.float64).reshape(batch, 2)
    lin_yx = np.asarray(lin_yx, dtype=np.float64).reshape(batch, 2)
    along_x, col = windowed_1d(
        responses.reshape(batch * height, width),
        np.repeat(quad_yx[:, 1], height),
        np.repeat(lin_yx[:, 1], height),
        radius,
    )
    along_x = along_x.reshape(batch, height, width)
    col = col.reshape(batch, height, width)
    by_column = along_x.transpose(0, 2, 1).reshape(batch * width, height)
    along_y, row = windowed_1d(by_column, np.repeat(quad_yx[:, 0], width), np.repeat(lin_yx[:, 0], width), radius)
    best = along_y.reshape(batch, width, height).transpose(0, 2, 1)
    row = row.reshape(batch, width, height).transpose(0, 2, 1)
    col = np.take_along_axis(col, row, axis=1)
    return best, row, col
