"""Where to look from to compare a symbol's rival places side by side, near.

A look-alike (an object coloured like a known one) clears the class's detector like the object
itself, so the memory may hold several places of one symbol (agents/gesturer/memory.py).
Which of them is the symbol is the detector's shape evidence, and that is weak from afar: in
similar-colour seed 34 (sixth pass) the car 2.7 m away scored -0.05 and a red cylinder +0.01,
and the GA pointed at the cylinder; from 1.2 m (the cylinder 1.6 m) the car scored +0.55,
the cylinder -0.21. And a look compares only the places it shows together. So, before it
plans where to point from, the GA looks once from the reachable pose nearest in time whose
view holds every rival place within the field of view (less a margin), between the floor's
near limit and ``max_range_m``, with nothing it knows standing in the line of sight; the
class's detection in that look is the symbol (the policy's choice after any look).

Pure: numpy and the planning library. Metres, radians, seconds, world frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agents.gesturer.search import SearchMap, SearchMove, drivable
from agents.planning.grid import Disc
from agents.planning.lattice import STAY_INDEX, MotionParams, motion_field, path_waypoints, wrap_angle_rad
from protocol.messages.geometry import PlanarPose


@dataclass(frozen=True)
class RivalViewParams:
    """``max_range_m``: the farthest a rival may lie from the base centre in the comparing
    look (within the search's sure range); ``near_margin_m``: how far beyond the floor's near
    limit the nearest one must lie (its foot in the image, not at the edge);
    ``fov_margin_rad``: how far inside the field of view each must be (its box whole, not cut
    by the image border); ``sight_half_width_m``: an object this near the line of sight, in
    front of a rival, hides it; ``max_rivals``: at most this many places are compared (the
    likeliest); ``preferred_range_m``: the farthest a rival may lie in the second comparing
    look, after one that could not tell the two likeliest apart (measured on 240 renders of
    similar-colour layouts with the target in view, the class's detection landed on a
    look-alike in 6 % of the views from under 1.2 m and in 16 % from 1.2 to 1.8 m)."""

    max_range_m: float = 1.6
    preferred_range_m: float = 1.2
    near_margin_m: float = 0.3
    fov_margin_rad: float = 0.1
    sight_half_width_m: float = 0.12
    max_rivals: int = 3

    def __post_init__(self) -> None:
        if (
            self.max_range_m <= 0.0
            or not 0.0 < self.preferred_range_m <= self.max_range_m
            or self.near_margin_m < 0.0
            or self.fov_margin_rad < 0.0
        ):
            raise ValueError(
                "RivalViewParams: 0 < preferred_range_m <= max_range_m, near_margin_m >= 0 and "
                "fov_margin_rad >= 0 required"
            )
        if self.max_rivals < 2:
            raise ValueError("RivalViewParams: max_rivals >= 2 (a comparison needs two places)")


def shows_all(
    base_xy_m: tuple[float, float],
    yaw_rad: float,
    rivals_xy_m: Sequence[tuple[float, float]],
    hfov_rad: float,
    near_m: float,
    params: RivalViewParams,
) -> bool:
    """Whether a look from ``base_xy_m`` facing ``yaw_rad`` holds every rival place within the
    range band and the field of view less its margin (what hides them is not checked)."""
    half_rad = 0.5 * hfov_rad - params.fov_margin_rad
    for x_m, y_m in rivals_xy_m:
        dx, dy = x_m - base_xy_m[0], y_m - base_xy_m[1]
        range_m = math.hypot(dx, dy)
        if not near_m + params.near_margin_m <= range_m <= params.max_range_m:
            return False
        if abs(math.remainder(math.atan2(dy, dx) - yaw_rad, math.tau)) > half_rad:
            return False
    return True


def rival_view(
    rivals_xy_m: Sequence[tuple[float, float]],
    search_map: SearchMap,
    base: PlanarPose,
    hfov_rad: float,
    near_m: float,
    motion: MotionParams,
    obstacles: Sequence[Disc] = (),
    params: RivalViewParams = RivalViewParams(),
) -> SearchMove | None:
    """The reachable pose, soonest reached, from which one look shows every place of
    ``rivals_xy_m`` (``shows_all``, facing their mean) with no disc of ``obstacles`` other than
    at a rival place standing in a line of sight; None when there is none (places too far
    apart for one view, or no such pose reachable). ``near_m``: the floor's near limit of the
    camera from the base centre (m); ``obstacles``: what the base must keep off (the objects
    seen, rivals included, bumps, other robots)."""
    if len(rivals_xy_m) < 2:
        return None
    spec = search_map.spec
    try:
        field = motion_field(drivable(search_map, obstacles, base), (base.x_m, base.y_m, base.yaw_rad), motion)
    except ValueError:
        return None
    ny, nx = spec.shape
    cy, cx = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    x_m = spec.x_min_m + (cx + 0.5) * spec.resolution_m
    y_m = spec.y_min_m + (cy + 0.5) * spec.resolution_m
    rivals = np.asarray(rivals_xy_m, dtype=np.float64).reshape(-1, 2)
    mean_x, mean_y = (float(v) for v in rivals.mean(axis=0))
    yaw = np.arctan2(mean_y - y_m, mean_x - x_m)
    ok = field.reachable()
    half_rad = 0.5 * hfov_rad - params.fov_margin_rad
    for rx, ry in rivals:
        range_m = np.hypot(rx - x_m, ry - y_m)
        ok &= (range_m >= near_m + params.near_margin_m) & (range_m <= params.max_range_m)
        ok &= np.abs(wrap_angle_rad(np.arctan2(ry - y_m, rx - x_m) - yaw)) <= half_rad
        ok &= ~_hidden(x_m, y_m, (float(rx), float(ry)), obstacles, rivals, params.sight_half_width_m)
    if not ok.any():
        return None
    t_motion, t_turn, heading = field.best_arrival(yaw)
    t_s = np.where(ok, t_motion + t_turn, np.inf)
    iy, ix = np.unravel_index(int(np.argmin(t_s)), t_s.shape)
    cell_yaw = float(yaw[iy, ix])
    if int(heading[iy, ix]) == STAY_INDEX:
        return SearchMove((), cell_yaw, 0.0, float(t_s[iy, ix]))
    path = field.path_to(int(iy), int(ix), int(heading[iy, ix]), cell_yaw)
    return SearchMove(tuple(path_waypoints(path)), cell_yaw, 0.0, float(t_s[iy, ix]))


def _hidden(
    x_m: np.ndarray,
    y_m: np.ndarray,
    rival_xy_m: tuple[float, float],
    obstacles: Sequence[Disc],
    rivals: np.ndarray,
    half_width_m: float,
) -> np.ndarray:
    """Per cell, whether a disc of ``obstacles`` (not one at a rival place) stands within
    ``half_width_m`` plus its radius of the line of sight from the cell to ``rival_xy_m``,
    in front of it."""
    hidden = np.zeros(np.shape(x_m), dtype=bool)
    sx, sy = rival_xy_m[0] - x_m, rival_xy_m[1] - y_m
    length_m = np.maximum(np.hypot(sx, sy), 1e-9)
    for disc in obstacles:
        if float(np.min(np.hypot(rivals[:, 0] - disc.x_m, rivals[:, 1] - disc.y_m))) <= 0.1:
            continue  # the rival itself, or what stands at its place
        ox, oy = disc.x_m - x_m, disc.y_m - y_m
        along_m = (ox * sx + oy * sy) / length_m
        lateral_m = np.abs(sx * oy - sy * ox) / length_m
        hidden |= (along_m > 0.0) & (along_m < length_m - 0.1) & (lateral_m <= half_width_m + disc.radius_m)
    return hidden
