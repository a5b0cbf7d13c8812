"""Seeded placement of objects and robots on the floor, by rejection among bounding circles.

The scenario validator (world_sim/scenario.py) models every footprint as its bounding circle;
the placer does the same, with a clearance on top so that generated layouts are not just
valid but comfortably so. Metres and radians, world frame. Hand-written rejection sampling:
a few discs in a rectangle need no library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lab.families.catalog import ObjectKind

OBJECT_CLEARANCE_M = 0.04  # between two objects' bounding circles
ROBOT_CLEARANCE_M = 0.10  # between a robot's footprint and an object or the other robot
WALL_CLEARANCE_M = 0.05  # between any footprint and the workspace edge


class PlacementFailed(RuntimeError):
    """No free place found for a disc within the tries allowed (the caller draws again)."""


@dataclass(frozen=True)
class Placed:
    kind: ObjectKind
    x_m: float
    y_m: float
    yaw_rad: float


@dataclass
class Placer:
    """Discs placed so far in ``bounds`` (x_min, x_max, y_min, y_max); ``rng`` draws positions."""

    rng: np.random.Generator
    bounds: tuple[float, float, float, float]
    objects: list[Placed] = field(default_factory=list)
    robots: list[tuple[float, float, float]] = field(default_factory=list)  # (x, y, radius)

    def _clear(self, x: float, y: float, radius: float, object_gap: float, robot_gap: float) -> bool:
        x0, x1, y0, y1 = self.bounds
        edge = radius + WALL_CLEARANCE_M
        if not (x0 + edge <= x <= x1 - edge and y0 + edge <= y <= y1 - edge):
            return False
        if any(math.hypot(x - o.x_m, y - o.y_m) < radius + o.kind.radius_m + object_gap for o in self.objects):
            return False
        return all(math.hypot(x - rx, y - ry) >= radius + rr + robot_gap for rx, ry, rr in self.robots)

    def free(self, x: float, y: float, radius: float, gap: float = ROBOT_CLEARANCE_M) -> bool:
        """Whether a disc there clears every object and robot by ``gap`` and the walls."""
        return self._clear(x, y, radius, gap, gap)

    def place_object(
        self,
        kind: ObjectKind,
        sample_xy,
        yaw_rad: float | None = None,
        tries: int = 300,
    ) -> Placed:
        """Put ``kind`` at the first ``sample_xy(rng)`` position that is clear (uniform yaw
        unless given); PlacementFailed after ``tries``."""
        for _ in range(tries):
            x, y = sample_xy(self.rng)
            if self._clear(x, y, kind.radius_m, OBJECT_CLEARANCE_M, ROBOT_CLEARANCE_M):
                yaw = float(self.rng.uniform(-math.pi, math.pi)) if yaw_rad is None else yaw_rad
                placed = Placed(kind, float(x), float(y), yaw)
                self.objects.append(placed)
                return placed
        raise PlacementFailed(f"no place for {kind.symbol}")

    def place_robot(self, radius_m: float, sample_xy, tries: int = 300) -> tuple[float, float]:
        """A robot's start position clear of objects and robots by ROBOT_CLEARANCE_M."""
        for _ in range(tries):
            x, y = sample_xy(self.rng)
            if self._clear(x, y, radius_m, ROBOT_CLEARANCE_M, 2.0 * ROBOT_CLEARANCE_M):
                self.robots.append((float(x), float(y), radius_m))
                return float(x), float(y)
        raise PlacementFailed("no place for a robot")


def in_rect(x0: float, x1: float, y0: float, y1: float):
    """A sampler of uniform positions in a rectangle."""
    return lambda rng: (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))


def in_disc(cx: float, cy: float, radius_m: float):
    """A sampler of uniform positions in a disc."""

    def sample(rng: np.random.Generator) -> tuple[float, float]:
        r = radius_m * math.sqrt(float(rng.uniform()))
        a = float(rng.uniform(-math.pi, math.pi))
        return cx + r * math.cos(a), cy + r * math.sin(a)

    return sample


def in_ring(cx: float, cy: float, r_min_m: float, r_max_m: float):
    """A sampler of uniform positions in an annulus."""

    def sample(rng: np.random.Generator) -> tuple[float, float]:
        r = math.sqrt(float(rng.uniform(r_min_m**2, r_max_m**2)))
        a = float(rng.uniform(-math.pi, math.pi))
        return cx + r * math.cos(a), cy + r * math.sin(a)

    return sample


def far_from(x0: float, x1: float, y0: float, y1: float, cx: float, cy: float, min_distance_m: float):
    """Uniform positions in a rectangle at least ``min_distance_m`` from (cx, cy)."""

    def sample(rng: np.random.Generator) -> tuple[float, float]:
        for _ in range(200):
            x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
            if math.hypot(x - cx, y - cy) >= min_distance_m:
                return x, y
        return x, y  # the placer rejects it if it is not clear; the caller draws again

    return sample
