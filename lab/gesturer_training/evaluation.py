"""Detector evaluation: average precision of the per-class detections, localization error.

The detector's output is one detection per class and image (its best proposal), so AP is
computed over those top-1 detections, PASCAL VOC style: a detection is a true positive when
its box overlaps the object's box by IoU >= 0.5; objects marked difficult are neither counted
nor penalized; objects never detected still count in the recall denominator. AP is the area
under the monotone (interpolated) precision-recall curve. scikit-learn's
``average_precision_score`` cannot be used here: it assumes every positive appears in the
ranked list, but missed objects do not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ScoredDetection:
    """One image's top-1 detection of a class: its score and whether it hit the object."""

    score: float
    true_positive: bool


def average_precision(detections: Sequence[ScoredDetection], n_objects: int) -> float:
    """VOC AP (all-points interpolation) of ranked detections against ``n_objects`` objects."""
    if n_objects <= 0:
        return float("nan")
    if not detections:
        return 0.0
    order = np.argsort([-d.score for d in detections], kind="stable")
    hits = np.array([detections[i].true_positive for i in order], dtype=np.float64)
    tp = np.cumsum(hits)
    fp = np.cumsum(1.0 - hits)
    recall = np.concatenate([[0.0], tp / n_objects])
    precision = np.concatenate([[1.0], tp / np.maximum(tp + fp, 1e-12)])
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    return float(np.sum((recall[1:] - recall[:-1]) * precision[1:]))


@dataclass(frozen=True)
class EvaluationImage:
    """One held-out image with its truth: boxes, difficult objects, object centres and
    horizontal ranges in the frame of ``cam2frame`` (4x4), and the 3x3 camera matrix."""

    rgb: np.ndarray
    boxes: dict[str, tuple[float, float, float, float]]
    difficult: frozenset[str]
    centres_m: dict[str, np.ndarray]
    ranges_m: dict[str, float]
    camera_matrix: np.ndarray
    cam2frame: np.ndarray


@dataclass(frozen=True)
class EvaluationResult:
    """Per-class AP; localization errors (m) of true positives with their ranges (m)."""

    ap_per_class: dict[str, float]
    n_objects: dict[str, int]
    loc_errors_m: np.ndarray
    loc_ranges_m: np.ndarray
    loc_sigmas_m: np.ndarray


def evaluate(images: Sequence[EvaluationImage], models: dict, max_range_m: float = 2.5) -> EvaluationResult:
    """Run the detector on every image; score top-1 detections per class within ``max_range_m``.

    Objects farther than ``max_range_m`` count like difficult ones (neither hit nor miss).
    """
    from agents.gesturer.perception.detector import detect
    from agents.gesturer.perception.localization import LocalizationError, localize_box
    from lab.gesturer_training.training import iou

    symbols = list(models)
    scored: dict[str, list[ScoredDetection]] = {s: [] for s in symbols}
    counts = dict.fromkeys(symbols, 0)
    errors, ranges, sigmas = [], [], []
    for image in images:
        result = detect(image.rgb, models)
        for symbol in symbols:
            present = symbol in image.boxes
            ignored = present and (symbol in image.difficult or image.ranges_m[symbol] > max_range_m)
            if ignored:
                continue
            counts[symbol] += int(present)
            found = result.proposals[symbol]
            if not found:
                continue
            top = found[0]
            hit = present and iou(top.box_px, image.boxes[symbol]) >= 0.5
            scored[symbol].append(ScoredDetection(top.score, hit))
            if hit:
                try:
                    estimate = localize_box(top.box_px, models[symbol].height_m, image.camera_matrix, image.cam2frame)
                except LocalizationError:
                    continue
                errors.append(float(np.linalg.norm(estimate.centroid_m[:2] - image.centres_m[symbol][:2])))
                ranges.append(image.ranges_m[symbol])
                sigmas.append(estimate.sigma_xy_m)
    return EvaluationResult(
        ap_per_class={s: average_precision(scored[s], counts[s]) for s in symbols},
        n_objects=counts,
        loc_errors_m=np.array(errors),
        loc_ranges_m=np.array(ranges),
        loc_sigmas_m=np.array(sigmas),
    )


RANGE_EDGES_M = (2.5, 3.5, 5.0)
"""Upper edges of the range bins of ``recall_by_range`` (issue 14: recall at 2.5, 3.5, 5 m)."""


def recall_by_range(
    images: Sequence[EvaluationImage], models: dict, edges_m: Sequence[float] = RANGE_EDGES_M
) -> dict[str, dict[str, dict[str, float | int | None]]]:
    """Per class and range bin (0, e1], (e1, e2], ...: the share of the objects present (not
    difficult) that the detector reports (its accepted top detection, IoU >= 0.5 with the
    object's box), and how many objects the bin holds. ``{symbol: {"2.5": {"recall": r,
    "n": n}, ...}}``; recall None for an empty bin. Ranges are horizontal, camera to centre."""
    from agents.gesturer.perception.detector import detect
    from lab.gesturer_training.training import iou

    edges = [float(e) for e in edges_m]
    hits = {s: [0] * len(edges) for s in models}
    counts = {s: [0] * len(edges) for s in models}
    for image in images:
        result = detect(image.rgb, models)
        for symbol, box in image.boxes.items():
            if symbol not in models or symbol in image.difficult:
                continue
            k = int(np.searchsorted(edges, image.ranges_m[symbol], side="left"))
            if k >= len(edges):
                continue
            counts[symbol][k] += 1
            found = result.best.get(symbol)
            hits[symbol][k] += int(found is not None and iou(found.box_px, box) >= 0.5)
    return {
        symbol: {
            f"{edge:g}": {
                "recall": round(hits[symbol][k] / counts[symbol][k], 4) if counts[symbol][k] else None,
                "n": counts[symbol][k],
            }
            for k, edge in enumerate(edges)
        }
        for symbol in models
    }
