"""The colour stage: bins, region features against a brute-force mean, fitting, rescoring, files."""

import numpy as np
import pytest

from agents.gesturer.perception.colour import (
    N_COLOUR_BINS,
    SAT_BINS,
    WEIGHT_LEVELS,
    colour_bins,
    pixel_table_from,
    proposal_features,
    weight_integral,
)
from agents.gesturer.perception.detector import detect
from agents.gesturer.perception.model import MODEL_FORMAT_VERSION, ModelVersionError, load_model, save_model
from lab.gesturer_training.colour_training import fit_colour_stages
from lab.gesturer_training.training import iou

from .test_model_file import _rewrite_meta
from .tile_images import make_images


def test_bins_of_known_colours():
    rgb = np.array([[[255, 0, 0], [0, 0, 255], [128, 128, 128], [10, 10, 10]]], dtype=np.uint8)
    bins = colour_bins(rgb)[0]
    assert bins[0] == SAT_BINS - 1  # hue 0, full saturation
    assert bins[1] == (120 * 12 // 180) * SAT_BINS + SAT_BINS - 1  # OpenCV hue of blue: 120
    assert bins[2] % SAT_BINS == 0  # grey: lowest saturation bin
    assert bins[3] == N_COLOUR_BINS - 1  # dark


def test_region_features_equal_brute_force_means():
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, size=(60, 80, 3), dtype=np.uint8)
    table = rng.random(N_COLOUR_BINS).astype(np.float32)
    bins = colour_bins(rgb)
    weights = (np.round(table * WEIGHT_LEVELS)[bins] / WEIGHT_LEVELS).astype(np.float64)
    boxes = np.array([[10.0, 12.0, 40.0, 50.0], [0.0, 0.0, 20.0, 20.0], [70.0, 40.0, 80.0, 60.0]])
    features = proposal_features(weight_integral(bins, table), boxes, np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(features[:, 0], [1.0, 2.0, 3.0])
    # box 0 (10, 12, 40, 50): inner part shrinks by 0.2 of 30 x 38 px -> (16, 19.6, 34, 42.4)
    np.testing.assert_allclose(features[0, 1], weights[12:50, 10:40].mean())
    np.testing.assert_allclose(features[0, 2], weights[19:43, 16:34].mean())
    grown = weights[0:62, 1:49]  # grown by 0.3: (1, 0.6, 49, 61.4) -> rows 0..62, cols 1..49
    ring_mean = (grown.sum() - weights[12:50, 10:40].sum()) / (grown.size - 30 * 38)
    np.testing.assert_allclose(features[0, 3], ring_mean)


def test_pixel_table_prefers_the_object_colour():
    table = pixel_table_from(
        np.array([90.0, 10.0] + [0.0] * (N_COLOUR_BINS - 2)), np.array([10.0, 90.0] + [0.0] * (N_COLOUR_BINS - 2))
    )
    assert table[0] > 0.8 and table[1] < 0.2 and table.shape == (N_COLOUR_BINS,)


@pytest.fixture(scope="module")
def coloured_tile(tile_model):
    rng = np.random.default_rng(5)
    fitted = fit_colour_stages({"tile": tile_model}, make_images(60, rng), make_images(30, rng))
    return fitted["tile"]


def test_fitted_stage_rescores_and_finds_the_tile(coloured_tile):
    assert coloured_tile.colour is not None and coloured_tile.info["hog_threshold"] is not None
    weights = coloured_tile.colour.weights
    assert weights[1] > 0  # object colour in the box raises the score
    hits = 0
    for image in make_images(20, np.random.default_rng(11), p_target=1.0):
        result = detect(image.rgb, [coloured_tile])
        found = result.proposals["tile"]
        assert [p.score for p in found] == sorted((p.score for p in found), reverse=True)
        if "tile" in result.best and iou(result.best["tile"].box_px, image.boxes["tile"]) >= 0.5:
            hits += 1
    assert hits >= 18


def test_colour_stage_round_trip_and_hog_only_reading(coloured_tile, tmp_path):
    path = save_model(coloured_tile, tmp_path / "tile.npz")
    loaded = load_model(path)
    np.testing.assert_array_equal(loaded.colour.weights, coloured_tile.colour.weights)
    assert loaded.threshold == pytest.approx(coloured_tile.threshold)
    hog = load_model(path, hog_only=True)
    assert hog.colour is None and hog.threshold == pytest.approx(coloured_tile.info["hog_threshold"])
    _rewrite_meta(path, format_version=1, colour=None)
    assert load_model(path).colour is None  # version 1: the same file without a colour stage
    _rewrite_meta(path, format_version=MODEL_FORMAT_VERSION + 1)
    with pytest.raises(ModelVersionError, match=f"version {MODEL_FORMAT_VERSION + 1}"):
        load_model(path, hog_only=True)
