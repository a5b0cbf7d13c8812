"""Pointed-object selection: vMF over candidates, minimum probability, maximum angle."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.observer.perception.gesture import PointingRay
from agents.observer.perception.selection import (
    AmbiguityReason,
    SelectionParams,
    SelectionStatus,
    not_set_aside,
    select_pointed,
)

RAY = PointingRay(
    origin_m=np.array([0.15, -0.2, 0.35]),
    direction=np.array([0.0, -1.0, -1.0]) / np.sqrt(2),
    shoulder_end_m=np.zeros(3),
)


def _on_ray(distance_m: float, sideways_deg: float = 0.0) -> np.ndarray:
    """A point ``distance_m`` along the ray, turned ``sideways_deg`` about the vertical."""
    angle = np.deg2rad(sideways_deg)
    turn = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    return RAY.origin_m + distance_m * (turn @ RAY.direction)


def test_the_object_on_the_ray_is_selected_with_its_runner_up():
    centroids = np.array([_on_ray(0.4, 25.0), _on_ray(0.45), _on_ray(0.3, -30.0)])
    result = select_pointed(RAY, centroids, SelectionParams())
    assert result.status is SelectionStatus.SELECTED and result.index == 1
    assert result.probability > 0.9 and result.angle_rad < 1e-6
    assert result.runner_up_index == 0
    assert result.runner_up_probability == result.probabilities[0]


def test_two_objects_on_nearly_the_same_ray_are_ambiguous():
    centroids = np.array([_on_ray(0.35, 1.0), _on_ray(0.6, -1.5)])
    result = select_pointed(RAY, centroids, SelectionParams())
    assert result.status is SelectionStatus.AMBIGUOUS and result.reason is AmbiguityReason.LOW_PROBABILITY
    assert 0.3 < result.probability < 0.6
    assert {result.index, result.runner_up_index} == {0, 1}


def test_a_lone_object_far_off_the_ray_is_not_a_pick():
    result = select_pointed(RAY, np.array([_on_ray(0.5, 40.0)]), SelectionParams())
    assert result.status is SelectionStatus.AMBIGUOUS and result.reason is AmbiguityReason.ANGLE_TOO_LARGE
    assert result.probability == 1.0


def test_no_candidates_is_not_a_pick():
    result = select_pointed(RAY, np.zeros((0, 3)), SelectionParams())
    assert not result.selected and result.reason is AmbiguityReason.NO_CANDIDATES and result.index is None


def test_a_candidate_set_aside_gets_no_probability_and_the_next_is_picked():
    centroids = np.array([_on_ray(0.35, 1.0), _on_ray(0.6, -1.5), _on_ray(0.5, 30.0)])
    assert not select_pointed(RAY, centroids, SelectionParams()).selected
    result = select_pointed(RAY, centroids, SelectionParams(), np.array([False, True, True]))
    assert result.selected and result.index == 1 and result.runner_up_index == 2
    assert result.probabilities[0] == 0.0 and np.isclose(result.probabilities.sum(), 1.0)
    assert result.eligible.tolist() == [False, True, True]
    assert result.angles_rad.shape == (3,) and result.angles_rad[0] < np.deg2rad(2.0)
    none = select_pointed(RAY, centroids, SelectionParams(), np.zeros(3, dtype=bool))
    assert none.reason is AmbiguityReason.NO_CANDIDATES and none.index is None
    with pytest.raises(ValueError, match="eligible"):
        select_pointed(RAY, centroids, SelectionParams(), np.ones(2, dtype=bool))


def test_each_set_aside_place_takes_the_one_candidate_nearest_it_within_the_radius():
    centroids = np.array([[0.0, 0.0, 0.1], [0.3, 0.0, 0.05], [1.0, 1.0, 0.2], [0.12, 0.1, 0.1]])
    assert not_set_aside(centroids, (), 0.15).all()
    # (0.12, 0.1) is within the radius of the place too, but (0.0, 0.0) is nearer: it stays
    assert not_set_aside(centroids, [(0.04, 0.03)], 0.15).tolist() == [False, True, True, True]
    assert not_set_aside(centroids, [(0.04, 0.03), (0.95, 1.1)], 0.15).tolist() == [False, True, False, True]
    assert not_set_aside(centroids, [(0.6, 0.6)], 0.15).all()  # nothing near the place
    assert not_set_aside(np.zeros((0, 3)), [(0.0, 0.0)], 0.15).shape == (0,)


@settings(max_examples=60, deadline=None)
@given(
    offsets=st.lists(st.tuples(st.floats(0.1, 1.5), st.floats(-80, 80)), min_size=1, max_size=8),
    kappa=st.floats(1.0, 200.0),
)
def test_probabilities_form_a_distribution_ordered_by_angle(offsets, kappa):
    centroids = np.array([_on_ray(d, a) for d, a in offsets])
    result = select_pointed(RAY, centroids, SelectionParams(kappa=kappa))
    assert np.isclose(result.probabilities.sum(), 1.0)
    assert np.all(result.probabilities >= 0.0)
    # The pick is the candidate nearest the ray (up to rounding among near-ties).
    assert result.angle_rad == result.angles_rad[result.index]
    assert result.angle_rad <= result.angles_rad.min() + 1e-6
    assert result.probability == result.probabilities.max()
