"""HOG-style cell features over an image pyramid shared by every class and view.

Why not ``cv2.HOGDescriptor``: its ``compute`` returns, per detection window and stride,
block-major vectors of overlapping normalized 2x2-cell blocks. A deformable part model needs
the opposite layout: one dense map of per-cell feature vectors that any root or part filter
can be correlated with at any cell offset. So the gradients come from OpenCV (``cv2.Sobel``,
``cv2.cartToPolar``) and are binned into cells here with ``np.bincount`` (no library bins a
gradient field into a cell grid with soft orientation votes).

Per cell there are ``N_CHANNELS = 16`` values (the reduced Felzenszwalb HOG plus colour):
- 9 contrast-insensitive orientation bins, each normalized by the energy of the four 2x2
  blocks that contain the cell, truncated at 0.2 and summed over the four normalizations;
- 4 texture-energy values (one per block normalization, summed over orientations);
- 3 colour values: the cell's intensity-weighted chromaticity r, g, b minus 1/3. The demo
  objects share shapes and differ in colour, which gradients alone cannot tell apart.

Pyramid levels are indexed by ``level``; level ``i`` has cells of
``base_cell_px * 2 ** (i / phases)`` original-image pixels. Level ``i - phases`` has cells of
half the size: that is where the part filters of a root found at level ``i`` live ("parts at
twice the resolution"). Within one phase, coarser octaves come from summing 2x2 blocks of
unnormalized cell histograms, so gradients are computed once per phase.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

N_ORIENTATIONS = 9
N_CHANNELS = N_ORIENTATIONS + 4 + 3
TRUNCATION = 0.2
_EPS = 1e-4


@dataclass(frozen=True)
class FeatureLevel:
    """One pyramid level: ``features`` is (rows, cols, N_CHANNELS) float32, unpadded;
    cell ``(r, c)`` covers original-image pixels ``[c * cell_px, (c + 1) * cell_px)`` in x."""

    level: int
    cell_px: float
    features: np.ndarray


@dataclass(frozen=True)
class FeaturePyramid:
    """Levels keyed by index; ``image_shape`` is (height_px, width_px) of the source image."""

    levels: dict[int, FeatureLevel]
    image_shape: tuple[int, int]
    base_cell_px: float
    phases: int


def level_cell_px(level: int, base_cell_px: float, phases: int) -> float:
    """Cell size in original-image pixels of pyramid level ``level``."""
    return base_cell_px * 2.0 ** (level / phases)


def _pixel_votes(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-pixel orientation bins (two soft votes) and magnitudes from the strongest channel.

    Returns ``bin0`` (H, W) int, ``weight0`` and ``weight1`` (H, W) float32 (magnitude times
    the linear-interpolation share of ``bin0`` and ``bin0 + 1``).
    """
    image = rgb.astype(np.float32)
    gx = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=1)
    gy = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=1)
    energy = gx * gx + gy * gy
    best_gx, best_gy, best_energy = gx[..., 0], gy[..., 0], energy[..., 0]
    for channel in (1, 2):
        stronger = energy[..., channel] > best_energy
        best_gx = np.where(stronger, gx[..., channel], best_gx)
        best_gy = np.where(stronger, gy[..., channel], best_gy)
        best_energy = np.maximum(best_energy, energy[..., channel])
    magnitude, angle = cv2.cartToPolar(best_gx, best_gy)
    # Unsigned orientation in bins: angle in [0, 2 pi) folded onto [0, pi), then soft votes to
    # the two nearest bin centres (written without float modulo, which is slow in numpy).
    position = angle * np.float32(N_ORIENTATIONS / math.pi)
    position -= np.float32(N_ORIENTATIONS) * (position >= N_ORIENTATIONS)
    position -= np.float32(0.5)
    floor = (position + np.float32(1.0)).astype(np.int32) - 1
    share1 = position - floor
    bin0 = np.where(floor < 0, floor + N_ORIENTATIONS, floor)
    weight1 = magnitude * share1
    return bin0, magnitude - weight1, weight1


def _cell_sums(rgb: np.ndarray, cell_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Unnormalized orientation histograms (rows, cols, 9) and RGB sums (rows, cols, 3)."""
    rows, cols = rgb.shape[0] // cell_px, rgb.shape[1] // cell_px
    rgb = rgb[: rows * cell_px, : cols * cell_px]
    bin0, weight0, weight1 = _pixel_votes(rgb)
    cell_row = np.arange(rows * cell_px) // cell_px
    cell_col = np.arange(cols * cell_px) // cell_px
    cell = (cell_row[:, None] * cols + cell_col[None, :]) * N_ORIENTATIONS
    n_bins = rows * cols * N_ORIENTATIONS
    hist = np.bincount((cell + bin0).ravel(), weight0.ravel(), minlength=n_bins)
    hist += np.bincount((cell + (bin0 + 1) % N_ORIENTATIONS).ravel(), weight1.ravel(), minlength=n_bins)
    colour = cv2.resize(rgb.astype(np.float32), (cols, rows), interpolation=cv2.INTER_AREA) * np.float32(
        cell_px * cell_px
    )
    return hist.reshape(rows, cols, N_ORIENTATIONS).astype(np.float32), colour


def _pool2(array: np.ndarray) -> np.ndarray:
    rows, cols = array.shape[0] // 2, array.shape[1] // 2
    return array[: 2 * rows, : 2 * cols].reshape(rows, 2, cols, 2, -1).sum(axis=(1, 3))


def _normalize(hist: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """Block-normalized HOG (9 + 4 channels) and chromaticity (3) of one level's cell sums."""
    hist = hist.astype(np.float32)
    ones = np.ones(N_ORIENTATIONS, dtype=np.float32)
    energy = (hist * hist) @ ones
    padded = np.pad(energy, 1)
    block = padded[:-1, :-1] + padded[1:, :-1] + padded[:-1, 1:] + padded[1:, 1:]
    inverse = 1.0 / np.sqrt(block + np.float32(_EPS))
    rows, cols = hist.shape[:2]
    out = np.empty((rows, cols, N_CHANNELS), dtype=np.float32)
    orient = np.zeros(hist.shape, dtype=np.float32)
    for k, (dr, dc) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
        normalized = np.minimum(hist * inverse[dr : dr + rows, dc : dc + cols, None], np.float32(TRUNCATION))
        orient += normalized
        out[..., N_ORIENTATIONS + k] = (normalized @ ones) * np.float32(0.2357)
    out[..., :N_ORIENTATIONS] = 0.5 * orient
    total = colour.sum(axis=2, keepdims=True)
    out[..., N_ORIENTATIONS + 4 :] = (colour / np.maximum(total, 1e-6) - 1.0 / 3.0) * (total > 1e-6)
    return out


def build_pyramid(
    rgb: np.ndarray,
    levels: range | list[int],
    base_cell_px: float = 2.0,
    phases: int = 2,
) -> FeaturePyramid:
    """Compute the feature maps of the requested pyramid levels of one RGB image.

    ``rgb`` is (H, W, 3) uint8. Only the phases and octaves that the requested levels need are
    computed. Raises ValueError on a non-RGB image.
    """
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"build_pyramid: expected an (H, W, 3) RGB image, got shape {rgb.shape}")
    wanted = sorted({int(level) for level in levels})
    if not wanted or wanted[0] < 0:
        raise ValueError(f"build_pyramid: levels must be non-negative, got {wanted}")
    if abs(base_cell_px - round(base_cell_px)) > 1e-9:
        raise ValueError("build_pyramid: base_cell_px must be a whole number of pixels")
    out: dict[int, FeatureLevel] = {}
    height, width = rgb.shape[:2]
    for phase in range(phases):
        phase_levels = [level for level in wanted if level % phases == phase]
        if not phase_levels:
            continue
        scale = 2.0 ** (-phase / phases)
        image = rgb
        if phase:
            size = (max(1, round(width * scale)), max(1, round(height * scale)))
            image = cv2.resize(rgb.astype(np.float32), size, interpolation=cv2.INTER_AREA)
        hist, colour = _cell_sums(image, round(base_cell_px))
        octave = 0
        for level in phase_levels:
            while octave < level // phases:
                hist, colour = _pool2(hist), _pool2(colour)
                octave += 1
            if min(hist.shape[:2]) < 1:
                continue
            out[level] = FeatureLevel(
                level=level,
                cell_px=level_cell_px(level, base_cell_px, phases),
                features=_normalize(hist, colour),
            )
    return FeaturePyramid(levels=out, image_shape=(height, width), base_cell_px=base_cell_px, phases=phases)
