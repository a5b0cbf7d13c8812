"""Planning grids: workspace bounds, resolution, occupancy, cell <-> metre conversion.

Every map in this package is a numpy array of shape ``(ny, nx)`` indexed ``[iy, ix]``
(row = y, column = x), so ``imshow(map, origin="lower", extent=spec.extent_m)`` draws it
the right way up. Cell ``(iy, ix)`` is the square whose centre is
``(x_min_m + (ix + 0.5) * resolution_m, y_min_m + (iy + 0.5) * resolution_m)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridSpec:
    """A rectangle of square cells: origin corner (metres), cell size (metres), cell counts."""

    x_min_m: float
    y_min_m: float
    resolution_m: float
    nx: int
    ny: int

    def __post_init__(self) -> None:
        if not (self.resolution_m > 0.0 and math.isfinite(self.resolution_m)):
            raise ValueError(f"resolution_m must be positive and finite, got {self.resolution_m}")
        if self.nx < 1 or self.ny < 1:
            raise ValueError(f"grid needs at least one cell, got nx={self.nx}, ny={self.ny}")

    @classmethod
    def from_bounds(
        cls, x_min_m: float, x_max_m: float, y_min_m: float, y_max_m: float, resolution_m: float
    ) -> GridSpec:
        """The grid covering the rectangle; the extent is rounded to whole cells."""
        if not (x_max_m > x_min_m and y_max_m > y_min_m):
            raise ValueError("bounds: x_max_m > x_min_m and y_max_m > y_min_m required")
        if resolution_m <= 0.0:
            raise ValueError(f"resolution_m must be positive, got {resolution_m}")
        nx = max(1, round((x_max_m - x_min_m) / resolution_m))
        ny = max(1, round((y_max_m - y_min_m) / resolution_m))
        return cls(x_min_m, y_min_m, resolution_m, nx, ny)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    @property
    def n_cells(self) -> int:
        return self.nx * self.ny

    @property
    def x_max_m(self) -> float:
        return self.x_min_m + self.nx * self.resolution_m

    @property
    def y_max_m(self) -> float:
        return self.y_min_m + self.ny * self.resolution_m

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(left, right, bottom, top) in metres, for matplotlib's ``imshow(extent=...)``."""
        return (self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m)

    def cell_centers_m(self) -> tuple[np.ndarray, np.ndarray]:
        """x and y of every cell centre, each of shape (ny, nx), metres."""
        xs = self.x_min_m + (np.arange(self.nx) + 0.5) * self.resolution_m
        ys = self.y_min_m + (np.arange(self.ny) + 0.5) * self.resolution_m
        x_m, y_m = np.meshgrid(xs, ys)
        return x_m, y_m

    def cell_center_m(self, iy: int, ix: int) -> tuple[float, float]:
        return (
            self.x_min_m + (ix + 0.5) * self.resolution_m,
            self.y_min_m + (iy + 0.5) * self.resolution_m,
        )

    def cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        """The (iy, ix) cell containing a point; ValueError outside the grid."""
        ix = math.floor((x_m - self.x_min_m) / self.resolution_m)
        iy = math.floor((y_m - self.y_min_m) / self.resolution_m)
        if not (0 <= ix < self.nx and 0 <= iy < self.ny):
            raise ValueError(
                f"point ({x_m:.3f}, {y_m:.3f}) m is outside the grid "
                f"x [{self.x_min_m:.3f}, {self.x_max_m:.3f}), y [{self.y_min_m:.3f}, {self.y_max_m:.3f}) m"
            )
        return iy, ix

    def cells_of(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorized cell lookup: (iy, ix, inside) arrays; iy/ix are clipped where outside."""
        ix = np.floor((np.asarray(x_m) - self.x_min_m) / self.resolution_m).astype(np.int64)
        iy = np.floor((np.asarray(y_m) - self.y_min_m) / self.resolution_m).astype(np.int64)
        inside = (ix >= 0) & (ix < self.nx) & (iy >= 0) & (iy < self.ny)
        return np.clip(iy, 0, self.ny - 1), np.clip(ix, 0, self.nx - 1), inside


@dataclass(frozen=True)
class Disc:
    """A circular obstacle footprint on the floor: centre and radius, metres."""

    x_m: float
    y_m: float
    radius_m: float


@dataclass(frozen=True)
class OccupancyGrid:
    """A grid and which cells a robot's centre may not enter (``occupied``, bool (ny, nx))."""

    spec: GridSpec
    occupied: np.ndarray

    def __post_init__(self) -> None:
        if self.occupied.shape != self.spec.shape or self.occupied.dtype != np.bool_:
            raise ValueError(
                f"occupied must be a bool array of shape {self.spec.shape}, "
                f"got {self.occupied.dtype} {self.occupied.shape}"
            )

    @property
    def free(self) -> np.ndarray:
        return ~self.occupied


def build_occupancy(
    spec: GridSpec,
    objects: Iterable[Disc] = (),
    object_inflation_m: float = 0.0,
    no_go: Iterable[Disc] = (),
) -> OccupancyGrid:
    """Occupancy for a robot treated as a point: object discs grown by ``object_inflation_m``
    (the robot's radius plus a safety margin) and ``no_go`` discs (e.g. a buffer around the
    other agent) taken as they are. A cell is occupied when its centre lies inside a disc.
    """
    if object_inflation_m < 0.0:
        raise ValueError(f"object_inflation_m must be >= 0, got {object_inflation_m}")
    x_m, y_m = spec.cell_centers_m()
    occupied = np.zeros(spec.shape, dtype=bool)
    for disc, grow_m in [(d, object_inflation_m) for d in objects] + [(d, 0.0) for d in no_go]:
        radius_m = disc.radius_m + grow_m
        occupied |= (x_m - disc.x_m) ** 2 + (y_m - disc.y_m) ** 2 <= radius_m**2
    return OccupancyGrid(spec, occupied)


def free_start(
    grid: OccupancyGrid,
    start: Sequence[float],
    radius_m: float = 0.25,
    objects: Sequence[Disc] = (),
    keep_own: bool = True,
) -> OccupancyGrid:
    """The grid with the cells within ``radius_m`` of the start (x, y[, yaw], metres) freed:
    the robot stands there, so it is not inside an obstacle (a noisy cloud or pose, or an object met in the blind zone,
    can put the start inside an inflated disc) and must be able to leave. With ``objects``
    (the discs the grid was grown from), only the cells at least as far from all of them as
    the start is are freed (beyond its own cell): the way out, never a goal nearer to what it
    stands next to, where turning sweeps the base's corners into it (measured: after a
    contact the next plan ended 0.23 m from the start, closer to the object, and every turn
    there was blocked). Both agents plan with it (the observer's drives, the gesturer's search:
    clutter seed 94, backed 0.2 m from a bump, the GA still stood inside the contact's grown
    disc and turned on the spot 20 times while the car stood 0.3 m away). ``keep_own`` False:
    the cells within a cell width of the start are held to that rule too (the lattice
    planner frees the start cell itself). The cells freed may lie in another object's grown
    disc, no nearer to it than the start is to its nearest object."""
    x_m, y_m = grid.spec.cell_centers_m()
    near = np.hypot(x_m - start[0], y_m - start[1]) <= max(radius_m, grid.spec.resolution_m)
    if objects:

        def clearance(x: np.ndarray, y: np.ndarray) -> np.ndarray:
            return np.min([np.hypot(x - d.x_m, y - d.y_m) - d.radius_m for d in objects], axis=0)

        own = (np.hypot(x_m - start[0], y_m - start[1]) <= grid.spec.resolution_m) & keep_own
        here = clearance(np.array([float(start[0])]), np.array([float(start[1])]))[0]
        near &= own | (clearance(x_m, y_m) >= here)
    return OccupancyGrid(grid.spec, grid.occupied & ~near)
