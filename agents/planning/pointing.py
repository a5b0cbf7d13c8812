"""Pointing success model (eq 3): von Mises-Fisher ambiguity of a pointing gesture.

From a pointing origin o (the shoulder, ``shoulder_height_m`` above a cell centre) the
directions u_j = (c_j - o) / |c_j - o| to every object centroid c_j are unit 3-D vectors.
Pointing at target i, an observer with isotropic angular error picks object j with
probability proportional to the vMF density exp(kappa cos theta_ij), theta_ij being the angle
between u_i and u_j. The success probability is the diagonal term (eq 3):

    P_i(s | x_k) = exp(kappa) / sum_j exp(kappa cos theta_ij).

Because the directions are 3-D from shoulder height, a nearer, lower object does not hide a
farther one behind it: the robot can point over it (Sec. VII-A).
"""

from __future__ import annotations

import numpy as np

PAPER_KAPPA = 65.0
"""The paper's calibrated vMF concentration (dimensionless)."""


def pointing_directions(origins_xyz: np.ndarray, objects_xyz: np.ndarray) -> np.ndarray:
    """Unit vectors from each origin (..., 3) to each object (n, 3): shape (..., n, 3)."""
    origins_xyz = np.asarray(origins_xyz, dtype=float)
    objects_xyz = np.asarray(objects_xyz, dtype=float)
    if objects_xyz.ndim != 2 or objects_xyz.shape[1] != 3:
        raise ValueError(f"objects_xyz must have shape (n, 3), got {objects_xyz.shape}")
    if origins_xyz.shape[-1] != 3:
        raise ValueError(f"origins_xyz must end in 3 (x, y, z), got {origins_xyz.shape}")
    delta = objects_xyz - origins_xyz[..., None, :]
    norm = np.linalg.norm(delta, axis=-1, keepdims=True)
    return delta / np.maximum(norm, 1e-9)


def selection_probabilities(origins_xyz: np.ndarray, objects_xyz: np.ndarray, kappa: float = PAPER_KAPPA) -> np.ndarray:
    """P(observer picks object j | pointing at target i from origin): shape (..., n, n),
    indexed [..., i, j]; each row (fixed origin and target) sums to 1.

    Computed as 1 / sum_j exp(kappa (cos theta_ij - 1))-style ratios, which cannot overflow.
    """
    if not kappa > 0.0:
        raise ValueError(f"kappa must be positive, got {kappa}")
    directions = pointing_directions(origins_xyz, objects_xyz)
    cos_theta = np.clip(directions @ np.swapaxes(directions, -1, -2), -1.0, 1.0)
    diagonal = np.arange(objects_xyz.shape[0] if np.ndim(objects_xyz) == 2 else 0)
    cos_theta[..., diagonal, diagonal] = 1.0  # exact, so that P(s) <= 1 holds in floating point
    weights = np.exp(kappa * (cos_theta - 1.0))
    return weights / weights.sum(axis=-1, keepdims=True)


def success_probability(
    origins_xyz: np.ndarray, objects_xyz: np.ndarray, target_index: int, kappa: float = PAPER_KAPPA
) -> np.ndarray:
    """Eq 3 for one target from every origin (..., 3): shape (...,), values in (0, 1].

    Only the target's row of the selection matrix is formed: O(origins x objects).
    """
    objects_xyz = np.asarray(objects_xyz, dtype=float)
    if objects_xyz.ndim != 2 or objects_xyz.shape[1] != 3:
        raise ValueError(f"objects_xyz must have shape (n, 3), got {objects_xyz.shape}")
    if not 0 <= target_index < len(objects_xyz):
        raise ValueError(f"target_index {target_index} out of range for {len(objects_xyz)} objects")
    if not kappa > 0.0:
        raise ValueError(f"kappa must be positive, got {kappa}")
    origins_xyz = np.asarray(origins_xyz, dtype=float)
    if origins_xyz.shape[-1] != 3:
        raise ValueError(f"origins_xyz must end in 3 (x, y, z), got {origins_xyz.shape}")
    shape = origins_xyz.shape[:-1]
    flat = origins_xyz.reshape(-1, 3)
    out = np.empty(len(flat))
    # Component-wise on (chunk, n) arrays: no (..., n, 3) intermediates, and chunks small
    # enough to stay in cache (a 20 x 20 m grid at 0.05 m with 40 objects: 6.4 M angles).
    for start in range(0, len(flat), 4096):
        o = flat[start : start + 4096]
        delta = [objects_xyz[None, :, axis] - o[:, axis, None] for axis in range(3)]
        norm = np.maximum(np.sqrt(delta[0] ** 2 + delta[1] ** 2 + delta[2] ** 2), 1e-9)
        dot = sum(component * component[:, target_index, None] for component in delta)
        cos_theta = np.clip(dot / (norm * norm[:, target_index, None]), -1.0, 1.0)
        cos_theta[:, target_index] = 1.0  # exact, so that P(s) <= 1 holds in floating point
        out[start : start + 4096] = 1.0 / np.exp(kappa * (cos_theta - 1.0)).sum(axis=1)
    return out.reshape(shape)
