"""The GA's one memory of the objects it has located: symbol, place, covariance, when, from where.

It lives for the whole session in the policy's state (not in a conversation), so it survives
collisions, re-plans and later requests. A detection of a symbol near an entry of that symbol
refines the entry (a Kalman update of the floor position; the measurement's spread grows with
the range); one far from every entry of its symbol is a new entry. An entry is dropped only
when looks at its place show it gone: ``misses_to_forget`` looks in a row whose view covered
the entry's place (within the detector's reach) without detecting its symbol there (one
miss may be the detector's, two from anywhere are the object's absence). While the symbol
has other entries (look-alikes), a look in which another object it detected stands in front
of the place (``hidden_behind``) did not show the place, and is no miss: from the look further
back of similar-colour seed 39 the block hid the ball, and two such looks made the GA forget
the ball and point at a look-alike. An entry with no rival still counts such a look as a miss:
the GA cannot point at what it cannot confirm, and forgetting it is what sends it searching
(multi-task seeds 37 and 39: after a shuffle, the remembered place behind another object was
re-planned on three times, and the GA gave up).

Look-alikes: an object coloured like a known one (a blue box beside the blue mug) clears the
class's detector too, so one symbol may have several entries, one per place (the gate is
below the spacing of two objects side by side, above the localization error). Which of them
is the symbol is the trained detector's shape evidence: in every look that found two or
more of a symbol's places above threshold, each gets its shape score (the detector's shape
stage, else its HOG score: ``Detection.ranking_shape``) minus the look's mean
over them (the comparison within one look cancels light and the score's level), weighted by
1 m over its range (``shape_weight``: a near look resolves the shape in more pixels, and the
look from the pointing pose is the nearest), summed over looks (``shape_evidence``).
``of(symbol)`` is the entry with the most shape evidence, then seen most often, then the
latest; an entry of a symbol lying at an entry of another kind seen at least as often is
that other object, not a hypothesis, unless the last look at that other entry's place missed
it (it may have been moved, and what is seen there now stand there). Before all that, an
entry that some look took for the symbol's object, and that looks judging it a look-alike do
not outweigh by range, comes first
(``credible``): the detector's shape stage judges each
detection on its own as the object or a look-alike of it, and a place only ever judged a
look-alike is where the GA should point last (similar-colour seeds 38 and 77: the only
place the circle had met was a look-alike, and the GA planned on it at once).

Pure: numpy and scipy. Metres, nanoseconds, world frame.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from protocol.messages.geometry import PlanarPose


@dataclass(frozen=True)
class Detection:
    """One object the detector found in a frame, localized on the floor: its symbol ("" for
    an object whose kind the caller does not know) and centroid (x, y, z) in metres."""

    symbol: str
    xyz_m: tuple[float, float, float]
    shape: float | None = None
    """The detector's shape score of the detection (dimensionless); None when unknown."""
    look_alike: bool = False
    """The detector's shape stage judged it more likely an object coloured like the symbol's
    than the symbol's object (locate.SeenObject.look_alike)."""


DOUBT_RATIO = 1.25
"""How far the look-alike judgements of a place, weighed by range, must outweigh its object
judgements to doubt it: equal looks from about as far leave it credible (a place wrongly
doubted costs a search)."""


@dataclass(frozen=True)
class Remembered:
    """One object the GA located: mean centroid (m), 2x2 floor covariance (m^2), when it was
    last seen (``seen_ns``, simulation time), the GA's pose then, how often it was seen and
    how many looks at its place in a row missed it."""

    symbol: str
    xyz_m: tuple[float, float, float]
    covariance_m2: tuple[tuple[float, float], tuple[float, float]]
    seen_ns: int
    seen_from: PlanarPose
    looks: int = 1
    misses: int = 0
    shape_evidence: float = 0.0
    """Sum over looks of its shape score minus the mean over the symbol's places in that look,
    each weighted by ``shape_weight`` of its range (per metre)."""
    object_looks: int = 1
    """Looks whose detection here the shape stage did not judge a look-alike."""
    object_weight: float = 0.0
    """Sum over the looks whose detection here the shape stage judged the symbol's object of
    ``shape_weight`` of its range (per metre); 0 for an entry built without looks."""
    look_alike_weight: float = 0.0
    """The same sum over the looks that judged it a look-alike of the symbol's object."""

    @property
    def credible(self) -> bool:
        """Some look took it for the symbol's object, not for a look-alike of it, and the
        looks that judged it a look-alike do not outweigh those, each weighed by 1 m over its
        range, by more than ``DOUBT_RATIO``. One look for the object is enough against as many as near
        for a look-alike: on the bench's layouts the stage took a look-alike for the object in
        0-8 % of its proposals (per class) and the object for a look-alike in 0-3 %, and a
        place wrongly doubted sends the GA searching, where one wrongly believed is weighed
        by its shape evidence like before. But a judgement from afar is worth less than one
        from near (mixed seed 6: a look-alike of the duck, taken for it from 2.4 m, then for
        a look-alike from 0.8 m at the pointing pose, where the GA pointed at it)."""
        return self.object_looks > 0 and self.look_alike_weight <= DOUBT_RATIO * self.object_weight


@dataclass(frozen=True)
class MemoryParams:
    """``gate_m``: a detection within this of an entry of its symbol is that entry;
    ``sigma_base_m`` + ``sigma_per_m`` * range: the spread of one localization;
    ``misses_to_forget``: looks at its place without it before an entry is dropped;
    ``claim_radius_m``: an entry of a symbol this near an entry of another kind seen at least
    as often, and not missed by the last look at its place, is that object.

    The gate (0.2 m) is below the distance between the centres of two of the known objects
    standing side by side (their footprints are 0.12 to 0.2 m across, so about 0.2 m) and
    above the localization error measured on look-alike scenes (at most about 0.1 m up to
    2.3 m): two objects are two entries, two looks at one object one. Before it was 0.4 m,
    and a look-alike 0.22 m from the mug was averaged into the mug's entry."""

    gate_m: float = 0.2
    claim_radius_m: float = 0.15
    sigma_base_m: float = 0.03
    sigma_per_m: float = 0.04
    misses_to_forget: int = 2
    occluder_half_width_m: float = 0.12
    """An object detected within this of the line of sight to a place, and nearer than it by
    more than half the gate, hides the place (two half-footprints of 0.06 to 0.1 m)."""


@dataclass(frozen=True)
class ObjectMemory:
    """Everything located so far (immutable; every update returns a new memory)."""

    entries: tuple[Remembered, ...] = ()

    def of(self, symbol: str, claim_radius_m: float = MemoryParams.claim_radius_m) -> Remembered | None:
        """The likeliest hypothesis of ``symbol`` (``hypotheses``: those some look took for the
        object first, ``Remembered.credible``; then the most shape evidence, seen most often,
        the latest), None if the symbol has no entry."""
        found = self.hypotheses(symbol, claim_radius_m)
        return found[0] if found else None

    def hypotheses(self, symbol: str, claim_radius_m: float = MemoryParams.claim_radius_m) -> tuple[Remembered, ...]:
        """Every entry of ``symbol``, the likeliest first (``of``), without those lying within
        ``claim_radius_m`` of an entry of another kind seen at least as often (the detector
        fired on that object), unless every entry of the symbol is such. An entry the last
        look at its place missed claims nothing: that object may have been moved away, and
        what was seen there since be what stands there now (multi-task seed 5: after a
        shuffle the duck stood where the teddy had; the teddy's old entry, missed there,
        claimed the duck seen there, so the duck's old place, hidden behind the teddy now
        standing beside it, was the only one, and the GA pointed at the teddy)."""
        matches = [e for e in self.entries if e.symbol == symbol]
        free = [e for e in matches if not self._claimed(e, claim_radius_m)]
        return tuple(sorted(free or matches, key=lambda e: (not e.credible, -e.shape_evidence, -e.looks, -e.seen_ns)))

    def _claimed(self, entry: Remembered, radius_m: float) -> bool:
        return any(
            other.symbol != entry.symbol
            and other.misses == 0
            and other.looks >= entry.looks
            and float(np.hypot(other.xyz_m[0] - entry.xyz_m[0], other.xyz_m[1] - entry.xyz_m[1])) <= radius_m
            for other in self.entries
        )

    def without(self, entry: Remembered) -> ObjectMemory:
        """The memory with ``entry`` dropped (the caller found it gone from its place)."""
        return ObjectMemory(tuple(e for e in self.entries if e != entry))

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
    weights = [shape_weight(float(np.hypot(d.xyz_m[0] - base.x_m, d.xyz_m[1] - base.y_m))) for d in detections]
    relative = [shape * weight for shape, weight in zip(_relative_shapes(detections), weights)]
    assigned = _associate(entries, detections, params.gate_m)
    for k, (detection, shape) in enumerate(zip(detections, relative)):
        best = assigned.get(k)
        as_object, as_look_alike = (0.0, weights[k]) if detection.look_alike else (weights[k], 0.0)
        if best is None:
            covariance = _spread_m2(params, base, detection.xyz_m)
            entries.append(
                Remembered(
                    detection.symbol,
                    tuple(float(v) for v in detection.xyz_m),  # type: ignore[arg-type]
                    ((float(covariance[0, 0]), 0.0), (0.0, float(covariance[1, 1]))),
                    now_ns,
                    base,
                    shape_evidence=shape,
                    object_looks=0 if detection.look_alike else 1,
                    object_weight=as_object,
                    look_alike_weight=as_look_alike,
                )
            )
            matched.add(len(entries) - 1)
        else:
            fused = _fuse(entries[best], detection, base, now_ns, params)
            entries[best] = replace(
                fused,
                shape_evidence=fused.shape_evidence + shape,
                object_looks=fused.object_looks + (0 if detection.look_alike else 1),
                object_weight=fused.object_weight + as_object,
                look_alike_weight=fused.look_alike_weight + as_look_alike,
            )
            matched.add(best)
    kept: list[Remembered] = []
    dropped: list[Remembered] = []
    rivals = {symbol: sum(e.symbol == symbol for e in entries) for symbol in {e.symbol for e in entries}}
    for i, entry in enumerate(entries):
        excused = rivals[entry.symbol] > 1 and hidden_behind(entry.xyz_m, detections, base, params)
        if i not in matched and in_view(entry.xyz_m[0], entry.xyz_m[1]) and not excused:
            entry = replace(entry, misses=entry.misses + 1)
            if entry.misses >= params.misses_to_forget:
                dropped.append(entry)
                continue
        kept.append(entry)
    return ObjectMemory(tuple(kept)), tuple(dropped)


def _associate(entries: Sequence[Remembered], detections: Sequence[Detection], gate_m: float) -> dict[int, int]:
    """Detection index -> entry index: each detection to at most one entry of its symbol within
    ``gate_m`` and each entry to at most one detection, chosen as a whole (scipy's
    linear_sum_assignment): each pair is worth the gate less its floor distance, and the sum
    is greatest, so a pair far inside the gate is not given up for two pairs near its edge.
    Matching one detection after another let the class's detection on a look-alike 0.16 m
    from the target's entry take that entry, and the target's own detection 0.07 m from it
    became a new entry (similar-colour seed 43)."""
    if not entries or not detections:
        return {}
    entry_xy = np.array([e.xyz_m[:2] for e in entries], dtype=np.float64)
    detection_xy = np.array([d.xyz_m[:2] for d in detections], dtype=np.float64)
    distance_m = np.hypot(*(detection_xy[:, None, :] - entry_xy[None, :, :]).transpose(2, 0, 1))
    same = np.array([[d.symbol == e.symbol for e in entries] for d in detections])
    allowed = same & (distance_m <= gate_m)
    if not allowed.any():
        return {}
    # an allowed pair costs less than nothing (distance - gate < 0), any other pair nothing:
    # the solver may "choose" those, and they are dropped below
    cost = np.where(allowed, distance_m - gate_m, 0.0)
    rows, cols = linear_sum_assignment(cost)
    return {int(r): int(c) for r, c in zip(rows, cols) if allowed[r, c]}


def hidden_behind(
    xyz_m: Sequence[float], detections: Sequence[Detection], base: PlanarPose, params: MemoryParams = MemoryParams()
) -> bool:
    """Whether one of ``detections`` stands between ``base`` and the floor place ``xyz_m``:
    within ``occluder_half_width_m`` of the line of sight, nearer than the place by more than
    half of ``gate_m`` (an object at the place itself hides nothing). Heights are not
    compared: a place that may be hidden is not taken as shown."""
    sight = np.array([xyz_m[0] - base.x_m, xyz_m[1] - base.y_m], dtype=np.float64)
    length_m = float(np.hypot(*sight))
    if length_m <= 0.0:
        return False
    for detection in detections:
        offset = np.array([detection.xyz_m[0] - base.x_m, detection.xyz_m[1] - base.y_m], dtype=np.float64)
        along_m = float(offset @ sight) / length_m
        lateral_m = abs(float(sight[0] * offset[1] - sight[1] * offset[0])) / length_m
        if 0.0 < along_m < length_m - params.gate_m / 2 and lateral_m <= params.occluder_half_width_m:
            return True
    return False


def _relative_shapes(detections: Sequence[Detection]) -> list[float]:
    """Per detection, its shape score minus the mean over the detections of its symbol in the
    same look; 0 when it is its symbol's only one or a score is unknown."""
    by_symbol: dict[str, list[float]] = {}
    for d in detections:
        if d.shape is not None:
            by_symbol.setdefault(d.symbol, []).append(d.shape)
    result: list[float] = []
    for d in detections:
        scores = by_symbol.get(d.symbol, [])
        if d.shape is None or len(scores) < 2:
            result.append(0.0)
        else:
            result.append(d.shape - sum(scores) / len(scores))
    return result


def shape_weight(range_m: float) -> float:
    """The weight of one look's shape comparison of an object ``range_m`` away: 1 m over the
    range, at most 2 (within 0.5 m the camera hardly sees the floor)."""
    return 1.0 / max(range_m, 0.5)
