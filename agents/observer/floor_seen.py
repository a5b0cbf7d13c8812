"""Where the observer has seen the floor, so it knows where no object can stand: the pick-up
needs this because the world picks the nearest object in the gripper's cone, and the camera
cannot see that cone from the pick pose (it lies in the near blind zone, view.py). An object
nobody saw there is picked instead of the target; so the pick region must have been seen from
farther away first (activities/pick.py).

A cell of a fixed world lattice (``CELL_M``) is seen when a depth pixel hit the floor in it,
or when a ray that hit the floor farther on passed over it lower than ``CARVE_HEIGHT_M``: no
object at least that tall stands there (every object the observer picks is taller). The
floor behind an object, beyond the depth range and below the image is not seen. Pure
(numpy); world frame, metres. Hand-written free-space carving of a 2-D floor: a voxel library
(open3d, OctoMap) would build the 3-D volume this needs only one slice of.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from agents.observer.perception.frames import RgbdFrame
from agents.planning.grid import Disc

CELL_M = 0.05
CARVE_HEIGHT_M = 0.05
FLOOR_TOLERANCE_M = 0.03  # a depth point this close to z = 0 is the floor
PIXEL_STRIDE = 2
CARVE_SAMPLES = 6
_OFFSET = 1 << 24  # cell indices are shifted by this into non-negative keys
_SPAN = 1 << 25


def cell_keys(x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """The lattice keys (int64) of the cells holding the points."""
    ix = np.floor(np.asarray(x_m, dtype=np.float64) / CELL_M).astype(np.int64) + _OFFSET
    iy = np.floor(np.asarray(y_m, dtype=np.float64) / CELL_M).astype(np.int64) + _OFFSET
    return ix * _SPAN + iy


def view_cells(frame: RgbdFrame, max_range_m: float = math.inf) -> np.ndarray:
    """The sorted unique keys of the cells ``frame`` shows free (floor hits and what the rays
    to them passed over lower than CARVE_HEIGHT_M), depth readings up to ``max_range_m``."""
    k = frame.intrinsics
    depth = frame.depth_m[::PIXEL_STRIDE, ::PIXEL_STRIDE].astype(np.float64)
    v, u = np.mgrid[0 : k.height_px : PIXEL_STRIDE, 0 : k.width_px : PIXEL_STRIDE]
    valid = (depth > 0.0) & (depth <= max_range_m)
    z = depth[valid]
    optical = np.column_stack([(u[valid] - k.cx_px) * z / k.fx_px, (v[valid] - k.cy_px) * z / k.fy_px, z])
    world = optical @ frame.cam2world[:3, :3].T + frame.cam2world[:3, 3]
    floor = world[np.abs(world[:, 2]) <= FLOOR_TOLERANCE_M]
    camera = frame.cam2world[:3, 3]
    if floor.shape[0] == 0 or camera[2] <= CARVE_HEIGHT_M:
        return np.zeros(0, dtype=np.int64)
    # the ray from the camera to a floor hit is below CARVE_HEIGHT_M over the last part of its way
    t = np.linspace(1.0 - CARVE_HEIGHT_M / camera[2], 1.0, CARVE_SAMPLES)
    xs = camera[0] + np.outer(floor[:, 0] - camera[0], t)
    ys = camera[1] + np.outer(floor[:, 1] - camera[1], t)
    return np.unique(cell_keys(xs.ravel(), ys.ravel()))


@dataclass(frozen=True)
class FloorSeen:
    """The cells seen free so far (keys of cell_keys)."""

    cells: frozenset[int] = frozenset()

    @cached_property
    def _sorted(self) -> np.ndarray:
        return np.array(sorted(self.cells), dtype=np.int64)

    def with_view(self, frame: RgbdFrame, max_range_m: float = math.inf) -> FloorSeen:
        return FloorSeen(self.cells | frozenset(int(key) for key in view_cells(frame, max_range_m)))

    def seen(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Per point: its cell was seen free."""
        keys = cell_keys(x_m, y_m)
        table = self._sorted
        if table.size == 0:
            return np.zeros(keys.shape, dtype=bool)
        index = np.clip(np.searchsorted(table, keys), 0, table.size - 1)
        return table[index] == keys


OBJECT_MIN_RADIUS_M = 0.04  # the smallest object footprint that could hide in an unseen patch
SAMPLE_STEP_M = 0.05


def _cone_template(
    far_m: float,
    reach_min_m: float,
    half_angle_rad: float,
    spare_m: float,
    spare_rad: float,
    footprint_m: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(M, 2) points (along, across) on a 5 cm lattice in the pose's frame inside the cone out
    to ``far_m``, and each one's distance from the pose. The cone is widened as the pick
    planner widens it for a known object (approach.cone_spare_rad): by the bearing a centre
    ``spare_m`` off makes at that distance, plus ``spare_rad``. With ``footprint_m``, the
    points within it of the pose too (where the base stands and turns; distance -1, so that
    they count whatever the target's distance)."""
    along = np.arange(0.0, far_m + 1e-9, SAMPLE_STEP_M)
    across = np.arange(-far_m, far_m + 1e-9, SAMPLE_STEP_M)
    a, c = np.meshgrid(along, across)
    distance, bearing = np.hypot(a, c), np.arctan2(c, a)
    widen = np.arcsin(np.minimum(spare_m / np.maximum(distance, spare_m), 1.0)) + spare_rad
    keep = (distance >= reach_min_m - spare_m) & (distance <= far_m) & (np.abs(bearing) <= half_angle_rad + widen)
    points, distances = np.column_stack([a[keep], c[keep]]), distance[keep]
    if footprint_m > 0.0:
        side = np.arange(-footprint_m, footprint_m + 1e-9, SAMPLE_STEP_M)
        fa, fc = np.meshgrid(side, side)
        inside = np.hypot(fa, fc) <= footprint_m
        points = np.vstack([points, np.column_stack([fa[inside], fc[inside]])])
        distances = np.concatenate([distances, np.full(int(inside.sum()), -1.0)])
    return points, distances


def pick_region_points(
    pose: tuple[float, float, float],
    d_target_m: float,
    reach_min_m: float,
    half_angle_rad: float,
    spare_m: float,
    spare_rad: float,
    footprint_m: float = 0.0,
) -> np.ndarray:
    """(N, 2) points on a 5 cm lattice where an object's centre would be picked instead of
    the target from ``pose``: in the gripper's cone (``half_angle_rad`` widened as
    ``_cone_template`` says), from the reach band's near end to the target's distance
    (``spare_m`` added both ways); and within ``footprint_m`` of the pose, where an object
    nobody saw would be hit."""
    template, _ = _cone_template(d_target_m + spare_m, reach_min_m, half_angle_rad, spare_m, spare_rad, footprint_m)
    cos, sin = math.cos(pose[2]), math.sin(pose[2])
    a, c = template[:, 0], template[:, 1]
    return np.column_stack([pose[0] + a * cos - c * sin, pose[1] + a * sin + c * cos])


def _hidden(x: np.ndarray, y: np.ndarray, floor: FloorSeen, known: Sequence[Disc]) -> np.ndarray:
    """Per point: an object nobody saw could stand there (see unseen_places)."""
    hidden = np.ones(np.shape(x), dtype=bool)
    r = OBJECT_MIN_RADIUS_M * math.sqrt(0.5)
    for dx, dy in ((0.0, 0.0), (r, r), (r, -r), (-r, r), (-r, -r)):
        hidden &= ~floor.seen(x + dx, y + dy)
    for disc in known:
        hidden &= np.hypot(x - disc.x_m, y - disc.y_m) > disc.radius_m
    return hidden


def unseen_places(points_m: np.ndarray, floor: FloorSeen, known: Sequence[Disc]) -> np.ndarray:
    """(M, 2) of the points where an object nobody saw could stand: not inside a known
    object's disc, and no cell within OBJECT_MIN_RADIUS_M of it seen free (an object there
    would have hidden all of them)."""
    if points_m.shape[0] == 0:
        return points_m
    return points_m[_hidden(points_m[:, 0], points_m[:, 1], floor, known)]


@dataclass(frozen=True)
class ConeCheck:
    """Whether the gripper's cone from many pick poses at once holds a place where an object
    nobody saw could stand: the places are rastered once on the 5 cm lattice round ``centre``
    (``half_size_m`` each way; outside, everything counts as unseen)."""

    hidden: np.ndarray  # (ny, nx) bool on the lattice
    origin: tuple[int, int]  # lattice indices (ix, iy) of hidden[0, 0]
    template: np.ndarray  # (M, 2) along/across points of the widest cone
    template_m: np.ndarray  # (M,) their distances
    spare_m: float

    @classmethod
    def build(
        cls,
        floor: FloorSeen,
        known: Sequence[Disc],
        centre_xy_m: tuple[float, float],
        half_size_m: float,
        far_m: float,
        reach_min_m: float,
        half_angle_rad: float,
        spare_m: float,
        spare_rad: float,
        footprint_m: float = 0.0,
    ) -> ConeCheck:
        ix0 = math.floor((centre_xy_m[0] - half_size_m) / CELL_M)
        iy0 = math.floor((centre_xy_m[1] - half_size_m) / CELL_M)
        n = math.ceil(2.0 * half_size_m / CELL_M) + 1
        iy, ix = np.mgrid[0:n, 0:n]
        x, y = (ix0 + ix + 0.5) * CELL_M, (iy0 + iy + 0.5) * CELL_M
        hidden = _hidden(x, y, floor, known)
        template, distance = _cone_template(
            far_m + spare_m, reach_min_m, half_angle_rad, spare_m, spare_rad, footprint_m
        )
        return cls(hidden, (ix0, iy0), template, distance, spare_m)

    def clear(self, goals: np.ndarray, d_target_m: np.ndarray) -> np.ndarray:
        """(N,) bool: no hidden place in the cone of each goal (N, 3) out to its target's
        distance (plus the spare)."""
        goals = np.asarray(goals, dtype=np.float64).reshape(-1, 3)
        cos, sin = np.cos(goals[:, 2])[:, None], np.sin(goals[:, 2])[:, None]
        a, c = self.template[:, 0][None, :], self.template[:, 1][None, :]
        x = goals[:, 0][:, None] + a * cos - c * sin
        y = goals[:, 1][:, None] + a * sin + c * cos
        ix = np.floor(x / CELL_M).astype(np.int64) - self.origin[0]
        iy = np.floor(y / CELL_M).astype(np.int64) - self.origin[1]
        ny, nx = self.hidden.shape
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        hidden = np.where(inside, self.hidden[np.clip(iy, 0, ny - 1), np.clip(ix, 0, nx - 1)], True)
        in_cone = self.template_m[None, :] <= np.asarray(d_target_m, dtype=np.float64).reshape(-1, 1) + self.spare_m
        return ~np.any(hidden & in_cone, axis=1)
