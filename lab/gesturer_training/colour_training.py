"""Fitting the colour stage (``colour.py``) of trained HOG class models.

For every class, from labelled images the HOG filters were not trained on:

1. the pixel table P(class | colour bin): pixel counts of the inner part of the class's
   boxes against every pixel outside its boxes (equal priors, add-one smoothing);
2. the ``top_k`` best HOG proposals of the class on every image (one shared detection per
   image for all classes), each labelled a hit when it overlaps the class's box by IoU >= 0.5,
   with the features of ``colour.proposal_features``;
3. a scikit-learn logistic regression (balanced classes, L2, ``c``) on the standardized
   features;
4. the threshold, recalibrated on the validation images for the new score (the same rule
   as the HOG threshold: the one maximizing TPR - FPR of top-1 detections).

Pure: images and models in, models out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
from sklearn.linear_model import LogisticRegression

from agents.gesturer.perception.colour import (
    COLOUR_TOP_K,
    INNER_SHRINK,
    N_COLOUR_BINS,
    ColourStage,
    colour_bins,
    pixel_table_from,
    proposal_features,
    region_counts,
    weight_integral,
)
from agents.gesturer.perception.detector import detect
from agents.gesturer.perception.model import ClassModel
from lab.gesturer_training.training import LabelledImage, iou, threshold_from_scores


def pixel_tables(images: Sequence[LabelledImage], symbols: Sequence[str]) -> dict[str, np.ndarray]:
    """P(class | colour bin) per symbol from the images' boxes (see the module docstring)."""
    inner = {s: np.zeros(N_COLOUR_BINS) for s in symbols}
    boxed = {s: np.zeros(N_COLOUR_BINS) for s in symbols}
    everything = np.zeros(N_COLOUR_BINS)
    for image in images:
        bins = colour_bins(image.rgb)
        everything += np.bincount(bins.ravel(), minlength=N_COLOUR_BINS)
        for symbol in symbols:
            if symbol not in image.boxes:
                continue
            boxed[symbol] += region_counts(bins, image.boxes[symbol], 0.0)
            if symbol not in image.difficult:
                inner[symbol] += region_counts(bins, image.boxes[symbol], -INNER_SHRINK)
    return {s: pixel_table_from(inner[s], everything - boxed[s]) for s in symbols}


def _top_k(models: dict[str, ClassModel], image: LabelledImage, top_k: int) -> dict[str, list]:
    proposals = detect(image.rgb, list(models.values())).proposals
    return {s: proposals[s][:top_k] for s in models}


def fit_colour_stages(
    models: dict[str, ClassModel],
    images: Sequence[LabelledImage],
    validation: Sequence[LabelledImage],
    c: float = 1.0,
    top_k: int = COLOUR_TOP_K,
    progress: Callable[[str], None] = lambda message: None,
) -> dict[str, ClassModel]:
    """The models with a colour stage fitted on ``images`` and thresholds recalibrated on
    ``validation``. Any colour stage the models already have is ignored and replaced."""
    hog = {s: replace(m, colour=None) for s, m in models.items()}
    tables = pixel_tables(images, list(hog))
    features: dict[str, list[np.ndarray]] = {s: [] for s in hog}
    labels: dict[str, list[bool]] = {s: [] for s in hog}
    for n, image in enumerate(images):
        bins = colour_bins(image.rgb)
        for symbol, found in _top_k(hog, image, top_k).items():
            if symbol in image.difficult or not found:
                continue
            integral = weight_integral(bins, tables[symbol])
            features[symbol].append(
                proposal_features(integral, np.array([p.box_px for p in found]), np.array([p.dpm_score for p in found]))
            )
            labels[symbol] += [symbol in image.boxes and iou(p.box_px, image.boxes[symbol]) >= 0.5 for p in found]
        if (n + 1) % 100 == 0:
            progress(f"colour stage: proposals of {n + 1}/{len(images)} images")
    fitted = {}
    for symbol, model in hog.items():
        x, y = np.vstack(features[symbol]), np.array(labels[symbol])
        if y.all() or not y.any():
            raise ValueError(f"fit_colour_stages({symbol!r}): the proposals need both hits and misses")
        mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-3
        regression = LogisticRegression(C=c, class_weight="balanced", max_iter=2000).fit((x - mean) / scale, y)
        stage = ColourStage(
            tables[symbol].astype(np.float32),
            mean,
            scale,
            regression.coef_[0].astype(np.float64),
            float(regression.intercept_[0]),
        )
        info = {
            **model.info,
            "hog_threshold": model.threshold,
            "colour_fit_images": len(images),
            "colour_fit_proposals": int(y.size),
            "colour_fit_hits": int(y.sum()),
            "colour_c": c,
        }
        fitted[symbol] = replace(model, colour=stage, info=info)
    tops: dict[str, tuple[list[float], list[float]]] = {s: ([], []) for s in fitted}
    for image in validation:
        for symbol, found in _top_k(fitted, image, 1).items():
            if symbol in image.difficult or not found:
                continue
            hit = symbol in image.boxes and iou(found[0].box_px, image.boxes[symbol]) >= 0.5
            tops[symbol][0 if hit else 1].append(found[0].score)
    out = {}
    for symbol, model in fitted.items():
        threshold, stats = threshold_from_scores(*tops[symbol])
        progress(
            f"{symbol}: colour stage weights {np.round(model.colour.weights, 2).tolist()}, threshold "
            f"{threshold:.3f} ({stats})"
        )
        out[symbol] = replace(model, threshold=threshold, info={**model.info, **stats})
    return out
