"""The whole detector on synthetic images: training, detection, cascade == dense scorer."""

import numpy as np

from agents.gesturer.perception.detector import (
    PAD_CELLS,
    detect,
    root_box_px,
    score_level,
)
from agents.gesturer.perception.features import build_pyramid
from lab.gesturer_training.training import iou

from .tile_images import background, draw_distractor, draw_target


def test_trained_tile_is_found_at_the_right_place(tile_model):
    rng = np.random.default_rng(7)
    hits = 0
    for k in range(10):
        image = background(rng)
        draw_distractor(image, rng)
        size = 18 + 2 * k
        x, y = int(rng.integers(5, 160 - size - 5)), int(rng.integers(5, 120 - size - 5))
        truth = draw_target(image, x, y, size)
        found = detect(image, [tile_model]).best.get("tile")
        if found is None:
            continue
        centre_error = np.hypot(
            (found.box_px[0] + found.box_px[2] - truth[0] - truth[2]) / 2,
            (found.box_px[1] + found.box_px[3] - truth[1] - truth[3]) / 2,
        )
        hits += centre_error < 0.35 * size and iou(found.box_px, truth) >= 0.3
    assert hits >= 8


def test_image_without_the_object_has_no_detection(tile_model):
    rng = np.random.default_rng(8)
    for _ in range(5):
        image = background(rng)
        assert detect(image, [tile_model]).best == {}


def test_cascade_scores_equal_the_dense_reference_scorer(tile_model):
    rng = np.random.default_rng(9)
    image = background(rng)
    draw_target(image, 40, 30, 24)
    result = detect(image, [tile_model], per_level=5)
    levels = sorted({d.level for d in result.proposals["tile"]})
    pyramid = build_pyramid(image, [lvl for level in levels for lvl in (level, level - 2)])
    checked = 0
    for proposal in result.proposals["tile"]:
        dense = score_level(pyramid, proposal.level, [tile_model.views[proposal.view]])[0]
        row, col = proposal.root_rc
        assert abs(dense.scores[row, col] - proposal.score) < 1e-3
        checked += 1
    assert checked > 0


def test_best_is_the_top_proposal_and_boxes_are_in_pixels(tile_model):
    rng = np.random.default_rng(10)
    image = background(rng)
    truth = draw_target(image, 60, 40, 30)
    result = detect(image, [tile_model])
    top = result.proposals["tile"][0]
    assert result.best["tile"] == top
    assert all(p.score <= top.score for p in result.proposals["tile"])
    assert iou(top.box_px, truth) >= 0.5
    root = root_box_px(*top.root_rc, tile_model.views[0].root_shape, 2.0 * 2 ** (top.level / 2), PAD_CELLS)
    assert iou(root, truth) > 0.3
