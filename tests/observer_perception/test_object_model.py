"""rg-chromaticity histograms (eq 14) and matching by L2 distance with threshold theta."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from agents.observer.perception.object_model import (
    ObjectModel,
    chromaticity,
    histogram_distance,
    match_histogram,
    rg_histogram,
)

# Bright enough that even scaled by 0.2 the colour keeps a chromaticity (R + G + B >= 0.05).
colour = st.tuples(st.floats(0.1, 1.0), st.floats(0.1, 1.0), st.floats(0.1, 1.0))


@settings(max_examples=80, deadline=None)
@given(rgb=colour, scale=st.floats(0.2, 1.0), bins=st.integers(4, 32))
def test_uniform_colour_is_one_peak_at_its_chromaticity_for_any_brightness(rgb, scale, bins):
    rgb = np.array(rgb)
    r, g = rgb[:2] / rgb.sum()
    # Exactly on a bin edge, rounding in the scaled colour may fall either side: not a defect.
    assume(min(abs(r * bins - round(r * bins)), abs(g * bins - round(g * bins))) > 1e-6)
    cloud = np.tile(rgb, (200, 1))
    histogram = rg_histogram(cloud, bins)
    assert histogram.sum() == pytest.approx(1.0)
    assert np.count_nonzero(histogram) == 1
    row, column = np.unravel_index(np.argmax(histogram), histogram.shape)
    assert row == min(int(r * bins), bins - 1) and column == min(int(g * bins), bins - 1)
    assert np.array_equal(rg_histogram(cloud * scale, bins), histogram)


def test_uint8_colours_are_scaled_like_float_colours():
    rgb = np.array([[200, 40, 10], [10, 200, 40]], dtype=np.uint8)
    assert np.allclose(chromaticity(rgb), chromaticity(rgb / 255.0))


def test_dark_points_have_no_chromaticity_and_are_left_out():
    cloud = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.8, 0.1, 0.1]])
    histogram = rg_histogram(cloud, 8)
    assert histogram.sum() == pytest.approx(1.0) and np.count_nonzero(histogram) == 1
    assert rg_histogram(np.zeros((5, 3)), 8).sum() == 0.0


def test_matching_takes_the_nearest_model_within_theta():
    rng = np.random.default_rng(0)
    red = rg_histogram(np.clip(rng.normal([0.8, 0.1, 0.1], 0.03, (300, 3)), 0, 1), 16)
    red_again = rg_histogram(np.clip(rng.normal([0.8, 0.1, 0.1], 0.03, (300, 3)), 0, 1), 16)
    green = rg_histogram(np.clip(rng.normal([0.1, 0.7, 0.2], 0.03, (300, 3)), 0, 1), 16)
    models = [ObjectModel("ball", green), ObjectModel("car", red)]
    match = match_histogram(red_again, models, theta=0.4)
    assert match.matched and match.symbol == "car" and match.model_index == 1
    assert match.distance == pytest.approx(histogram_distance(red_again, red))
    assert not match_histogram(red_again, [ObjectModel("ball", green)], theta=0.4).matched
    assert not match_histogram(red_again, [], theta=0.4).matched


def test_a_symbol_may_have_several_models():
    red = rg_histogram(np.tile([0.8, 0.1, 0.1], (10, 1)), 16)
    orange = rg_histogram(np.tile([0.7, 0.25, 0.05], (10, 1)), 16)
    models = [ObjectModel("car", red), ObjectModel("car", orange)]
    match = match_histogram(orange, models, theta=0.1)
    assert match.matched and match.symbol == "car" and match.model_index == 1


def test_bad_histogram_inputs_are_refused():
    with pytest.raises(ValueError, match="bins"):
        rg_histogram(np.ones((3, 3)), 1)
    with pytest.raises(ValueError, match="shape"):
        histogram_distance(np.zeros((4, 4)), np.zeros((8, 8)))
