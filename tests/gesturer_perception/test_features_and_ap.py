"""Feature maps and the AP computation."""

import numpy as np
import pytest

from agents.gesturer.perception.features import N_CHANNELS, build_pyramid, level_cell_px
from lab.gesturer_training.evaluation import ScoredDetection, average_precision


def test_levels_have_the_documented_cell_sizes():
    image = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    pyramid = build_pyramid(image, range(6))
    for level, data in pyramid.levels.items():
        assert data.features.shape[2] == N_CHANNELS
        assert data.cell_px == pytest.approx(level_cell_px(level, 2.0, 2))
        assert abs(data.features.shape[1] - 160 / data.cell_px) <= 1.0


def test_flat_image_has_no_gradient_energy_and_its_own_chromaticity():
    image = np.zeros((64, 64, 3), np.uint8)
    image[:] = (200, 50, 50)
    features = build_pyramid(image, [2]).levels[2].features
    assert np.all(features[..., :13] == 0)
    np.testing.assert_allclose(
        features[..., 13:],
        np.broadcast_to([200 / 300 - 1 / 3, 50 / 300 - 1 / 3, 50 / 300 - 1 / 3], features.shape[:2] + (3,)),
        atol=1e-5,
    )


def test_features_are_nearly_invariant_to_contrast_scaling():
    rng = np.random.default_rng(1)
    image = rng.integers(40, 120, (64, 96, 3)).astype(np.uint8)
    brighter = (image.astype(np.int32) * 2).astype(np.uint8)
    for level in (2, 3):
        a = build_pyramid(image, [level]).levels[level].features
        b = build_pyramid(brighter, [level]).levels[level].features
        assert np.max(np.abs(a - b)) < 1e-2


def test_bad_images_are_rejected():
    with pytest.raises(ValueError, match="RGB"):
        build_pyramid(np.zeros((10, 10)), [0])


def test_average_precision():
    perfect = [ScoredDetection(1.0, True), ScoredDetection(0.5, True)]
    assert average_precision(perfect, 2) == pytest.approx(1.0)
    assert average_precision(perfect, 4) == pytest.approx(0.5)  # two objects never detected
    ranked = [ScoredDetection(0.9, False), ScoredDetection(0.8, True)]
    assert average_precision(ranked, 1) == pytest.approx(0.5)
    assert average_precision([], 3) == 0.0


def test_recall_by_range_counts_reported_hits_per_class_and_bin(monkeypatch):
    from types import SimpleNamespace

    import agents.gesturer.perception.detector as detector
    from lab.gesturer_training.evaluation import EvaluationImage, recall_by_range

    box = (10.0, 10.0, 40.0, 40.0)
    reported = {
        "near": SimpleNamespace(box_px=box),
        "far": None,
        "off": SimpleNamespace(box_px=(100.0, 100.0, 120, 120)),
    }

    def image(name: str, range_m: float) -> EvaluationImage:
        return EvaluationImage(
            rgb=np.full((4, 4, 3), ord(name[0]), dtype=np.uint8),
            boxes={"car": box},
            difficult=frozenset(),
            centres_m={"car": np.zeros(3)},
            ranges_m={"car": range_m},
            camera_matrix=np.eye(3),
            cam2frame=np.eye(4),
        )

    by_first_byte = {ord("n"): "near", ord("f"): "far", ord("o"): "off"}

    def fake_detect(rgb, models):
        found = reported[by_first_byte[int(rgb[0, 0, 0])]]
        return SimpleNamespace(best={} if found is None else {"car": found})

    monkeypatch.setattr(detector, "detect", fake_detect)
    images = [image("near", 1.0), image("near", 2.0), image("far", 2.4), image("off", 3.0), image("near", 3.4)]
    images.append(image("near", 6.0))  # beyond the last bin: not counted
    result = recall_by_range(images, {"car": object(), "mug": object()})
    assert result["car"]["2.5"] == {"recall": round(2 / 3, 4), "n": 3}
    assert result["car"]["3.5"] == {"recall": 0.5, "n": 2}  # a box elsewhere is no hit
    assert result["car"]["5"] == {"recall": None, "n": 0}
    assert result["mug"]["2.5"]["n"] == 0
