"""Object-model calibration: bin count and threshold theta from measured distances, and the
re-identification precision and recall from new viewpoints (paper Sec. VI-B-2, eq 14).

The OA is put at seeded poses around the demo scenario's objects under seeded lighting
(direction, ambient and diffuse strength, and a light colour from warm to cool white, which
chromaticity is not invariant to), renders its RGB-D camera, and segments with the
observer's own perception. Truth is used only to name the clusters (nearest true object
within 12 cm), so that same-object and different-object histogram distances can be told
apart. The bin count is the one whose best threshold separates the two distributions with
the smallest balanced error (ties: the widest margin, the ratio of the 5th percentile of
different-object distances to the 95th percentile of same-object ones); theta is that
threshold.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from agents.observer.perception.object_model import ObjectModel, histogram_distance, rg_histogram
from agents.observer.perception.params import ObjectModelParams, PerceptionParams
from agents.observer.perception.segmentation import Cluster

BIN_CHOICES: tuple[int, ...] = (4, 6, 8, 12, 16, 24, 32)
NAMING_RADIUS_M = 0.12
MIN_VIEW_POINTS = 20


@dataclass(frozen=True)
class LabelledFrame:
    """One rendered view: its object clusters, each with the true symbol (None: no object)."""

    view: int
    clusters: tuple[Cluster, ...]
    symbols: tuple[str | None, ...]
    visible: frozenset[str]


def render_views(
    scenario_path: str, seed: int, count: int, size_px: tuple[int, int] = (320, 240), progress: bool = True
) -> list[LabelledFrame]:
    """``count`` labelled frames of the scenario's objects from seeded OA poses and lights."""
    from agents.observer.perception.pipeline import perceive
    from lab.observer_calibration.sim_access import positioning_pose, to_rgbd_frame
    from world_sim.scenario import load_scenario
    from world_sim.sim import World

    params = PerceptionParams()
    rng = np.random.default_rng([seed, 41])
    frames: list[LabelledFrame] = []
    with World.from_scenario(load_scenario(scenario_path), seed=seed) as world:
        oa = world.observer_id
        symbols = world.object_symbols
        base_light = world.lighting
        ws = world.scenario.workspace
        view = 0
        while len(frames) < count:
            focus = world.object_centroid_world(symbols[int(rng.integers(len(symbols)))])
            bearing = rng.uniform(-math.pi, math.pi)
            distance = rng.uniform(1.0, 2.0)
            x, y = focus[0] + distance * math.cos(bearing), focus[1] + distance * math.sin(bearing)
            if not (ws.x_min_m + 0.3 < x < ws.x_max_m - 0.3 and ws.y_min_m + 0.3 < y < ws.y_max_m - 0.3):
                continue
            heading = math.atan2(focus[1] - y, focus[0] - x) + rng.uniform(-0.2, 0.2)
            world.set_robot_pose(oa, x, y, heading, check=False)
            light = rng.normal(size=3) * [1.0, 1.0, 0.3] + [0.0, 0.0, 1.0]
            world.set_lighting(
                base_light,
                direction=tuple(float(v) for v in light),
                ambient=float(rng.uniform(0.35, 0.8)),
                diffuse=float(rng.uniform(0.3, 0.7)),
                # Warm to cool white light: what chromaticity is not invariant to.
                color_rgb=tuple(float(v) for v in rng.uniform(0.85, 1.0, 3)),
            )
            world.step()
            frame = to_rgbd_frame(world.render(oa, *size_px))
            segmentation = perceive(frame, positioning_pose(world, world.gesturer_id), params, rng)
            truth = np.array([world.object_centroid_world(s) for s in symbols])
            clusters, names = [], []
            for cluster in segmentation.objects:
                if cluster.point_count < MIN_VIEW_POINTS:
                    continue
                gaps = np.linalg.norm(truth[:, :2] - cluster.centroid_m[:2], axis=1)
                nearest = int(np.argmin(gaps))
                clusters.append(cluster)
                names.append(symbols[nearest] if gaps[nearest] < NAMING_RADIUS_M else None)
            frames.append(LabelledFrame(view, tuple(clusters), tuple(names), frozenset(n for n in names if n)))
            view += 1
            if progress and len(frames) % 20 == 0:
                print(f"  object views: {len(frames)}/{count}", file=sys.stderr, flush=True)
    return frames


@dataclass(frozen=True)
class DistanceStudy:
    """Same-object and different-object L2 distances per bin count, and the best threshold."""

    bins: int
    same: np.ndarray
    different: np.ndarray
    threshold: float
    balanced_error: float

    @property
    def margin_ratio(self) -> float:
        """5th percentile of different-object over 95th percentile of same-object distances."""
        return float(np.percentile(self.different, 5) / max(np.percentile(self.same, 95), 1e-9))


def pair_distances(frames: list[LabelledFrame], bins: int, min_intensity: float) -> tuple[np.ndarray, np.ndarray]:
    """Distances between histograms of named clusters from different frames, split into
    same-object and different-object pairs."""
    entries = [
        (f.view, name, rg_histogram(c.rgb, bins, min_intensity))
        for f in frames
        for c, name in zip(f.clusters, f.symbols)
        if name is not None
    ]
    same, different = [], []
    for i in range(len(entries)):
        for j in range(i + 1, len(entries)):
            if entries[i][0] == entries[j][0]:
                continue
            distance = histogram_distance(entries[i][2], entries[j][2])
            (same if entries[i][1] == entries[j][1] else different).append(distance)
    return np.array(same), np.array(different)


def best_threshold(same: np.ndarray, different: np.ndarray) -> tuple[float, float]:
    """(threshold, balanced error) minimizing (miss rate + false-match rate) / 2; among equal
    errors the midpoint of the widest gap."""
    candidates = np.unique(np.concatenate([same, different]))
    mids = np.concatenate([[candidates[0] - 1e-6], 0.5 * (candidates[1:] + candidates[:-1]), [candidates[-1] + 1e-6]])
    same_sorted, different_sorted = np.sort(same), np.sort(different)
    miss = 1.0 - np.searchsorted(same_sorted, mids, side="right") / len(same)
    false_match = np.searchsorted(different_sorted, mids, side="right") / len(different)
    error = 0.5 * (miss + false_match)
    best = np.flatnonzero(error <= error.min() + 1e-12)
    # Several equal thresholds form runs; take the middle of the longest-spanning run.
    return float(0.5 * (mids[best[0]] + mids[best[-1]])), float(error.min())


def study_bins(frames: list[LabelledFrame], min_intensity: float = 0.05) -> list[DistanceStudy]:
    studies = []
    for bins in BIN_CHOICES:
        same, different = pair_distances(frames, bins, min_intensity)
        threshold, error = best_threshold(same, different)
        studies.append(DistanceStudy(bins, same, different, threshold, error))
    return studies


def choose_params(studies: list[DistanceStudy], min_intensity: float = 0.05) -> ObjectModelParams:
    """The bin count with the smallest balanced error (ties: widest margin), its threshold."""
    best = min(studies, key=lambda s: (round(s.balanced_error, 4), -s.margin_ratio, s.bins))
    return ObjectModelParams(bins=best.bins, theta=round(best.threshold, 4), min_intensity=min_intensity)


@dataclass(frozen=True)
class ReidScore:
    precision: float
    recall: float
    true_positive: int
    false_positive: int
    missed: int
    queries: int


def reid_score(
    model_frames: list[LabelledFrame], test_frames: list[LabelledFrame], params: PerceptionParams
) -> ReidScore:
    """Each symbol's model is its histogram in the first model frame that shows it; in every
    test frame that shows the symbol, the observer looks for it by that model alone. A found
    cluster that is the symbol's is a true positive, another's a false positive, none a miss.
    A query for a symbol the frame does not show counts a false positive if anything matches."""
    from agents.observer.perception.pipeline import match_objects

    model_params = params.object_model
    models: dict[str, ObjectModel] = {}
    for frame in model_frames:
        for cluster, name in zip(frame.clusters, frame.symbols):
            if name is not None and name not in models:
                models[name] = ObjectModel(
                    name, rg_histogram(cluster.rgb, model_params.bins, model_params.min_intensity)
                )
    tp = fp = missed = queries = 0
    for frame in test_frames:
        for symbol, model in models.items():
            queries += 1
            search = match_objects(frame.clusters, [model], params)
            shown = symbol in frame.visible
            if search.found and search.index is not None:
                if frame.symbols[search.index] == symbol:
                    tp += 1
                else:
                    fp += 1
                    missed += int(shown)
            elif shown:
                missed += 1
    precision = tp / (tp + fp) if tp + fp else float("nan")
    recall = tp / (tp + missed) if tp + missed else float("nan")
    return ReidScore(precision, recall, tp, fp, missed, queries)
