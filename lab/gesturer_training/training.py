"""Training one class model from labelled images: latent linear SVM with hard-negative mining.

The recipe follows Felzenszwalb et al.'s DPM training, cut to what a few minutes allow:

1. Split the class's boxes into viewpoint clusters by aspect ratio (the DPM initialization);
   each view gets a root of 3 cells on its short side (small, far objects must fit).
2. Root-only linear SVM per view on the root windows that best overlap each box, against
   random windows of the same images that do not overlap it (other objects included).
3. Parts: four 4 x 4 filters at twice the resolution, placed greedily where the root filter,
   upsampled 2x, has the most positive weight; deformation costs start at 0.1 per cell^2.
4. Latent rounds: each positive takes the best-scoring view, level and placement among root
   windows overlapping its box by IoU >= 0.6, with part placements from the distance
   transform; negatives are the highest-scoring windows of the current model on a fresh
   random three quarters of the images, away from the class's box (hard negatives, cached
   across rounds, capped), plus the best windows of the current model on other known objects
   (every other known object is a negative for the class: the confusions that matter most),
   any window overlapping the other object's box by IoU >= 0.3 and the class's own box by
   at most 0.3, so a window on part of a larger object counts too. Training images are used with their mirror
   images. One scikit-learn
   LinearSVC is fitted on the mixture's block vectors so the views' scores are comparable.
5. A ridge regressor from part placements to box edges per view; the score threshold is
   calibrated on held-out images (the threshold maximizing TPR - FPR of top-1 detections).

Everything is pure: images and boxes in, ClassModel out; the generator ``rng`` is passed in.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from sklearn.linear_model import Ridge
from sklearn.svm import LinearSVC

from agents.gesturer.perception.detector import (
    PAD_CELLS,
    anchors_for,
    correlate,
    detect,
    detect_in_pyramid,
    padded_level,
    part_scores_at,
    regression_input,
    root_box_px,
)
from agents.gesturer.perception.features import N_CHANNELS, FeaturePyramid, build_pyramid, level_cell_px
from agents.gesturer.perception.model import PART_RADIUS, PART_SHAPE, ClassModel, PartFilter, ViewModel

Box = tuple[float, float, float, float]

BIAS_FEATURE = 10.0
"""Value of the constant feature whose weight (times this) is a view's bias. The SVM
regularizes it like any weight; a large value makes a strongly negative bias cheap, which an
empty floor (all-zero features) needs to score below real objects (DPM uses 10 too)."""


@dataclass(frozen=True)
class LabelledImage:
    """An (H, W, 3) uint8 RGB image and the tight boxes (x0, y0, x1, y1) px of visible objects."""

    rgb: np.ndarray
    boxes: dict[str, Box]
    difficult: frozenset[str] = frozenset()
    """Objects cut by the border or mostly hidden: not positives, not negatives, not scored."""


@dataclass(frozen=True)
class TrainingConfig:
    """Knobs of the recipe; defaults are what the shipped models were trained with."""

    n_views: int = 2
    root_short_cells: int = 3
    root_long_max_cells: int = 8
    n_parts: int = 4
    svm_c: float = 0.01
    latent_rounds: int = 3
    random_negatives_per_image: int = 12
    hard_negatives_per_image: int = 6
    hard_negative_cap: int = 12000
    min_positive_iou: float = 0.6
    negative_max_iou: float = 0.3
    initial_quad: float = 0.1
    min_quad: float = 0.01
    mirror: bool = True
    mining_fraction: float = 0.75
    """Share of the images searched for hard negatives in each latent round (a fresh draw each round)."""
    other_object_negatives_per_positive: int = 3
    """Windows on other known objects added as negatives each round, per positive."""
    other_object_min_iou: float = 0.3
    """A negative on another object is the current model's best window overlapping that object's
    box by at least this IoU (and the class's own box by at most ``negative_max_iou``). Lower
    than ``min_positive_iou``: the confusions that matter are often windows on part of a larger
    object (the block model on the car's body)."""
    min_view_positives: int = 20
    """A view that wins fewer positives in the last round is dropped (a dead mixture component
    would still score, with no box regressor fitted)."""
    base_cell_px: float = 2.0
    phases: int = 2


def iou(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Intersection over union of two (x0, y0, x1, y1) boxes."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def _iou_grid(box: Box, rows: int, cols: int, root_shape: tuple[int, int], cell_px: float, pad: int) -> np.ndarray:
    """IoU of ``box`` with the root window at every padded cell (rows, cols)."""
    x0 = (np.arange(cols) - pad) * cell_px
    y0 = (np.arange(rows) - pad) * cell_px
    w, h = root_shape[1] * cell_px, root_shape[0] * cell_px
    ix = np.clip(np.minimum(x0 + w, box[2]) - np.maximum(x0, box[0]), 0, None)
    iy = np.clip(np.minimum(y0 + h, box[3]) - np.maximum(y0, box[1]), 0, None)
    inter = iy[:, None] * ix[None, :]
    union = w * h + (box[2] - box[0]) * (box[3] - box[1]) - inter
    return inter / union


def _level_for(box: Box, root_shape: tuple[int, int], config: TrainingConfig) -> int:
    cell = math.sqrt(max(box[2] - box[0], 1.0) * max(box[3] - box[1], 1.0) / (root_shape[0] * root_shape[1]))
    return max(config.phases, round(config.phases * math.log2(cell / config.base_cell_px)))


def _root_shape(aspect_w_over_h: float, config: TrainingConfig) -> tuple[int, int]:
    short, cap = config.root_short_cells, config.root_long_max_cells
    if aspect_w_over_h >= 1.0:
        return short, int(min(cap, max(short, round(short * aspect_w_over_h))))
    return int(min(cap, max(short, round(short / aspect_w_over_h)))), short


def _initial_parts(root: np.ndarray, config: TrainingConfig) -> tuple[PartFilter, ...]:
    """Greedy placement of part filters where the 2x-upsampled root has most positive weight."""
    rows, cols = 2 * root.shape[0], 2 * root.shape[1]
    upsampled = cv2.resize(root.astype(np.float32), (cols, rows), interpolation=cv2.INTER_LINEAR)
    energy = np.square(np.clip(upsampled, 0, None)).sum(axis=2)
    ph, pw = PART_SHAPE
    parts = []
    for _ in range(config.n_parts):
        windows = np.lib.stride_tricks.sliding_window_view(energy, (ph, pw)).sum(axis=(2, 3))
        r, c = np.unravel_index(int(np.argmax(windows)), windows.shape)
        parts.append(
            PartFilter(
                weights=upsampled[r : r + ph, c : c + pw].copy(),
                anchor_rc=(int(r), int(c)),
                quad_yx=(config.initial_quad, config.initial_quad),
                lin_yx=(0.0, 0.0),
            )
        )
        energy[r : r + ph, c : c + pw] = 0.0
    return tuple(parts)


class _Features:
    """Padded root- and part-level features of one image (``detector.padded_level``).

    Nothing is kept between uses: a few hundred images' pyramids would take gigabytes.
    """

    def __init__(self, rgb: np.ndarray, levels: list[int], config: TrainingConfig):
        self.pyramid: FeaturePyramid = build_pyramid(
            rgb,
            sorted({lvl for level in levels for lvl in (level, level - config.phases)}),
            base_cell_px=config.base_cell_px,
            phases=config.phases,
        )
        self._cache: dict[int, tuple[np.ndarray, np.ndarray] | None] = {}

    def padded(self, level: int) -> tuple[np.ndarray, np.ndarray] | None:
        if level not in self._cache:
            self._cache[level] = padded_level(self.pyramid, level, PAD_CELLS, PART_RADIUS)
        return self._cache[level]

    def padded_at(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        """``padded(level)`` of a level known to have features (something was placed or found there)."""
        padded = self.padded(level)
        if padded is None:
            raise ValueError(f"no features at pyramid level {level}")
        return padded


def _view_vector(
    view: ViewModel, feats: tuple[np.ndarray, np.ndarray], row: int, col: int, parts_rc: np.ndarray | None
) -> np.ndarray:
    """Feature vector of a window: root cells, part cells, deformation features, BIAS_FEATURE.

    ``parts_rc`` (n_parts, 2) part placements in part coordinates (None: at the anchors).
    """
    root_p, part_p = feats
    rh, rw = view.root_shape
    pieces = [root_p[row : row + rh, col : col + rw].ravel()]
    ph, pw = PART_SHAPE
    deformation = []
    anchors = anchors_for(view, np.array([row]), np.array([col]))[0]
    for k in range(len(view.parts)):
        pr, pc = anchors[k] if parts_rc is None else parts_rc[k]
        pieces.append(
            part_p[pr + PART_RADIUS : pr + PART_RADIUS + ph, pc + PART_RADIUS : pc + PART_RADIUS + pw].ravel()
        )
        dy, dx = pr - anchors[k][0], pc - anchors[k][1]
        deformation += [-dy * dy, -dx * dx, -dy, -dx]
    return np.concatenate(pieces + [np.asarray(deformation, dtype=np.float32), [BIAS_FEATURE]]).astype(np.float32)


def _best_placement(
    features: _Features,
    box: Box,
    views: list[ViewModel],
    levels: list[int],
    config: TrainingConfig,
    min_iou: float | None = None,
    avoid: Box | None = None,
) -> tuple | None:
    """Best-scoring (score, view, level, row, col, parts) among root windows overlapping ``box``
    by IoU >= ``min_iou`` (default ``config.min_positive_iou``) and, if ``avoid`` is given,
    overlapping ``avoid`` by IoU <= ``config.negative_max_iou``; parts placed by the bounded transform."""
    min_iou = config.min_positive_iou if min_iou is None else min_iou
    best = None
    for level in levels:
        padded = features.padded(level)
        if padded is None:
            continue
        cell = level_cell_px(level, config.base_cell_px, config.phases)
        for v, view in enumerate(views):
            response = correlate(padded[0], view.root[None])[0]
            if response.size == 0:
                continue
            rows_n, cols_n = response.shape
            allowed = _iou_grid(box, rows_n, cols_n, view.root_shape, cell, PAD_CELLS) >= min_iou
            if avoid is not None:
                allowed &= _iou_grid(avoid, rows_n, cols_n, view.root_shape, cell, PAD_CELLS) <= config.negative_max_iou
            rows, cols = np.nonzero(allowed)
            if rows.size == 0:
                continue
            part_score, chosen = part_scores_at(padded[1], view.parts, anchors_for(view, rows, cols))
            totals = response[rows, cols] + view.bias + part_score.sum(axis=1)
            k = int(np.argmax(totals))
            if best is None or totals[k] > best[0]:
                best = (float(totals[k]), v, level, int(rows[k]), int(cols[k]), chosen[k])
    return best


def _view_length(view: ViewModel) -> int:
    rh, rw = view.root_shape
    return rh * rw * N_CHANNELS + len(view.parts) * (PART_SHAPE[0] * PART_SHAPE[1] * N_CHANNELS + 4) + 1


def _unpack(view: ViewModel, weights: np.ndarray, config: TrainingConfig) -> ViewModel:
    rh, rw = view.root_shape
    at = rh * rw * N_CHANNELS
    root = weights[:at].reshape(rh, rw, N_CHANNELS)
    parts = []
    size = PART_SHAPE[0] * PART_SHAPE[1] * N_CHANNELS
    for part in view.parts:
        filt = weights[at : at + size].reshape(PART_SHAPE[0], PART_SHAPE[1], N_CHANNELS)
        qy, qx, ly, lx = weights[at + size : at + size + 4]
        at += size + 4
        parts.append(
            PartFilter(
                filt.astype(np.float32),
                part.anchor_rc,
                (max(float(qy), config.min_quad), max(float(qx), config.min_quad)),
                (float(ly), float(lx)),
            )
        )
    return ViewModel(
        root=root.astype(np.float32), parts=tuple(parts), bias=float(weights[at]), box_regression=view.box_regression
    )


def _fit_svm(
    positives: list[np.ndarray], negatives: list[np.ndarray], config: TrainingConfig, rng: np.random.Generator
) -> tuple[np.ndarray, float]:
    """LinearSVC on the vectors; returns weights with the intercept folded into the bias features."""
    x = np.vstack(positives + negatives)
    y = np.concatenate([np.ones(len(positives)), -np.ones(len(negatives))])
    svm = LinearSVC(
        C=config.svm_c,
        class_weight="balanced",
        max_iter=5000,
        dual="auto",
        # sklearn has no types; pyright infers int from the default of 1, the parameter is a float
        intercept_scaling=BIAS_FEATURE,  # pyright: ignore[reportArgumentType]
        random_state=int(rng.integers(2**31 - 1)),
    )
    svm.fit(x, y)
    # sklearn has no types; pyright infers a float from the 0.0 that fit_intercept=False leaves
    return svm.coef_[0], float(svm.intercept_[0])  # pyright: ignore[reportIndexIssue]


def mirrored(image: LabelledImage) -> LabelledImage:
    """The left-right mirror image with its boxes (DPM trains on mirrored positives too)."""
    width = image.rgb.shape[1]
    boxes = {s: (width - b[2], b[1], width - b[0], b[3]) for s, b in image.boxes.items()}
    return LabelledImage(np.ascontiguousarray(image.rgb[:, ::-1]), boxes, image.difficult)


def train_class(
    symbol: str,
    images: Sequence[LabelledImage],
    validation: Sequence[LabelledImage],
    height_m: float,
    rng: np.random.Generator,
    config: TrainingConfig = TrainingConfig(),
    progress: Callable[[str], None] = lambda message: None,
) -> ClassModel:
    """Train the mixture model of ``symbol`` from ``images`` and calibrate it on ``validation``.

    With ``config.mirror`` the training images are used together with their mirror images.
    """
    if config.mirror:
        images = list(images) + [mirrored(image) for image in images]
    positives = [
        (i, image.boxes[symbol])
        for i, image in enumerate(images)
        if symbol in image.boxes and symbol not in image.difficult
    ]
    if len(positives) < 10:
        raise ValueError(f"train_class({symbol!r}): only {len(positives)} positive boxes; need at least 10")
    aspects = np.array([(b[2] - b[0]) / max(b[3] - b[1], 1.0) for _, b in positives])
    n_views = config.n_views if len(positives) >= 20 * config.n_views else 1
    edges = np.quantile(aspects, np.linspace(0, 1, n_views + 1)[1:-1])
    assignment = np.searchsorted(edges, aspects)
    root_shapes = [_root_shape(float(np.median(aspects[assignment == v])), config) for v in range(n_views)]
    levels_of = [_level_for(box, root_shapes[v], config) for (_, box), v in zip(positives, assignment)]
    root_levels = (min(levels_of), max(levels_of))
    all_levels = list(range(root_levels[0], root_levels[1] + 1))
    width = int(images[0].rgb.shape[1])
    progress(f"{symbol}: {len(positives)} positives, views {root_shapes}, root levels {root_levels}")

    def feats_of(index: int, levels: list[int] = all_levels) -> _Features:
        return _Features(images[index].rgb, levels, config)

    # Root-only initialization, one view at a time.
    views: list[ViewModel] = []
    for v, shape in enumerate(root_shapes):
        blank = ViewModel(np.zeros(shape + (N_CHANNELS,), np.float32), (), 0.0, np.zeros((1, 4), np.float32))
        pos, neg = [], []
        for (index, box), assigned, level in zip(positives, assignment, levels_of):
            if assigned != v:
                continue
            padded = feats_of(index, [level]).padded(level)
            if padded is None:
                continue
            grid = _iou_grid(
                box,
                padded[0].shape[0] - shape[0] + 1,
                padded[0].shape[1] - shape[1] + 1,
                shape,
                level_cell_px(level, config.base_cell_px, config.phases),
                PAD_CELLS,
            )
            row, col = np.unravel_index(int(np.argmax(grid)), grid.shape)
            pos.append(_view_vector(blank, padded, int(row), int(col), None))
        for index, image in enumerate(images):
            features = feats_of(index)
            for _ in range(config.random_negatives_per_image):
                level = int(rng.integers(root_levels[0], root_levels[1] + 1))
                padded = features.padded(level)
                if padded is None:
                    continue
                rows, cols = padded[0].shape[0] - shape[0] + 1, padded[0].shape[1] - shape[1] + 1
                if rows <= 0 or cols <= 0:
                    continue
                row, col = int(rng.integers(rows)), int(rng.integers(cols))
                cell = level_cell_px(level, config.base_cell_px, config.phases)
                if (
                    symbol in image.boxes
                    and iou(root_box_px(row, col, shape, cell, PAD_CELLS), image.boxes[symbol])
                    > config.negative_max_iou
                ):
                    continue
                neg.append(_view_vector(blank, padded, row, col, None))
        weights, intercept = _fit_svm(pos, neg, config, rng)
        root = weights[:-1].reshape(shape + (N_CHANNELS,)).astype(np.float32)
        views.append(
            ViewModel(
                root,
                _initial_parts(root, config),
                float(BIAS_FEATURE * weights[-1] + intercept),
                np.zeros((1 + 2 * config.n_parts, 4), np.float32),
            )
        )
        progress(f"{symbol}: view {v} root filter {shape} from {len(pos)} positives, {len(neg)} negatives")

    lengths = [_view_length(view) for view in views]
    offsets = np.concatenate([[0], np.cumsum(lengths)])

    def block(v: int, vector: np.ndarray) -> np.ndarray:
        out = np.zeros(offsets[-1], dtype=np.float32)
        out[offsets[v] : offsets[v + 1]] = vector
        return out

    hard_negatives: list[np.ndarray] = []
    placements: list[tuple[int, int, int, int, int, np.ndarray]] = []
    others = [
        (i, box)
        for i, image in enumerate(images)
        for other, box in image.boxes.items()
        if other != symbol and other not in image.difficult
    ]
    for round_index in range(config.latent_rounds):
        pos_vectors = []
        placements = []
        n_others = min(len(others), config.other_object_negatives_per_positive * len(positives))
        chosen_others = [others[int(k)] for k in rng.permutation(len(others))[:n_others]]
        work: dict[int, list[tuple[Box, bool]]] = {}
        for index, box in positives:
            work.setdefault(index, []).append((box, True))
        for index, box in chosen_others:
            work.setdefault(index, []).append((box, False))
        n_other_negatives = 0
        for index in sorted(work):
            guesses = [_level_for(box, root_shapes[0], config) for box, _ in work[index]]
            levels = sorted(
                {lvl for g in guesses for lvl in range(max(root_levels[0], g - 1), min(root_levels[1], g + 1) + 1)}
            )
            if not levels:
                # Only boxes of other objects far larger or smaller than any of the class's
                # roots: no window of the model fits them (mug seeds 5 and 6 stopped here).
                continue
            features = feats_of(index, levels)
            for (box, is_positive), guess in zip(work[index], guesses):
                near = [lvl for lvl in levels if abs(lvl - guess) <= 1]
                if is_positive:
                    best = _best_placement(features, box, views, near, config)
                else:
                    best = _best_placement(
                        features, box, views, near, config, config.other_object_min_iou, images[index].boxes.get(symbol)
                    )
                if best is None:
                    continue
                _, v, level, r, c, chosen = best
                vector = block(v, _view_vector(views[v], features.padded_at(level), r, c, chosen))
                if is_positive:
                    pos_vectors.append(vector)
                    placements.append((index, v, level, r, c, regression_input(views[v], r, c, chosen)))
                else:
                    hard_negatives.append(vector)
                    n_other_negatives += 1
        mined = 0
        current = ClassModel(symbol, tuple(views), -np.inf, 0.0, root_levels, width, config.base_cell_px, config.phases)
        searched = rng.permutation(len(images))[: max(1, round(config.mining_fraction * len(images)))]
        for index in sorted(int(i) for i in searched):
            image = images[index]
            features = feats_of(index)
            found = detect_in_pyramid(features.pyramid, [current], per_level=config.hard_negatives_per_image).proposals[
                symbol
            ]
            taken = 0
            for det in found:
                if taken >= config.hard_negatives_per_image or det.score < -1.0:
                    break
                near = [image.boxes[s] for s in (symbol,) if s in image.boxes]
                if any(iou(det.box_px, b) > config.negative_max_iou for b in near):
                    continue
                if any(
                    iou(
                        root_box_px(
                            *det.root_rc,
                            views[det.view].root_shape,
                            level_cell_px(det.level, config.base_cell_px, config.phases),
                            PAD_CELLS,
                        ),
                        b,
                    )
                    > config.negative_max_iou
                    for b in near
                ):
                    continue
                padded = features.padded_at(det.level)
                hard_negatives.append(
                    block(det.view, _view_vector(views[det.view], padded, *det.root_rc, np.array(det.parts_rc)))
                )
                taken += 1
            mined += taken
        if len(hard_negatives) > config.hard_negative_cap:
            keep = rng.choice(len(hard_negatives), config.hard_negative_cap, replace=False)
            hard_negatives = [hard_negatives[k] for k in sorted(keep)]
        weights, intercept = _fit_svm(pos_vectors, hard_negatives, config, rng)
        views = [
            _unpack(
                view,
                np.concatenate(
                    [weights[offsets[v] : offsets[v + 1] - 1], [BIAS_FEATURE * weights[offsets[v + 1] - 1] + intercept]]
                ),
                config,
            )
            for v, view in enumerate(views)
        ]
        progress(
            f"{symbol}: latent round {round_index + 1}: {len(pos_vectors)} positives, {mined} new hard "
            f"negatives, {n_other_negatives} windows on other objects"
        )

    views = _fit_box_regression(views, images, symbol, placements, config)
    views = drop_dead_views(
        views, [sum(1 for p in placements if p[1] == v) for v in range(len(views))], config.min_view_positives
    )
    model = ClassModel(
        symbol=symbol,
        views=tuple(views),
        threshold=0.0,
        height_m=float(height_m),
        root_levels=root_levels,
        train_width_px=width,
        base_cell_px=config.base_cell_px,
        phases=config.phases,
        info={"positives": len(positives), "training_images": len(images)},
    )
    threshold, stats = calibrate_threshold(model, validation)
    progress(f"{symbol}: threshold {threshold:.3f} ({stats})")
    return ClassModel(**{**model.__dict__, "threshold": threshold, "info": {**model.info, **stats}})


def drop_dead_views(views: list[ViewModel], positives_per_view: list[int], minimum: int) -> list[ViewModel]:
    """The views that won at least ``minimum`` positives (the best one is always kept)."""
    keep = [view for view, count in zip(views, positives_per_view) if count >= minimum]
    return keep or [views[int(np.argmax(positives_per_view))]]


def _fit_box_regression(
    views: list[ViewModel], images: Sequence[LabelledImage], symbol: str, placements: list, config: TrainingConfig
) -> list[ViewModel]:
    """Ridge regression of box edges on part placements per view (DPM's bounding-box prediction)."""
    out = []
    for v, view in enumerate(views):
        inputs, targets = [], []
        for index, pv, level, r, c, offsets in placements:
            if pv != v:
                continue
            cell = level_cell_px(level, config.base_cell_px, config.phases)
            root = root_box_px(r, c, view.root_shape, cell, PAD_CELLS)
            size = np.array([root[2] - root[0], root[3] - root[1]] * 2)
            inputs.append(offsets)
            targets.append((np.asarray(images[index].boxes[symbol]) - root) / size)
        regression = np.zeros((1 + 2 * len(view.parts), 4), np.float32)
        if len(inputs) >= 2 * regression.shape[0]:
            ridge = Ridge(alpha=1e-2, fit_intercept=False).fit(np.array(inputs), np.array(targets))
            regression = ridge.coef_.T.astype(np.float32)
        out.append(ViewModel(view.root, view.parts, view.bias, regression))
    return out


def calibrate_threshold(model: ClassModel, validation: Sequence[LabelledImage]) -> tuple[float, dict]:
    """Threshold maximizing TPR - FPR of top-1 detections on held-out images.

    A top-1 detection is a true positive when the class is in the image and the box overlaps
    it by IoU >= 0.5; any other top-1 detection is a false one.
    """
    true_scores, false_scores = [], []
    for image in validation:
        if model.symbol in image.difficult:
            continue
        found = detect(image.rgb, [model]).proposals[model.symbol]
        if found:
            top_is_true = model.symbol in image.boxes and iou(found[0].box_px, image.boxes[model.symbol]) >= 0.5
            (true_scores if top_is_true else false_scores).append(found[0].score)
    return threshold_from_scores(true_scores, false_scores)


def threshold_from_scores(true_scores: Sequence[float], false_scores: Sequence[float]) -> tuple[float, dict]:
    """The threshold maximizing TPR - FPR of top-1 scores (true and false detections), moved
    to the middle of the gap below it; with its validation statistics."""
    if not true_scores:
        return 0.0, {"calibration": "no true detections on the validation set; threshold 0"}
    candidates = np.unique(np.concatenate([true_scores, false_scores]))
    trues, falses = np.array(true_scores), np.array(false_scores)
    best_threshold, best_j = float(candidates[0]), -1.0
    for t in candidates:
        j = np.mean(trues >= t) - (np.mean(falses >= t) if falses.size else 0.0)
        if j > best_j + 1e-12:
            best_threshold, best_j = float(t), float(j)
    if falses.size:
        above = falses[falses < best_threshold]
        below_true = trues[trues >= best_threshold]
        if above.size and below_true.size:
            best_threshold = float(0.5 * (above.max() + below_true.min()))
    return best_threshold, {
        "validation_true": int(trues.size),
        "validation_false": int(falses.size),
        "validation_tpr": float(np.mean(trues >= best_threshold)),
        "validation_fpr": float(np.mean(falses >= best_threshold)) if falses.size else 0.0,
    }
