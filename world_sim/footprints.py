"""Floor footprints of the room's static structure (walls, pillars): rectangles and circles.

Pure (math only). The scenario validator, the layout checks and the shuffles keep objects and
robots (bounding circles) clear of them; the prior map sends them to the agents (P-6.8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class Footprint:
    """A box's rectangle (``length_m`` along the yaw direction, ``width_m`` across) or a
    cylinder's circle (diameter min(length, width)), centred at (x_m, y_m), metres."""

    name: str
    shape: Literal["box", "cylinder"]
    x_m: float
    y_m: float
    yaw_rad: float
    length_m: float
    width_m: float

    def distance_m(self, x_m: float, y_m: float) -> float:
        """Distance from a point to the footprint (0 inside it)."""
        dx, dy = x_m - self.x_m, y_m - self.y_m
        if self.shape == "cylinder":
            return max(0.0, math.hypot(dx, dy) - min(self.length_m, self.width_m) / 2.0)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        along, across = c * dx + s * dy, -s * dx + c * dy
        out_along = max(0.0, abs(along) - self.length_m / 2.0)
        out_across = max(0.0, abs(across) - self.width_m / 2.0)
        return math.hypot(out_along, out_across)

    def overlaps_disc(self, x_m: float, y_m: float, radius_m: float) -> bool:
        return self.distance_m(x_m, y_m) < radius_m

    def corners_m(self) -> list[tuple[float, float]]:
        """The rectangle's corners (a cylinder: its bounding square's), counter-clockwise."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        half_l, half_w = (self.length_m / 2.0, self.width_m / 2.0)
        if self.shape == "cylinder":
            half_l = half_w = min(self.length_m, self.width_m) / 2.0
        return [
            (self.x_m + c * a - s * b, self.y_m + s * a + c * b)
            for a, b in ((half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w))
        ]
