"""Which object the pointing ray picks (paper Sec. V-A, with the pointing model of eq 3).

Each candidate j gets the angle theta_j between the ray and the direction from the hand to
its centroid; a von Mises-Fisher kernel exp(kappa cos theta_j) normalized over the candidates
gives P(j | ray). The pick is refused ("ambiguous") when the best candidate's probability is
below a minimum (two objects nearly on the same ray) or its angle above a maximum (the ray
points at nothing the observer sees).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy.spatial.distance import cdist
from scipy.special import softmax

from agents.observer.perception.gesture import PointingRay


@dataclass(frozen=True)
class SelectionParams:
    """kappa: vMF concentration (the paper's calibrated pointing accuracy, 65).
    min_probability: below it the pick is ambiguous. max_angle_rad: a candidate farther
    than this from the ray is not what was pointed at. set_aside_radius_m: the candidate
    nearest a place the observer set aside is that object when its centre lies this near it
    (floor plane; ``not_set_aside``)."""

    kappa: float = 65.0
    min_probability: float = 0.6
    max_angle_rad: float = float(np.deg2rad(15.0))
    set_aside_radius_m: float = 0.15

    def __post_init__(self) -> None:
        if self.kappa <= 0.0:
            raise ValueError(f"kappa must be positive, got {self.kappa}")
        if not 0.0 < self.min_probability <= 1.0:
            raise ValueError(f"min_probability must be in (0, 1], got {self.min_probability}")
        if not 0.0 < self.max_angle_rad <= np.pi:
            raise ValueError(f"max_angle_rad must be in (0, pi], got {self.max_angle_rad}")
        if self.set_aside_radius_m < 0.0:
            raise ValueError(f"set_aside_radius_m must be >= 0, got {self.set_aside_radius_m}")


class SelectionStatus(str, Enum):
    SELECTED = "selected"
    AMBIGUOUS = "ambiguous"


class AmbiguityReason(str, Enum):
    """Why a pick was refused."""

    NO_CANDIDATES = "no_candidates"
    LOW_PROBABILITY = "low_probability"
    ANGLE_TOO_LARGE = "angle_too_large"


@dataclass(frozen=True)
class Selection:
    """index / runner_up_index refer to the candidate list given (None when there is none).
    The best candidate and its probability are reported even when ambiguous, for diagnosis.
    probabilities, angles_rad, eligible: (M,) per candidate (eligible False: set aside, never
    picked, probability 0)."""

    status: SelectionStatus
    reason: AmbiguityReason | None
    index: int | None
    probability: float
    angle_rad: float
    runner_up_index: int | None
    runner_up_probability: float
    probabilities: np.ndarray
    angles_rad: np.ndarray
    eligible: np.ndarray

    @property
    def selected(self) -> bool:
        return self.status is SelectionStatus.SELECTED


def not_set_aside(
    centroids_m: np.ndarray, set_aside_xy_m: Sequence[tuple[float, float]], radius_m: float
) -> np.ndarray:
    """(M,) bool: the candidates (centroids, world, metres) that may be the target: all but,
    for each set-aside place (world x, y, metres), the one candidate nearest it on the floor
    plane when that lies within ``radius_m``. An object the observer put down during the task
    is not what that task looks for (multi-task seed 86: the duck put down 0.5 m from the
    block was taken for it, P 0.61). One per place: an object nobody had seen may stand right
    next to the spot, and it must stay a candidate."""
    centroids_m = np.asarray(centroids_m, dtype=np.float64).reshape(-1, 3)
    eligible = np.ones(centroids_m.shape[0], dtype=bool)
    if not set_aside_xy_m or centroids_m.shape[0] == 0:
        return eligible
    distances = cdist(centroids_m[:, :2], np.asarray(set_aside_xy_m, dtype=np.float64).reshape(-1, 2))
    nearest = distances.argmin(axis=0)
    within = distances[nearest, np.arange(distances.shape[1])] <= radius_m
    eligible[nearest[within]] = False
    return eligible


def select_pointed(
    ray: PointingRay, centroids_m: np.ndarray, params: SelectionParams, eligible: np.ndarray | None = None
) -> Selection:
    """P(candidate | ray) over (M, 3) centroids, and the pick or the reason there is none.

    ``eligible`` (M,) bool, default all: a candidate known not to be the target (set aside)
    gets probability 0 and the kernel is normalized over the others; its angle is still given."""
    centroids_m = np.asarray(centroids_m, dtype=np.float64).reshape(-1, 3)
    count = centroids_m.shape[0]
    allowed = np.ones(count, dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool).reshape(-1)
    if allowed.shape[0] != count:
        raise ValueError(f"eligible has {allowed.shape[0]} entries for {count} candidates")
    if not allowed.any():
        angles = ray.angles_to_rad(centroids_m) if count else np.zeros(0)
        return Selection(
            SelectionStatus.AMBIGUOUS,
            AmbiguityReason.NO_CANDIDATES,
            None,
            0.0,
            float("nan"),
            None,
            0.0,
            np.zeros(count),
            angles,
            allowed,
        )
    angles = ray.angles_to_rad(centroids_m)
    probabilities = np.zeros(count)
    probabilities[allowed] = softmax(params.kappa * np.cos(angles[allowed]))
    order = [int(i) for i in np.argsort(-probabilities, kind="stable") if allowed[i]]
    best = order[0]
    runner_up = order[1] if len(order) > 1 else None
    runner_up_probability = float(probabilities[runner_up]) if runner_up is not None else 0.0
    reason = None
    if angles[best] > params.max_angle_rad:
        reason = AmbiguityReason.ANGLE_TOO_LARGE
    elif probabilities[best] < params.min_probability:
        reason = AmbiguityReason.LOW_PROBABILITY
    status = SelectionStatus.SELECTED if reason is None else SelectionStatus.AMBIGUOUS
    return Selection(
        status,
        reason,
        best,
        float(probabilities[best]),
        float(angles[best]),
        runner_up,
        runner_up_probability,
        probabilities,
        angles,
        allowed,
    )
