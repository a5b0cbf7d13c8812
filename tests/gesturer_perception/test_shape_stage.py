"""The shape stage (agents/gesturer/perception/shape_stage.py): crops, fitting, the model file,
and that it, not the DPM score, ranks a class's proposals when the class has one."""

from __future__ import annotations

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest

from agents.gesturer.locate import shape_choice
from agents.gesturer.perception.detector import Detection, detect, rescore_by_shape
from agents.gesturer.perception.model import ModelFileError, load_model, save_model
from agents.gesturer.perception.shape_stage import (
    CROP_MARGIN,
    CROP_PX,
    N_FEATURES,
    ShapeStage,
    grey_crop,
    shape_features,
)
from lab.gesturer_training.shape_training import ShapePlan, fit_shape_stage
from tests.gesturer_perception.tile_images import background


def _object_image(rng: np.random.Generator, round_one: bool, size_px: int) -> tuple[np.ndarray, tuple]:
    """A purple square (the class) or a purple disc (its look-alike) of about ``size_px``,
    shaded from left to right, on a grey floor; and its box."""
    image = background(rng)
    x0, y0 = int(rng.integers(20, 100)), int(rng.integers(20, 60))
    mask = np.zeros(image.shape[:2], np.uint8)
    if round_one:
        cv2.circle(mask, (x0 + size_px // 2, y0 + size_px // 2), size_px // 2, 255, -1)
    else:
        cv2.rectangle(mask, (x0, y0), (x0 + size_px - 1, y0 + size_px - 1), 255, -1)
    shade = np.linspace(0.7, 1.0, image.shape[1])[None, :, None]
    colour = (np.array([140, 50, 180])[None, None, :] * shade).astype(np.uint8)
    image = np.where(mask[:, :, None] > 0, np.broadcast_to(colour, image.shape), image)
    return image, (float(x0), float(y0), float(x0 + size_px), float(y0 + size_px))


def _crops(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    crops, labels = [], []
    for k in range(count):
        image, box = _object_image(rng, round_one=bool(k % 2), size_px=int(rng.integers(18, 40)))
        jitter = rng.uniform(-2.0, 2.0, size=4)
        crops.append(grey_crop(image, tuple(np.add(box, jitter))))
        labels.append(0 if k % 2 else 1)
    return np.stack(crops), np.array(labels)


def test_a_crop_is_the_square_round_the_box_and_repeats_the_border_off_the_image():
    image = np.zeros((60, 80, 3), np.uint8)
    image[20:40, 30:50] = 255
    crop = grey_crop(image, (30.0, 20.0, 50.0, 40.0))
    assert crop.shape == (CROP_PX, CROP_PX) and crop.dtype == np.uint8
    # the box fills the crop but for a margin of CROP_MARGIN / (1 + 2 CROP_MARGIN) on each side
    margin = CROP_PX * CROP_MARGIN / (1.0 + 2.0 * CROP_MARGIN)
    inside, outside = int(np.ceil(margin)) + 1, int(margin) - 2  # bilinear: one source pixel (2.3 px) blurs
    assert crop[inside:-inside, inside:-inside].min() == 255
    assert crop[:outside].max() == 0 and crop[:, -outside:].max() == 0
    corner = grey_crop(image, (-30.0, -30.0, 10.0, 10.0))
    assert corner.shape == (CROP_PX, CROP_PX) and corner.max() == 0
    assert shape_features(image, []).shape == (0, N_FEATURES)


def test_a_fitted_stage_tells_the_class_from_a_look_alike_of_its_colour_on_other_images():
    crops, labels = _crops(120, seed=0)
    stage = fit_shape_stage(crops, labels, c=0.01, blend=0.1)
    held_out, truth = _crops(60, seed=1)
    from agents.gesturer.perception.shape_stage import crop_features

    log_odds = stage.log_odds(crop_features(held_out))
    assert np.mean((log_odds > 0) == (truth == 1)) >= 0.9


def test_fitting_needs_both_kinds_of_crop_and_the_plan_checks_its_numbers():
    crops, labels = _crops(10, seed=2)
    with pytest.raises(ValueError, match="look-alikes"):
        fit_shape_stage(crops[labels == 1], labels[labels == 1], c=0.01, blend=0.1)
    with pytest.raises(ValueError):
        ShapePlan(layouts=0)
    with pytest.raises(ValueError):
        ShapePlan(range_m=(2.0, 1.0))


def _stage(rng: np.random.Generator) -> ShapeStage:
    return ShapeStage(
        mean=rng.normal(size=N_FEATURES),
        scale=np.abs(rng.normal(size=N_FEATURES)) + 0.5,
        weights=rng.normal(size=N_FEATURES),
        intercept=0.3,
        blend=0.1,
    )


def test_the_model_file_keeps_the_stage_and_refuses_another_feature_layout(tile_model, tmp_path):
    stage = _stage(np.random.default_rng(3))
    path = save_model(replace(tile_model, shape=stage), tmp_path / "tile.npz")
    loaded = load_model(path)
    assert loaded.shape is not None and loaded.shape.blend == 0.1 and loaded.shape.intercept == 0.3
    np.testing.assert_array_equal(loaded.shape.weights, stage.weights)
    assert load_model(path, hog_only=True).shape is None
    assert load_model(save_model(tile_model, tmp_path / "plain.npz")).shape is None
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(arrays["meta"].tobytes())
    meta["shape"]["features"] = "hog32-v0"
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(tmp_path / "other.npz", **arrays)
    with pytest.raises(ModelFileError, match="hog32-v0"):
        load_model(tmp_path / "other.npz")


def _proposal(box, dpm_score, above=True) -> Detection:
    return Detection("tile", dpm_score, box, 0, 0, above, dpm_score=dpm_score)


def test_the_stage_scores_only_proposals_above_threshold_and_keeps_their_order(tile_model):
    crops, labels = _crops(80, seed=4)
    model = replace(tile_model, shape=fit_shape_stage(crops, labels, c=0.01, blend=0.1))
    rng = np.random.default_rng(5)
    image, square = _object_image(rng, round_one=False, size_px=30)
    proposals = [_proposal(square, 1.0), _proposal((0.0, 0.0, 20.0, 20.0), 0.5, above=False)]
    rescored = rescore_by_shape(proposals, model, image)
    assert [p.box_px for p in rescored] == [p.box_px for p in proposals]
    assert rescored[0].shape_score is not None and rescored[1].shape_score is None
    odds = rescored[0].shape_log_odds
    assert odds is not None and rescored[0].shape_score == pytest.approx(1.0 + 0.1 * odds)
    assert odds > 0.0  # the square is the class: not taken for a look-alike (locate.SeenObject.look_alike)
    assert rescored[1].ranking_shape == 0.5
    assert rescore_by_shape(proposals, tile_model, image) == proposals


def test_with_a_stage_the_look_alike_with_the_better_dpm_score_is_not_the_choice(tile_model):
    """Two above-threshold proposals of one image: a disc with the higher DPM score and the
    square (the class) with the lower one. The DPM score picks the disc; the stage, the square."""
    crops, labels = _crops(120, seed=6)
    model = replace(tile_model, shape=fit_shape_stage(crops, labels, c=0.01, blend=0.1))
    rng = np.random.default_rng(7)
    disc_image, disc = _object_image(rng, round_one=True, size_px=30)
    square_image, square = _object_image(rng, round_one=False, size_px=30)
    image = np.concatenate([disc_image, square_image], axis=1)
    square = (square[0] + disc_image.shape[1], square[1], square[2] + disc_image.shape[1], square[3])
    proposals = [_proposal(disc, 1.0), _proposal(square, 0.9)]
    assert shape_choice(proposals).box_px == disc
    assert shape_choice(rescore_by_shape(proposals, model, image)).box_px == square


def test_detect_applies_the_stage_of_a_class_that_has_one(tile_model):
    from tests.gesturer_perception.tile_images import make_images

    image = next(i for i in make_images(10, np.random.default_rng(8)) if "tile" in i.boxes).rgb
    plain = detect(image, {"tile": tile_model})
    shaped = detect(image, {"tile": replace(tile_model, shape=_stage(np.random.default_rng(9)))})
    above = [p for p in shaped.proposals["tile"] if p.above_threshold]
    assert above and all(p.shape_score is not None for p in above)
    assert all(p.shape_score is None for p in plain.proposals["tile"])


def test_a_broken_shape_stage_is_refused_with_the_file_named_once(tile_model, tmp_path):
    broken = replace(_stage(np.random.default_rng(10)), scale=np.zeros(N_FEATURES))
    path = save_model(replace(tile_model, shape=broken), tmp_path / "tile.npz")
    with pytest.raises(ModelFileError) as error:
        load_model(path)
    assert "scale <= 0" in str(error.value) and str(error.value).count(str(path)) == 1


def test_fitting_shape_stages_onto_no_models_is_an_error(tmp_path):
    from lab.gesturer_training.shape_training import train_shape_stages

    with pytest.raises(ValueError, match="no detector model files"):
        train_shape_stages(tmp_path, tmp_path / "out", ShapePlan(layouts=1, views=1), log=lambda _line: None)
