"""Dense scoring of every class and view over one shared feature pyramid (eqs 1-2).

The score of view model m with its root at padded cell (Y, X) of level L is

    S(X, Y) = R_root(Y, X) + bias + sum_i D_i(2Y + ay_i, 2X + ax_i),

where R are filter responses (dot products of filters with HOG cells), D_i is the
generalized distance transform (``gdt.gdt_2d``) of part i's response on level L - phases
(cells of half the size), and (ay_i, ax_i) the part's anchor. Every level's features are
computed once per image and shared by all classes; all root filters of one shape and all
part filters of a level are correlated in one matrix product.

Per class, the best few positions of each view and level become proposals, boxes are refined
by the view's regressor, OpenCV's NMS removes duplicates; a class with a colour stage
(``colour.py``, an addition to the paper) has its ``COLOUR_TOP_K`` best proposals rescored from
their pixels. The highest-scoring proposal is the class's detection if it clears the class's
calibrated threshold. A class with a shape stage (``shape_stage.py``, also an addition) gives
each proposal above threshold a shape score, which ranks them against look-alikes
(``locate.shape_choice``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from agents.gesturer.perception.colour import COLOUR_TOP_K, colour_bins, proposal_features, weight_integral
from agents.gesturer.perception.features import FeaturePyramid, build_pyramid
from agents.gesturer.perception.gdt import bounded_gdt_2d, gdt_2d
from agents.gesturer.perception.model import PART_RADIUS, PART_SHAPE, ClassModel, ViewModel
from agents.gesturer.perception.shape_stage import shape_features

PAD_CELLS = 2
"""Zero cells around each root level so objects cut by the image border are still found."""


@dataclass(frozen=True)
class Detection:
    """One proposal. ``box_px`` is (x0, y0, x1, y1) in image pixels; ``score`` is the DPM score.

    ``root_rc`` is the root's padded cell at ``level``; ``parts_rc`` the parts' top-left cells
    in padded part-level coordinates (what training needs to rebuild the feature vector).
    ``dpm_score`` is the HOG (DPM) score; ``score`` equals it unless the class has a colour
    stage, whose log-odds it is then.
    """

    symbol: str
    score: float
    box_px: tuple[float, float, float, float]
    view: int
    level: int
    above_threshold: bool
    root_rc: tuple[int, int] = (0, 0)
    parts_rc: tuple[tuple[int, int], ...] = ()
    dpm_score: float = 0.0
    shape_score: float | None = None
    """What ranks the class's proposals by shape (``shape_stage``: the DPM score plus the
    stage's weighted log-odds against look-alikes), set on those above threshold of a class
    with a shape stage; None otherwise, and the DPM score ranks them (``ranking_shape``)."""
    shape_log_odds: float | None = None
    """The shape stage's log-odds that the proposal is the class's object, not a look-alike
    (set with ``shape_score``)."""

    @property
    def ranking_shape(self) -> float:
        """The shape score when the class has a shape stage, else the DPM score."""
        return self.dpm_score if self.shape_score is None else self.shape_score


@dataclass(frozen=True)
class DetectionResult:
    """``best``: per class, the top proposal if above its threshold. ``proposals``: every
    class's proposals after NMS, best first, above threshold or not (for evaluation); for a
    class with a colour stage only the rescored ones, by their new score."""

    best: dict[str, Detection]
    proposals: dict[str, list[Detection]]


@dataclass(frozen=True)
class ViewScores:
    """Dense scores of one view at one root level: ``scores`` (ny, nx) over padded root cells;
    ``part_rows``/``part_cols`` (n_parts, ny, nx): the chosen part top-left cells (padded
    part-level coordinates)."""

    scores: np.ndarray
    part_rows: np.ndarray
    part_cols: np.ndarray


def correlate(features: np.ndarray, filters: np.ndarray) -> np.ndarray:
    """Valid cross-correlation of (H, W, C) features with (n, h, w, C) filters -> (n, H-h+1, W-w+1).

    One ``cv2.filter2D`` per filter and channel, summed over channels: on these small maps
    it is several times faster than an im2col matrix product in numpy.
    """
    n, h, w, channels = filters.shape
    rows, cols = features.shape[0] - h + 1, features.shape[1] - w + 1
    if rows <= 0 or cols <= 0:
        return np.zeros((n, max(rows, 0), max(cols, 0)), dtype=np.float32)
    planes = [np.ascontiguousarray(features[:, :, c], dtype=np.float32) for c in range(channels)]
    out = np.empty((n, rows, cols), dtype=np.float32)
    for k in range(n):
        total = None
        for c in range(channels):
            kernel = np.ascontiguousarray(filters[k, :, :, c], dtype=np.float32)
            response = cv2.filter2D(planes[c], cv2.CV_32F, kernel, anchor=(0, 0), borderType=cv2.BORDER_CONSTANT)
            total = response if total is None else cv2.add(total, response)
        assert total is not None, "a filter has at least one channel"
        out[k] = total[:rows, :cols]
    return out


def padded_level(
    pyramid: FeaturePyramid, level: int, pad: int = PAD_CELLS, radius: int = PART_RADIUS
) -> tuple[np.ndarray, np.ndarray] | None:
    """Root features of ``level`` padded by ``pad`` cells, and the part level laid out so that
    padded root cell X maps to part cell 2X, with ``radius`` extra cells all round (part
    coordinate j is array index j + radius). None if either level is missing."""
    root_level = pyramid.levels.get(level)
    part_level = pyramid.levels.get(level - pyramid.phases)
    if root_level is None or part_level is None:
        return None
    root = np.pad(root_level.features, ((pad, pad), (pad, pad), (0, 0)))
    height, width = 2 * root.shape[0], 2 * root.shape[1]
    part = np.zeros((height + 2 * radius, width + 2 * radius, root.shape[2]), dtype=np.float32)
    source = part_level.features
    rows, cols = min(source.shape[0], height - 2 * pad), min(source.shape[1], width - 2 * pad)
    at = 2 * pad + radius
    part[at : at + rows, at : at + cols] = source[:rows, :cols]
    return root, part


def _displacement_costs(parts, radius: int) -> np.ndarray:
    """(n_parts, 2r+1, 2r+1) deformation cost of every displacement in the window."""
    d = np.arange(-radius, radius + 1, dtype=np.float64)
    quad = np.array([p.quad_yx for p in parts])
    lin = np.array([p.lin_yx for p in parts])
    cost_y = quad[:, 0, None] * d**2 + lin[:, 0, None] * d
    cost_x = quad[:, 1, None] * d**2 + lin[:, 1, None] * d
    return cost_y[:, :, None] + cost_x[:, None, :]


def part_scores_at(
    part_features: np.ndarray, parts, anchors_rc: np.ndarray, radius: int = PART_RADIUS
) -> tuple[np.ndarray, np.ndarray]:
    """Best placement of each part around each anchor (the cascade's on-demand part scoring).

    ``part_features`` is the part array of ``padded_level`` (part coordinate j at index
    j + radius); ``anchors_rc`` (n, n_parts, 2) part-coordinate anchors. Returns scores (n, n_parts) =
    max over |d| <= radius of response(anchor + d) - cost(d), and the chosen cells
    (n, n_parts, 2). Exact within the window: the same bounded transform ``score_level`` uses.
    """
    n, n_parts = anchors_rc.shape[:2]
    ph, pw = PART_SHAPE
    side = 2 * radius + 1
    if n == 0:
        return np.zeros((0, n_parts)), np.zeros((0, n_parts, 2), dtype=np.int64)
    regions = sliding_window_view(part_features, (ph + 2 * radius, pw + 2 * radius), axis=(0, 1))
    picked = regions[anchors_rc[..., 0].ravel(), anchors_rc[..., 1].ravel()]  # (n*P, C, h, w)
    windows = sliding_window_view(picked, (ph, pw), axis=(2, 3))  # (n*P, C, side, side, ph, pw)
    windows = windows.transpose(0, 2, 3, 1, 4, 5).reshape(n * n_parts, side * side, -1)
    filters = np.stack([p.weights.transpose(2, 0, 1).reshape(-1) for p in parts])  # (P, C*ph*pw)
    filters = np.broadcast_to(filters[None], (n, n_parts, filters.shape[1])).reshape(n * n_parts, -1, 1)
    response = np.matmul(windows, filters).reshape(n, n_parts, side * side)
    total = response - _displacement_costs(parts, radius).reshape(1, n_parts, side * side)
    best = np.argmax(total, axis=2)
    score = np.take_along_axis(total, best[..., None], axis=2)[..., 0]
    chosen = anchors_rc + np.stack([best // side - radius, best % side - radius], axis=2)
    return score, chosen


def correlate_planes(planes: list[np.ndarray], root: np.ndarray) -> np.ndarray:
    """``correlate`` of one (h, w, C) filter with features given as C contiguous planes."""
    h, w, channels = root.shape
    rows, cols = planes[0].shape[0] - h + 1, planes[0].shape[1] - w + 1
    if rows <= 0 or cols <= 0:
        return np.zeros((0, 0), dtype=np.float32)
    total = None
    for c in range(channels):
        response = cv2.filter2D(
            planes[c], cv2.CV_32F, np.ascontiguousarray(root[:, :, c]), anchor=(0, 0), borderType=cv2.BORDER_CONSTANT
        )
        total = response if total is None else cv2.add(total, response)
    assert total is not None, "a filter has at least one channel"
    return total[:rows, :cols]


def part_scores_multi(
    part_features: np.ndarray, pending: list, anchors: list[np.ndarray]
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """``part_scores_at`` for several views at once (one batched product for the level)."""
    radius = PART_RADIUS
    ph, pw = PART_SHAPE
    side = 2 * radius + 1
    views = [model.views[v] for model, v, *_ in pending]
    counts = [a.shape[0] * a.shape[1] for a in anchors]
    flat_anchors = np.concatenate([a.reshape(-1, 2) for a in anchors])
    filters = np.concatenate(
        [
            np.broadcast_to(
                np.stack([p.weights.transpose(2, 0, 1).reshape(-1) for p in view.parts])[None],
                (a.shape[0], len(view.parts), ph * pw * part_features.shape[2]),
            ).reshape(-1, ph * pw * part_features.shape[2])
            for view, a in zip(views, anchors)
        ]
    )
    costs = np.concatenate(
        [
            np.broadcast_to(
                _displacement_costs(view.parts, radius)[None], (a.shape[0], len(view.parts), side, side)
            ).reshape(-1, side * side)
            for view, a in zip(views, anchors)
        ]
    )
    regions = sliding_window_view(part_features, (ph + 2 * radius, pw + 2 * radius), axis=(0, 1))
    picked = regions[flat_anchors[:, 0], flat_anchors[:, 1]]  # (N, C, ph + 2r, pw + 2r)
    weights = filters.reshape(len(flat_anchors), -1, ph, pw)  # (N, C, ph, pw)
    response = np.zeros((len(flat_anchors), side, side), dtype=np.float32)
    for i in range(ph):
        for j in range(pw):
            response += np.einsum("ncpq,nc->npq", picked[:, :, i : i + side, j : j + side], weights[:, :, i, j])
    total = response.reshape(len(flat_anchors), side * side) - costs
    best = np.argmax(total, axis=1)
    score = total[np.arange(len(best)), best]
    chosen = flat_anchors + np.stack([best // side - radius, best % side - radius], axis=1)
    out_score, out_chosen, at = [], [], 0
    for a, count in zip(anchors, counts):
        out_score.append(score[at : at + count].reshape(a.shape[0], a.shape[1]))
        out_chosen.append(chosen[at : at + count].reshape(a.shape[0], a.shape[1], 2))
        at += count
    return out_score, out_chosen


def anchors_for(view: ViewModel, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Part anchors (n, n_parts, 2) in part coordinates for roots at padded cells (rows, cols)."""
    anchor = np.array([p.anchor_rc for p in view.parts], dtype=np.int64).reshape(1, -1, 2)
    return np.stack([2 * rows, 2 * cols], axis=1)[:, None, :] + anchor


def score_level(
    pyramid: FeaturePyramid, level: int, views: list[ViewModel], pad: int = PAD_CELLS, radius: int | None = PART_RADIUS
) -> list[ViewScores | None]:
    """Dense scores of ``views`` with roots at ``level`` (the reference scorer; None if a
    view does not fit). Part scores come from the 2-D distance transform of the dense part
    responses: bounded to ``radius`` cells (what ``detect`` computes) or, with ``radius=None``,
    the unbounded lower-envelope transform of eq 2."""
    margin = PART_RADIUS if radius is None else radius
    padded = padded_level(pyramid, level, pad, margin)
    if padded is None:
        return [None] * len(views)
    root_features, part_features = padded
    parts = [part for view in views for part in view.parts]
    if parts:
        response = correlate(part_features, np.stack([part.weights for part in parts]))
        quad = np.array([part.quad_yx for part in parts])
        lin = np.array([part.lin_yx for part in parts])
        if radius is None:
            transformed, best_row, best_col = gdt_2d(response, quad, lin)
        else:
            transformed, best_row, best_col = bounded_gdt_2d(response, quad, lin, radius)
    out: list[ViewScores | None] = []
    first = 0
    for view in views:
        root = correlate(root_features, view.root[None])[0].astype(np.float64) + view.bias
        ny, nx = root.shape
        n_parts = len(view.parts)
        rows = np.empty((n_parts, ny, nx), dtype=np.int64)
        cols = np.empty((n_parts, ny, nx), dtype=np.int64)
        for k, part in enumerate(view.parts):
            ay, ax = part.anchor_rc[0] + margin, part.anchor_rc[1] + margin
            sl = (first + k, slice(ay, ay + 2 * ny, 2), slice(ax, ax + 2 * nx, 2))
            root += transformed[sl]
            rows[k] = best_row[sl] - margin
            cols[k] = best_col[sl] - margin
        first += n_parts
        out.append(ViewScores(root, rows, cols) if ny > 0 and nx > 0 else None)
    return out


def root_box_px(row: int, col: int, root_shape: tuple[int, int], cell_px: float, pad: int) -> np.ndarray:
    """Image box (x0, y0, x1, y1) covered by a root at padded cell (row, col)."""
    x0, y0 = (col - pad) * cell_px, (row - pad) * cell_px
    return np.array([x0, y0, x0 + root_shape[1] * cell_px, y0 + root_shape[0] * cell_px])


def regression_input(view: ViewModel, row: int, col: int, parts_rc: np.ndarray) -> np.ndarray:
    """Regressor input: [1, part-centre x offsets / root cols..., y offsets / root rows...]."""
    rh, rw = view.root_shape
    centre_x = (parts_rc[:, 1] + PART_SHAPE[1] / 2.0) / 2.0 - col
    centre_y = (parts_rc[:, 0] + PART_SHAPE[0] / 2.0) / 2.0 - row
    return np.concatenate([[1.0], centre_x / rw, centre_y / rh])


def regressed_box(view: ViewModel, root_box: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Apply the view's box regressor to a root box."""
    size = np.array([root_box[2] - root_box[0], root_box[3] - root_box[1]] * 2)
    return root_box + (offsets @ view.box_regression) * size


def search_levels(model: ClassModel, image_width_px: int) -> range:
    """Root levels to search for ``model`` in an image of this width."""
    shift = round(model.phases * math.log2(image_width_px / model.train_width_px))
    low, high = model.root_levels
    return range(max(low + shift, model.phases), high + shift + 1)


def nms(proposals: list[Detection], iou: float = 0.5) -> list[Detection]:
    """Greedy non-maximum suppression, best first.

    OpenCV's; it keeps scores above a threshold, so they are shifted to >= 1.
    """
    if not proposals:
        return []
    boxes = [[p.box_px[0], p.box_px[1], p.box_px[2] - p.box_px[0], p.box_px[3] - p.box_px[1]] for p in proposals]
    lowest = min(p.score for p in proposals)
    keep = cv2.dnn.NMSBoxes(boxes, [p.score - lowest + 1.0 for p in proposals], 0.5, iou)
    kept = [proposals[int(i)] for i in np.asarray(keep).reshape(-1)]
    return sorted(kept, key=lambda p: -p.score)


def _root_candidates(score: np.ndarray, per_level: int) -> np.ndarray:
    """Flat indices of the ``per_level`` best 3x3 local maxima of a root score map."""
    peaks = score >= cv2.dilate(score, np.ones((3, 3), np.uint8))
    flat = np.where(peaks, score, -np.inf).ravel()
    take = min(per_level, int(np.count_nonzero(peaks)))
    if take == 0:
        return np.zeros(0, dtype=np.int64)
    return np.argpartition(-flat, take - 1)[:take]


def detect(
    rgb: np.ndarray,
    models: dict[str, ClassModel] | list[ClassModel],
    per_level: int = 3,
    pad: int = PAD_CELLS,
) -> DetectionResult:
    """Detect every class in one (H, W, 3) uint8 RGB image with one shared pyramid.

    A star cascade (Felzenszwalb, Girshick and McAllester 2010) keeps it fast: root filters
    are scored densely; the ``per_level`` best root local maxima of each class and level
    (over its views) get their parts scored on demand (``part_scores_multi``).
    Each class appears at most once per scene,
    so a few candidates per view and level suffice.
    """
    model_list = list(models.values()) if isinstance(models, dict) else list(models)
    if not model_list:
        raise ValueError("detect: no models given")
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"detect: expected an (H, W, 3) uint8 RGB image, got {rgb.shape} {rgb.dtype}")
    pyramids = {(m.base_cell_px, m.phases) for m in model_list}
    if len(pyramids) != 1:
        raise ValueError(f"detect: models disagree on the pyramid (base cell, phases): {sorted(pyramids)}")
    base_cell_px, n_phases = pyramids.pop()
    pyramid = build_pyramid(rgb, needed_levels(model_list, rgb.shape[1]), base_cell_px=base_cell_px, phases=n_phases)
    return detect_in_pyramid(pyramid, model_list, per_level, pad, rgb)


def needed_levels(models: list[ClassModel], image_width_px: int) -> list[int]:
    """Every pyramid level the models' roots and parts need for an image of this width."""
    return sorted(
        {
            lvl
            for model in models
            for level in search_levels(model, image_width_px)
            for lvl in (level, level - model.phases)
        }
    )


def rescore_by_colour(
    proposals: list[Detection], model: ClassModel, bins: np.ndarray, top_k: int = COLOUR_TOP_K
) -> list[Detection]:
    """The ``top_k`` best proposals of ``model``'s class rescored by its colour stage, best first.

    ``bins`` is ``colour.colour_bins`` of the image. The new score is the colour stage's
    log-odds; ``above_threshold`` compares it with the class threshold.
    """
    kept = proposals[:top_k]
    if not kept or model.colour is None:
        return proposals
    integral = weight_integral(bins, model.colour.pixel_table)
    features = proposal_features(integral, np.array([p.box_px for p in kept]), np.array([p.dpm_score for p in kept]))
    scores = model.colour.score(features)
    order = np.argsort(-scores, kind="stable")
    return [
        Detection(
            p.symbol,
            float(scores[k]),
            p.box_px,
            p.view,
            p.level,
            bool(scores[k] >= model.threshold),
            p.root_rc,
            p.parts_rc,
            p.dpm_score,
        )
        for k in order
        for p in (kept[k],)
    ]


def rescore_by_shape(proposals: list[Detection], model: ClassModel, rgb: np.ndarray) -> list[Detection]:
    """``proposals`` with the shape score of each above-threshold one (``shape_stage``), in
    the same order; unchanged when ``model`` has no shape stage."""
    if model.shape is None:
        return proposals
    above = [i for i, p in enumerate(proposals) if p.above_threshold]
    if not above:
        return proposals
    boxes = [proposals[i].box_px for i in above]
    log_odds = model.shape.log_odds(shape_features(rgb, boxes))
    scores = np.array([proposals[i].dpm_score for i in above]) + model.shape.blend * log_odds
    out = list(proposals)
    for i, score, odds in zip(above, scores, log_odds):
        out[i] = replace(proposals[i], shape_score=float(score), shape_log_odds=float(odds))
    return out


def detect_in_pyramid(
    pyramid: FeaturePyramid,
    model_list: list[ClassModel],
    per_level: int = 3,
    pad: int = PAD_CELLS,
    rgb: np.ndarray | None = None,
) -> DetectionResult:
    """``detect`` on an already computed feature pyramid (training reuses it for its vectors).

    ``rgb``, the image of the pyramid, is needed when a model has a colour stage.
    """
    coloured = [m for m in model_list if m.colour is not None]
    if coloured and rgb is None:
        raise ValueError(f"detect_in_pyramid: {coloured[0].symbol!r} has a colour stage; pass the rgb image")
    width = pyramid.image_shape[1]
    wanted: dict[int, list[tuple[ClassModel, int]]] = {}
    for model in model_list:
        for level in search_levels(model, width):
            for v in range(len(model.views)):
                wanted.setdefault(level, []).append((model, v))
    raw: dict[str, list[Detection]] = {m.symbol: [] for m in model_list}
    for level, entries in sorted(wanted.items()):
        padded = padded_level(pyramid, level, pad, PART_RADIUS)
        if padded is None:
            continue
        root_features, part_features = padded
        cell_px = pyramid.levels[level].cell_px
        planes = [np.ascontiguousarray(root_features[:, :, c]) for c in range(root_features.shape[2])]
        per_class: dict[str, list[tuple]] = {}
        for model, v in entries:
            view = model.views[v]
            response = correlate_planes(planes, view.root)
            if response.size == 0:
                continue
            picks = _root_candidates(response, per_level)
            rows, cols = np.divmod(picks, response.shape[1])
            for row, col, score in zip(rows, cols, response.ravel()[picks] + view.bias):
                per_class.setdefault(model.symbol, []).append((float(score), model, v, int(row), int(col)))
        pending = []
        for candidates in per_class.values():
            candidates.sort(key=lambda item: -item[0])
            by_view: dict[int, list[tuple]] = {}
            for item in candidates[:per_level]:
                by_view.setdefault(item[2], []).append(item)
            for v, items in by_view.items():
                model = items[0][1]
                pending.append(
                    (
                        model,
                        v,
                        np.array([it[3] for it in items]),
                        np.array([it[4] for it in items]),
                        np.array([it[0] for it in items]),
                    )
                )
        if not pending:
            continue
        [part for model, v, *_ in pending for part in model.views[v].parts]
        anchors = [anchors_for(model.views[v], rows, cols) for model, v, rows, cols, _ in pending]
        part_score, chosen = part_scores_multi(part_features, pending, anchors)
        for (model, v, rows, cols, root_scores), score_k, chosen_k in zip(pending, part_score, chosen):
            view = model.views[v]
            totals = root_scores + score_k.sum(axis=1)
            for k in range(len(rows)):
                row, col = int(rows[k]), int(cols[k])
                box = regressed_box(
                    view,
                    root_box_px(row, col, view.root_shape, cell_px, pad),
                    regression_input(view, row, col, chosen_k[k]),
                )
                score = float(totals[k])
                raw[model.symbol].append(
                    Detection(
                        model.symbol,
                        score,
                        (float(box[0]), float(box[1]), float(box[2]), float(box[3])),
                        v,
                        level,
                        score >= model.threshold,
                        (row, col),
                        tuple((int(r), int(c)) for r, c in chosen_k[k]),
                        score,
                    )
                )
    proposals = {symbol: nms(found) for symbol, found in raw.items()}
    if coloured:
        assert rgb is not None  # checked on entry
        bins = colour_bins(rgb)
        for model in coloured:
            proposals[model.symbol] = rescore_by_colour(proposals[model.symbol], model, bins)
    shaped = [m for m in model_list if m.shape is not None]
    if shaped:
        if rgb is None:
            raise ValueError(f"detect_in_pyramid: {shaped[0].symbol!r} has a shape stage; pass the rgb image")
        for model in shaped:
            proposals[model.symbol] = rescore_by_shape(proposals[model.symbol], model, rgb)
    best = {symbol: found[0] for symbol, found in proposals.items() if found and found[0].above_threshold}
    return DetectionResult(best=best, proposals=proposals)
