"""The GA's one memory of the objects it has located: symbol, place, covariance, when, from where.

It lives for the whole session in the policy's state (not in a conversation), so it survives
collisions, re-plans and later requests. A detection of a symbol near an entry of that symbol
refines the entry (a Kalman update of the floor position; the measurement's spread grows with
the range); one far from every entry of its symbol is a new entry. An entry is dropped only
when looks at its place show it gone: ``misses_to_forget`` looks in a row whose view covered
the entry's place (within the detector's reach) without detecting its symbol there (one
miss may be the detector's, two from anywhere are the object's absence).

Several hypotheses per symbol: the detector scores objects coloured like the target (look-
alikes) as high as the target itself (measured in the similar-colour family: at 0.8 to 2.3 m the
best proposal of the target's class lies on a look-alike in about half the views). So every
detection of a symbol, the best one and the further ones the detector also found above its
threshold, is kept as its own entry (a gate smaller than the spacing of neighbouring objects),
with its evidence: the sum over looks of the detection's score margin above the class
threshold (log-odds; independent looks add), and its shape score: the mean over looks of the
detection's HOG (DPM) score. Every hypothesis passed the colour stage, so colour cannot tell
them apart and shape can: on those scenes the HOG score ranked the target above its best
look-alike in 28 of 40 views (mug, block; not the ball), the final colour-stage score in 11.
``of(symbol)`` is the hypothesis with the best shape score (then the most evidence),
``hypotheses(symbol)`` all of them in that order, and an entry of a symbol at the place of an
object of another kind seen at least as often is that object, not a hypothesis.

Pure: numpy only. Metres, nanoseconds, world frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from protocol.messages.geometry import PlanarPose


@dataclass(frozen=True)
class Detection:
    """One object the detector found in a frame, localized on the floor: its symbol ("" for
    an object whose kind the caller does not know), centroid (x, y, z) in metres and
    ``margin``, its score above the class's threshold (log-odds, >= 0; 0 when unknown), and
    ``shape``, the detector's HOG (DPM) score (dimensionless; 0 when unknown)."""

    symbol: str
    xyz_m: tuple[float, float, float]
    margin: float = 0.0
    shape: float = 0.0


@dataclass(frozen=True)
class Remembered:
    """One object the GA located: mean centroid (m), 2x2 floor covariance (m^2), when it was
    last seen (``seen_ns``, simulation time), the GA's pose then, how often it was seen, how
    many looks at its place in a row missed it and ``evidence``, the sum of its detections'
    score margins (log-odds); ``shape_sum`` the sum of their HOG scores (``shape_mean``)."""

    symbol: str
    xyz_m: tuple[float, float, float]
    covariance_m2: tuple[tuple[float, float], tuple[float, float]]
    seen_ns: int
    seen_from: PlanarPose
    looks: int = 1
    misses: int = 0
    evidence: float = 0.0
    shape_sum: float = 0.0

    @property
    def shape_mean(self) -> float:
        """The mean HOG score of its detections (dimensionless)."""
        return self.shape_sum / self.looks


@dataclass(frozen=True)
class MemoryParams:
    """``gate_m``: a detection within this of an entry of its symbol is that entry;
    ``sigma_base_m`` + ``sigma_per_m`` * range: the spread of one localization;
    ``misses_to_forget``: looks at its place without it before an entry is dropped.

    The gate is below the 0.22 m or more between neighbouring objects' centres (objects of a
    size the detector knows cannot stand closer) and above the localization errors measured
    on look-alike scenes (at most about 0.1 m up to 2.3 m), so two objects are two entries."""

    gate_m: float = 0.2
    sigma_base_m: float = 0.03
    sigma_per_m: float = 0.04
    misses_to_forget: int = 2


@dataclass(frozen=True)
class ObjectMemory:
    """Everything located so far (immutable; every update returns a new memory)."""

    entries: tuple[Remembered, ...] = ()

    def of(self, symbol: str) -> Remembered | None:
        """The hypothesis of ``symbol`` with the best shape score (then the most evidence, then
        seen most often, then the latest), None if none."""
        found = self.hypotheses(symbol)
        return found[0] if found else None

    def hypotheses(self, symbol: str, claim_radius_m: float = 0.2) -> tuple[Remembered, ...]:
        """Every entry of ``symbol``, best shape score first, without those lying within
        ``claim_radius_m`` of an entry of another kind (or unnamed) seen at least as often:
        the detector fired on that object (unless every entry of the symbol is such)."""
        matches = [e for e in self.entries if e.symbol == symbol]
        free = [e for e in matches if not self._claimed(e, claim_radius_m)]
        return tuple(sorted(free or matches, key=lambda e: (-e.shape_mean, -e.evidence, -e.looks, -e.seen_ns)))

    def _claimed(self, entry: Remembered, radius_m: float) -> bool:
        return any(
            other.symbol != entry.symbol
            and other.looks >= entry.looks
            and math.hypot(other.xyz_m[0] - entry.xyz_m[0], other.xyz_m[1] - entry.xyz_m[1]) <= radius_m
            for other in self.entries
        )

    def centroids_m(self) -> np.ndarray:
        """(n, 3) centroids of every entry, metres."""
        return np.array([e.xyz_m for e in self.entries], dtype=np.float64).reshape(-1, 3)


def _spread_m2(params: MemoryParams, base: PlanarPose, xyz_m: Sequence[float]) -> np.ndarray:
    range_m = float(np.hypot(xyz_m[0] - base.x_m, xyz_m[1] - base.y_m))
    sigma = params.sigma_base_m + params.sigma_per_m * range_m
    return np.eye(2) * sigma**2


def _fuse(entry: Remembered, detection: Detection, base: PlanarPose, now_ns: int, params: MemoryParams) -> Remembered:
    prior = np.array(entry.covariance_m2)
    measured = _spread_m2(params, base, detection.xyz_m)
    gain = prior @ np.linalg.inv(prior + measured)
    mean = np.array(entry.xyz_m[:2]) + gain @ (np.array(detection.xyz_m[:2]) - np.array(entry.xyz_m[:2]))
    covariance = (np.eye(2) - gain) @ prior
    z = 0.5 * (entry.xyz_m[2] + detection.xyz_m[2])
    return replace(
        entry,
        xyz_m=(float(mean[0]), float(mean[1]), float(z)),
        covariance_m2=(
            (float(covariance[0, 0]), float(covariance[0, 1])),
            (float(covariance[1, 0]), float(covariance[1, 1])),
        ),
        seen_ns=now_ns,
        seen_from=base,
        looks=entry.looks + 1,
        misses=0,
        evidence=entry.evidence + detection.margin,
        shape_sum=entry.shape_sum + detection.shape,
    )


def remember(
    memory: ObjectMemory,
    detections: Sequence[Detection],
    base: PlanarPose,
    now_ns: int,
    in_view: Callable[[float, float], bool],
    params: MemoryParams = MemoryParams(),
) -> tuple[ObjectMemory, tuple[Remembered, ...]]:
    """The memory after one look from ``base``: detections refine or add entries; entries
    whose place ``in_view(x, y)`` says the look covered, and that were not detected, count a
    miss and are dropped at ``misses_to_forget``. Returns the memory and the dropped entries."""
    entries = list(memory.entries)
    matched: set[int] = set()
    for detection in detections:
        best, best_m = None, params.gate_m
        for i, entry in enumerate(entries):
            if entry.symbol != detection.symbol or i in matched:
                continue
            distance_m = float(np.hypot(entry.xyz_m[0] - detection.xyz_m[0], entry.xyz_m[1] - detection.xyz_m[1]))
            if distance_m <= best_m:
                best, best_m = i, distance_m
        if best is None:
            covariance = _spread_m2(params, base, detection.xyz_m)
            entries.append(
                Remembered(
                    detection.symbol,
                    tuple(float(v) for v in detection.xyz_m),  # type: ignore[arg-type]
                    ((float(covariance[0, 0]), 0.0), (0.0, float(covariance[1, 1]))),
                    now_ns,
                    base,
                    evidence=detection.margin,
                    shape_sum=detection.shape,
                )
            )
            matched.add(len(entries) - 1)
        else:
            entries[best] = _fuse(entries[best], detection, base, now_ns, params)
            matched.add(best)
    kept: list[Remembered] = []
    dropped: list[Remembered] = []
    for i, entry in enumerate(entries):
        if i not in matched and in_view(entry.xyz_m[0], entry.xyz_m[1]):
            entry = replace(entry, misses=entry.misses + 1)
            if entry.misses >= params.misses_to_forget:
                dropped.append(entry)
                continue
        kept.append(entry)
    return ObjectMemory(tuple(kept)), tuple(dropped)
