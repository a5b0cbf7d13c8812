"""The obstacles the GA cannot recognise but has seen (issue 14, item 4): discs on the floor
from its camera's floor views (agents/gesturer/perception/floor_obstacles.py), kept for the
session beside what it bumped into, and dropped when a later look shows the floor free there
(the experimenter may move things between tasks; the other robot moves).

Pure. Metres, world frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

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
