"""The obstacles the GA cannot recognise but has seen (issue 14, item 4): discs on the floor
from its camera's floor views (agents/gesturer/perception/floor_obstacles.py), kept for the
session beside what it bumped into, and dropped when a later look shows the floor free there
(the experimenter may move things between tasks; the other robot moves). The object-sized
ones are also what an observer may take for the target: the pointing planner counts them
(``unknown_objects``).

Pure (numpy, scipy). Metres, world frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import cdist, pdist

from agents.gesturer.perception.floor_obstacles import FloorView
from agents.planning.grid import Disc


@dataclass(frozen=True)
class SeenObstacleParams:
    """``radius_m``: the disc given to each bottom point, centred ``depth_m`` behind it (the
    camera sees a thing's near face only; a thing nearer than the camera sees the floor gets
    its disc on the nearest floor in view, not behind it); ``spacing_m``: points nearer than
    this to a disc already made from the same look add nothing; ``max_discs``: how many are
    kept, the newest (a bound on the planners' work; the oldest are dropped first)."""

    radius_m: float = 0.08
    depth_m: float = 0.05
    spacing_m: float = 0.08
    max_discs: int = 400

    def __post_init__(self) -> None:
        if self.radius_m <= 0 or self.depth_m < 0 or self.spacing_m < 0 or self.max_discs < 1:
            raise ValueError("radius_m must be positive, depth_m and spacing_m not negative, max_discs at least 1")


def obstacles_after_look(
    obstacles: tuple[Disc, ...],
    floor: FloorView,
    inside_map: Callable[[float, float], bool],
    robots: Sequence[Disc],
    params: SeenObstacleParams,
) -> tuple[tuple[Disc, ...], int, int]:
    """The seen obstacles after one look: those it shows free dropped, its own added (inside
    the map, off the other robots, which are planned round as robots). Returns the obstacles,
    how many were added and how many dropped."""
    origin = floor.cam2world[:3, 3]
    fresh: list[Disc] = []
    for (x_m, y_m), under_view in zip(floor.points_xy_m, floor.under_view):
        if not inside_map(float(x_m), float(y_m)):
            continue
        if any(math.dist((x_m, y_m), (r.x_m, r.y_m)) <= r.radius_m for r in robots):
            continue
        away = math.atan2(y_m - origin[1], x_m - origin[0])
        depth_m = 0.0 if under_view else params.depth_m
        disc = Disc(float(x_m + depth_m * math.cos(away)), float(y_m + depth_m * math.sin(away)), params.radius_m)
        if all(math.dist((disc.x_m, disc.y_m), (d.x_m, d.y_m)) >= params.spacing_m for d in fresh):
            fresh.append(disc)
    shown_free = [floor.shows_free(d.x_m, d.y_m) for d in obstacles]
    kept = [
        d
        for d, free in zip(obstacles, shown_free)
        if not free and all(math.dist((d.x_m, d.y_m), (f.x_m, f.y_m)) >= params.spacing_m for f in fresh)
    ]
    dropped = sum(shown_free)
    merged = (*kept, *fresh)[-params.max_discs :]
    return tuple(merged), len(fresh), dropped


@dataclass(frozen=True)
class UnknownObjectParams:
    """When the things the GA cannot recognise count as objects an observer may take for the
    target (the pointing planner's distractors, eq 3). The camera's obstacle discs are
    grouped by single linkage at ``link_m`` (a little above the discs' 0.08 m spacing, so the
    bottom points of one thing join; below the gap between the near faces of two objects
    0.22 m apart). A group whose disc centres lie within ``max_extent_m`` of each other is
    object-sized (the known objects' footprints are at most 0.2 m; a wall or a robot seen
    whole is larger). A group with a disc within ``known_clear_m`` of an object the GA
    detected is that object, counted already: its discs lie round its near face, and its
    detection may be 0.1 m off. In similar-colour seed 54 an undetected brown cylinder stood
    0.12 m off the ray to the teddy, and the observer found all 9 gestures ambiguous.

    Not told apart: a wall whose middle a detected object hides leaves two short groups
    beside it, and they count as objects (the observer, seeing the whole wall, does not take
    it for one)."""

    link_m: float = 0.1
    max_extent_m: float = 0.3
    known_clear_m: float = 0.15

    def __post_init__(self) -> None:
        if self.link_m <= 0 or self.max_extent_m < 0 or self.known_clear_m < 0:
            raise ValueError("link_m must be positive, max_extent_m and known_clear_m not negative")


def unknown_objects(seen: Sequence[Disc], known_xyz_m: np.ndarray, params: UnknownObjectParams) -> np.ndarray:
    """(k, 3) centres of the object-sized groups of the camera's obstacle discs ``seen`` that
    lie clear of every known object ((n, 3) centroids); metres. Each is at the median height
    of the known ones (an object's centroid height is unknown without a model; the known
    objects are the room's kind)."""
    known = np.asarray(known_xyz_m, dtype=float).reshape(-1, 3)
    if not seen:
        return np.zeros((0, 3))
    centres = np.array([(d.x_m, d.y_m) for d in seen], dtype=float)
    if len(centres) == 1:
        labels = np.ones(1, dtype=int)
    else:
        labels = fcluster(linkage(centres, method="single"), t=params.link_m, criterion="distance")
    height_m = float(np.median(known[:, 2])) if len(known) else 0.0
    found: list[tuple[float, float, float]] = []
    for label in np.unique(labels):
        group = centres[labels == label]
        if len(group) > 1 and pdist(group).max() > params.max_extent_m:
            continue
        if len(known) and cdist(group, known[:, :2]).min() <= params.known_clear_m:
            continue
        x_m, y_m = group.mean(axis=0)
        found.append((float(x_m), float(y_m), height_m))
    return np.array(found, dtype=float).reshape(-1, 3)
