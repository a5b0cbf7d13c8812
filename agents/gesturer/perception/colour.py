"""Colour rescoring of a class's best HOG proposals (an addition to the paper's detector).

The DPM scores gradients plus a coarse per-cell chromaticity; at low scores it still puts
boxes on objects of similar shape and neighbouring colour (the purple block on the blue mug,
the brown teddy on the yellow duck or the red car) or on part of the right object. The demo
objects differ by colour far more than by shape, so a cheap second stage looks at the pixels
of the few best proposals of each class:

- every pixel gets a colour bin (OpenCV HSV: ``HUE_BINS`` x ``SAT_BINS`` hue-saturation bins
  plus one bin for dark pixels, whose hue is noise) and, per class, the weight
  P(class | bin) from a pixel table learned from training boxes (``pixel_table_from``);
- a proposal's features are its DPM score and the mean weight in three regions: the box, its
  inner part (shrunk by ``INNER_SHRINK`` per side) and a ring around it (the box grown by
  ``RING_GROW`` per side, minus the box). A box on another object has little object colour
  inside; a box on part of the object has object colour in its ring. The means come from
  an integral image of the weights (8-bit lookup, ``cv2.integral``), so a proposal costs a
  few lookups (the whole stage about 1 ms per 320 x 240 frame for five classes);
- a per-class logistic regression (scikit-learn, fitted on proposals of renders the HOG
  filters were not trained on) maps the features to the log-odds that the proposal hits
  the object: the class's final score, to which its calibrated threshold applies.

Only the ``COLOUR_TOP_K`` best proposals (by DPM score, after NMS) of a class are rescored.
Everything is pure: pixels and boxes in, numbers out.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

HUE_BINS = 12
SAT_BINS = 4
N_COLOUR_BINS = HUE_BINS * SAT_BINS + 1
"""Hue x saturation bins, plus the last bin for dark pixels (HSV value < ``DARK_VALUE``)."""
DARK_VALUE = 40
"""HSV value (0..255) under which a pixel's hue is not trusted."""
INNER_SHRINK = 0.2
"""The inner region is the box shrunk by this fraction of its width/height on each side."""
RING_GROW = 0.3
"""The ring is the box grown by this fraction of its width/height on each side, minus the box."""
COLOUR_TOP_K = 12
"""Proposals per class (best DPM scores after NMS) that the colour stage rescores."""
FEATURE_NAMES = ("dpm_score", "colour_in_box", "colour_inner", "colour_ring")
N_FEATURES = len(FEATURE_NAMES)

WEIGHT_LEVELS = 255
"""P(class | colour) is quantized to 1/255 for the integral image (8-bit lookup, integer sums)."""

UNSEEN_COLOUR_SHARE = 0.5
"""Share of a room's pixels assumed to be of any colour, training room or not (``pixel_table_from``)."""

GROWTHS = (0.0, -INNER_SHRINK, RING_GROW)
"""The box, its inner part, the box with its ring: the three windows of ``proposal_features``."""


@dataclass(frozen=True)
class ColourStage:
    """One class's colour stage.

    ``pixel_table`` (N_COLOUR_BINS,): P(class | pixel colour bin) in [0, 1] with equal priors.
    ``mean``, ``scale``, ``weights`` (N_FEATURES,) and ``intercept``: the logistic regression
    over the standardized features ``(x - mean) / scale``; ``score`` is its log-odds
    (dimensionless).
    """

    pixel_table: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    intercept: float

    def score(self, features: np.ndarray) -> np.ndarray:
        """Log-odds of (n, N_FEATURES) feature rows."""
        return ((features - self.mean) / self.scale) @ self.weights + self.intercept


def colour_bins(rgb: np.ndarray) -> np.ndarray:
    """(H, W) uint8 colour-bin index (0 .. N_COLOUR_BINS - 1) of every pixel of an (H, W, 3) uint8 RGB image.

    Single-channel OpenCV operations throughout: 3-channel lookups and numpy reductions over
    channels cost several times more per frame.
    """
    levels = np.arange(256)
    hue_lut = (np.minimum(levels, 179) * HUE_BINS // 180 * SAT_BINS).astype(np.uint8)
    sat_lut = (levels * SAT_BINS // 256).astype(np.uint8)
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    bins = cv2.add(cv2.LUT(cv2.extractChannel(hsv, 0), hue_lut), cv2.LUT(cv2.extractChannel(hsv, 1), sat_lut))
    _, dark = cv2.threshold(cv2.extractChannel(hsv, 2), DARK_VALUE - 1, N_COLOUR_BINS - 1, cv2.THRESH_BINARY_INV)
    return cv2.max(bins, dark)


def _windows(boxes: np.ndarray, grow: float, shape: tuple[int, int]) -> np.ndarray:
    """(n, 4) int pixel windows [x0, y0, x1, y1) of (n, 4) boxes grown (shrunk if negative)
    by ``grow`` of their size per side, clipped to the image of (height, width) ``shape``."""
    size = np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]] * 2, axis=1)
    grown = boxes + grow * size * np.array([-1.0, -1.0, 1.0, 1.0])
    out = np.concatenate([np.floor(grown[:, :2]), np.ceil(grown[:, 2:])], axis=1).astype(np.int64)
    limits = np.array([shape[1], shape[0], shape[1], shape[0]])
    out = np.clip(out, 0, limits)
    out[:, 2:] = np.maximum(out[:, 2:], out[:, :2])
    return out


def weight_integral(bins: np.ndarray, pixel_table: np.ndarray) -> np.ndarray:
    """(H + 1, W + 1) int32 integral image of P(class | colour) over an image's colour bins, in
    units of 1 / WEIGHT_LEVELS."""
    lut = np.zeros(256, dtype=np.uint8)
    lut[:N_COLOUR_BINS] = np.round(np.clip(pixel_table, 0.0, 1.0) * WEIGHT_LEVELS).astype(np.uint8)
    return cv2.integral(cv2.LUT(bins, lut), sdepth=cv2.CV_32S)


def proposal_features(integral: np.ndarray, boxes: np.ndarray, dpm_scores: np.ndarray) -> np.ndarray:
    """(n, N_FEATURES) rows for (n, 4) boxes (x0, y0, x1, y1) px with their DPM scores:
    DPM score, mean P(class | colour) in the box, in its inner part, in the ring around it
    (0 where the ring lies outside the image; the box's mean where the inner part is empty).
    The three windows of every box are computed together (``_windows`` semantics)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    height, width = integral.shape[0] - 1, integral.shape[1] - 1
    grow = np.array(GROWTHS)[:, None]  # (3, 1): box, inner part, box with ring
    w, h = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    x0 = np.clip(np.floor(boxes[:, 0] - grow * w), 0, width).astype(np.intp)
    y0 = np.clip(np.floor(boxes[:, 1] - grow * h), 0, height).astype(np.intp)
    x1 = np.maximum(np.clip(np.ceil(boxes[:, 2] + grow * w), 0, width).astype(np.intp), x0)
    y1 = np.maximum(np.clip(np.ceil(boxes[:, 3] + grow * h), 0, height).astype(np.intp), y0)
    sums = (integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]) / WEIGHT_LEVELS
    counts = ((x1 - x0) * (y1 - y0)).astype(np.float64)
    box_mean = sums[0] / np.maximum(counts[0], 1.0)
    inner_mean = np.where(counts[1] > 0, sums[1] / np.maximum(counts[1], 1.0), box_mean)
    ring_count = counts[2] - counts[0]
    ring_mean = np.where(ring_count > 0, (sums[2] - sums[0]) / np.maximum(ring_count, 1.0), 0.0)
    return np.stack([np.asarray(dpm_scores, dtype=np.float64), box_mean, inner_mean, ring_mean], axis=1)


def region_counts(bins: np.ndarray, box: tuple[float, ...], grow: float) -> np.ndarray:
    """(N_COLOUR_BINS,) pixel counts per colour bin in ``box`` grown by ``grow`` per side."""
    x0, y0, x1, y1 = _windows(np.asarray(box, dtype=np.float64).reshape(1, 4), grow, bins.shape)[0]
    return np.bincount(bins[y0:y1, x0:x1].ravel(), minlength=N_COLOUR_BINS).astype(np.float64)


def pixel_table_from(
    counts_object: np.ndarray, counts_rest: np.ndarray, unseen_share: float = UNSEEN_COLOUR_SHARE
) -> np.ndarray:
    """P(class | bin) with equal priors from pixel counts of the class's boxes and of the rest.

    The object's colours are known from its renders; the rest is one training room, and a room
    nobody has seen holds colours it did not (a grey or brown box). So the rest's distribution
    is a mixture: its counts (add-one smoothed) with weight 1 - ``unseen_share``, uniform over
    the bins with ``unseen_share``. Without that mixture a bin neither the object nor the
    training room showed got P(class | bin) near 1 for every class (the object's add-one
    pseudo-count is large against its few pixels, the rest's tiny against millions): the ball,
    block and mug stages took a grey cylinder for their object (clutter seed 3).
    """
    p_object = (counts_object + 1.0) / (counts_object.sum() + N_COLOUR_BINS)
    p_seen = (counts_rest + 1.0) / (counts_rest.sum() + N_COLOUR_BINS)
    p_rest = (1.0 - unseen_share) * p_seen + unseen_share / N_COLOUR_BINS
    return (p_object / (p_object + p_rest)).astype(np.float32)
