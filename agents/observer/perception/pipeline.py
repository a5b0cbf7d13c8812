"""The observer's perception steps, end to end, as the node and the experiments call them.

- `perceive`: one frame to its segmentation (cloud, floor, objects, GA body).
- `observe_gesture`: frames from before and during a gesture to the pointed object and its
  colour model, or the reason there is none (no gesture seen, ambiguous, target not in view),
  the reasons ObservationResult carries.
- `find_object_by_models`: one frame and a symbol's models to the matching object, for tasks
  after anchoring (paper Fig. 11).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from agents.observer.perception.cloud import frame_to_cloud
from agents.observer.perception.floor import FloorPlane
from agents.observer.perception.frames import RgbdFrame
from agents.observer.perception.gesture import GestureDetection, GestureReference, PointingRay, detect_pointing
from agents.observer.perception.object_model import ModelMatch, ObjectModel, match_histogram, rg_histogram
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.segmentation import Cluster, Segmentation, segment_scene
from agents.observer.perception.selection import AmbiguityReason, Selection, not_set_aside, select_pointed
from protocol.messages.geometry import PlanarPose


class ObservationOutcome(str, Enum):
    SUCCESS = "success"
    NO_GESTURE_SEEN = "no_gesture_seen"
    AMBIGUOUS = "ambiguous"
    TARGET_NOT_IN_VIEW = "target_not_in_view"


@dataclass(frozen=True)
class GestureObservation:
    """What one gesture gave. ``detection`` is from the during-frame with the most confident
    arm (or the last frame when none saw it); ``objects`` are that frame's candidates and
    ``selection`` indexes into them. ``target`` and ``histogram`` are set on success only.
    ``large``: that frame's clusters too large to be objects (Segmentation.large)."""

    outcome: ObservationOutcome
    detection: GestureDetection
    selection: Selection | None
    objects: tuple[Cluster, ...]
    target: Cluster | None
    histogram: np.ndarray | None
    frames_seen: int
    frames_total: int
    large: tuple[Cluster, ...] = ()


def perceive(
    frame: RgbdFrame,
    ga_pose: PlanarPose | None,
    params: PerceptionParams,
    rng: np.random.Generator,
    floor_prior: FloorPlane | None = None,
) -> Segmentation:
    """One frame to its segmentation."""
    stride = params.stride_px(frame.intrinsics.width_px)
    cloud = frame_to_cloud(frame, params.min_range_m, params.max_range_m, stride)
    return segment_scene(cloud, ga_pose, params.segmentation, rng, floor_prior, frame)


def gesture_reference(
    frames_before: Sequence[RgbdFrame], ga_pose: PlanarPose, params: PerceptionParams, rng: np.random.Generator
) -> GestureReference:
    """The reference cloud from frames taken after GestureStart and before the arm moved."""
    if not frames_before:
        raise ValueError("observe_gesture: need at least one frame from before the gesture")
    segmentations = [perceive(frame, ga_pose, params, rng) for frame in frames_before]
    return GestureReference.from_frames(list(frames_before), segmentations)


def observe_frame(
    reference: GestureReference,
    frame: RgbdFrame,
    ga_pose: PlanarPose,
    params: PerceptionParams,
    rng: np.random.Generator,
) -> tuple[Segmentation, GestureDetection]:
    """One during-gesture frame: its segmentation and the arm found in it (the per-frame cost
    that `anchoring bench perception` measures)."""
    segmentation = perceive(frame, ga_pose, params, rng)
    return segmentation, detect_pointing(reference, segmentation, ga_pose, params.gesture, frame.stamp_ns)


def observe_gesture(
    frames_before: Sequence[RgbdFrame],
    frames_during: Sequence[RgbdFrame],
    ga_pose: PlanarPose,
    params: PerceptionParams,
    rng: np.random.Generator,
    set_aside_xy_m: Sequence[tuple[float, float]] = (),
) -> GestureObservation:
    """The whole gesture observation: reference, arm per frame, pointed object, its model.
    ``set_aside_xy_m``: places (world x, y, metres) of objects known not to be the target,
    which are candidates the selection passes over (selection.not_set_aside)."""
    if not frames_during:
        raise ValueError("observe_gesture: need at least one frame taken during the gesture")
    reference = gesture_reference(frames_before, ga_pose, params, rng)
    results = [observe_frame(reference, frame, ga_pose, params, rng) for frame in frames_during]
    seen = [pair for pair in results if pair[1].seen]
    if not seen:
        segmentation, detection = results[-1]
        return GestureObservation(
            ObservationOutcome.NO_GESTURE_SEEN,
            detection,
            None,
            segmentation.objects,
            None,
            None,
            0,
            len(results),
            segmentation.large,
        )
    segmentation, detection = max(seen, key=lambda pair: pair[1].confidence)
    selected = _select(detection, segmentation.objects, params, len(seen), len(results), set_aside_xy_m)
    return replace(selected, large=segmentation.large)


def look_along_ray(
    observation: GestureObservation,
    frame: RgbdFrame,
    ga_pose: PlanarPose | None,
    params: PerceptionParams,
    rng: np.random.Generator,
    set_aside_xy_m: Sequence[tuple[float, float]] = (),
) -> GestureObservation:
    """A second look for the pointed object, once the observer has turned towards where the
    ray it measured meets the floor: the ray stays (world frame, the arm need not be in
    view any more), the candidates are this frame's. For a gesture whose target lay outside
    the first view (``TARGET_NOT_IN_VIEW``)."""
    if observation.detection.ray is None:
        raise ValueError("look_along_ray: the observation has no pointing ray")
    segmentation = perceive(frame, ga_pose, params, rng)
    selected = _select(
        observation.detection,
        segmentation.objects,
        params,
        observation.frames_seen,
        observation.frames_total,
        set_aside_xy_m,
    )
    return replace(selected, large=segmentation.large)


def ray_floor_point(ray: PointingRay, max_distance_m: float = 4.0) -> np.ndarray | None:
    """Where the pointing ray meets the floor (z = 0), metres, world frame; None when it
    points level or up, or meets the floor farther than ``max_distance_m``."""
    if ray.direction[2] >= -1e-6:
        return None
    t_m = -ray.origin_m[2] / ray.direction[2]
    return None if t_m > max_distance_m else ray.origin_m + t_m * ray.direction


def _select(
    detection,
    objects,
    params: PerceptionParams,
    frames_seen: int,
    frames_total: int,
    set_aside_xy_m: Sequence[tuple[float, float]] = (),
) -> GestureObservation:
    centroids = np.array([c.centroid_m for c in objects]).reshape(-1, 3)
    eligible = not_set_aside(centroids, set_aside_xy_m, params.selection.set_aside_radius_m)
    selection = select_pointed(detection.ray, centroids, params.selection, eligible)
    if not selection.selected:
        outcome = (
            ObservationOutcome.AMBIGUOUS
            if selection.reason is AmbiguityReason.LOW_PROBABILITY
            else ObservationOutcome.TARGET_NOT_IN_VIEW
        )
        return GestureObservation(outcome, detection, selection, objects, None, None, frames_seen, frames_total)
    target = objects[selection.index]
    model = params.object_model
    histogram = rg_histogram(target.rgb, model.bins, model.min_intensity)
    return GestureObservation(
        ObservationOutcome.SUCCESS, detection, selection, objects, target, histogram, frames_seen, frames_total
    )


@dataclass(frozen=True)
class ObjectSearch:
    """Result of looking for a symbol by its models in one frame: ``index`` into ``objects``
    of the best-matching candidate when it is within theta, else None; ``matches`` per object;
    ``large`` the frame's clusters too large to be objects (Segmentation.large)."""

    found: bool
    index: int | None
    target: Cluster | None
    matches: tuple[ModelMatch, ...]
    objects: tuple[Cluster, ...]
    large: tuple[Cluster, ...] = ()


def find_object_by_models(
    frame: RgbdFrame,
    models: Sequence[ObjectModel],
    ga_pose: PlanarPose | None,
    params: PerceptionParams,
    rng: np.random.Generator,
    set_aside_xy_m: Sequence[tuple[float, float]] = (),
) -> ObjectSearch:
    """Segment the frame and match every object candidate against ``models`` (one symbol's),
    passing over the set-aside places (as ``observe_gesture``)."""
    segmentation = perceive(frame, ga_pose, params, rng)
    return replace(match_objects(segmentation.objects, models, params, set_aside_xy_m), large=segmentation.large)


def match_objects(
    objects: Sequence[Cluster],
    models: Sequence[ObjectModel],
    params: PerceptionParams,
    set_aside_xy_m: Sequence[tuple[float, float]] = (),
) -> ObjectSearch:
    """The candidate nearest to any of ``models``, when within theta; a set-aside one is
    matched (and reported) but never the target."""
    model = params.object_model
    matches = tuple(
        match_histogram(rg_histogram(c.rgb, model.bins, model.min_intensity), models, model.theta) for c in objects
    )
    centroids = np.array([c.centroid_m for c in objects]).reshape(-1, 3)
    eligible = not_set_aside(centroids, set_aside_xy_m, params.selection.set_aside_radius_m)
    if not matches or not eligible.any():
        return ObjectSearch(False, None, None, matches, tuple(objects))
    best = int(np.argmin([m.distance if ok else np.inf for m, ok in zip(matches, eligible, strict=True)]))
    if not matches[best].matched:
        return ObjectSearch(False, None, None, matches, tuple(objects))
    return ObjectSearch(True, best, objects[best], matches, tuple(objects))
