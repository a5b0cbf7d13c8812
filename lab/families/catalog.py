"""What generated scenarios are made of: the six known objects and the unknown ones.

The six known kinds are the demo's (scenarios/demo.yaml): the same shapes, meshes, sizes and
colours the gesturer's detector models were trained on, so any of them can be a target.
Everything else in a generated room (low walls, boxes, look-alike distractors) gets a symbol
the gesturer has no model for. Sizes in metres, colours RGBA in [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ObjectKind:
    """One object as a scenario entry, without its pose."""

    symbol: str
    shape: str
    size_m: tuple[float, float, float]
    color_rgba: tuple[float, float, float, float]
    mesh: str | None = None
    mesh_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def radius_m(self) -> float:
        """The bounding circle the scenario validator uses (half the footprint's diagonal)."""
        return 0.5 * math.hypot(self.size_m[0], self.size_m[1])

    def entry(self, x_m: float, y_m: float, yaw_rad: float) -> dict:
        """The scenario file's object mapping at this pose (3 decimals: readable, stable bytes)."""
        entry: dict = {"symbol": self.symbol, "shape": self.shape}
        if self.mesh is not None:
            entry["mesh"] = self.mesh
            if any(self.mesh_rpy_rad):
                entry["mesh_rpy_rad"] = [round(v, 4) for v in self.mesh_rpy_rad]
        entry["size_m"] = [round(v, 3) for v in self.size_m]
        entry["color_rgba"] = [round(v, 3) for v in self.color_rgba]
        entry["pose"] = {"x_m": round(x_m, 3), "y_m": round(y_m, 3), "yaw_rad": round(yaw_rad, 3)}
        return entry


UPRIGHT = (1.5708, 0.0, 0.0)  # stands a y-up mesh upright

KNOWN_OBJECTS: dict[str, ObjectKind] = {
    kind.symbol: kind
    for kind in (
        ObjectKind("car", "toy_car", (0.18, 0.10, 0.09), (0.85, 0.07, 0.07, 1.0)),
        ObjectKind("duck", "mesh", (0.15, 0.12, 0.13), (0.95, 0.82, 0.10, 1.0), "duck.obj", UPRIGHT),
        ObjectKind("mug", "mesh", (0.12, 0.14, 0.12), (0.10, 0.30, 0.85, 1.0), "objects/mug.obj"),
        ObjectKind("teddy", "mesh", (0.18, 0.16, 0.22), (0.55, 0.33, 0.15, 1.0), "teddy2_VHACD_CHs.obj", UPRIGHT),
        ObjectKind("ball", "sphere", (0.12, 0.12, 0.12), (0.10, 0.70, 0.20, 1.0)),
        ObjectKind("block", "box", (0.12, 0.12, 0.15), (0.55, 0.20, 0.70, 1.0)),
    )
}
"""The gesturer's known kinds, exactly as in scenarios/demo.yaml (its models are trained on these)."""

KNOWN_SYMBOLS: tuple[str, ...] = tuple(KNOWN_OBJECTS)

NEUTRAL_COLOURS: tuple[tuple[float, float, float, float], ...] = (
    (0.80, 0.80, 0.78, 1.0),  # light grey
    (0.35, 0.35, 0.38, 1.0),  # dark grey
    (0.90, 0.88, 0.80, 1.0),  # off-white
    (0.45, 0.40, 0.32, 1.0),  # taupe
)
"""Colours of walls and boxes: greys and beiges, unlike every known object's colour."""


def low_wall(index: int, length_m: float, height_m: float, colour) -> ObjectKind:
    """A thin low wall (x is its length); the gesturer has no model for it."""
    return ObjectKind(f"wall-{index}", "box", (length_m, 0.08, height_m), tuple(colour))


def box(index: int, side_m: float, height_m: float, colour) -> ObjectKind:
    """A square box; the gesturer has no model for it."""
    return ObjectKind(f"box-{index}", "box", (side_m, side_m, height_m), tuple(colour))


def look_alike(index: int, target: ObjectKind, rng: np.random.Generator) -> ObjectKind:
    """A distractor coloured like ``target`` (each channel within 0.06) with another shape of
    about the target's size; the gesturer has no model for it."""
    shapes = [s for s in ("box", "cylinder", "sphere") if s != target.shape]
    shape = str(rng.choice(shapes))
    side = float(rng.uniform(0.10, 0.16))
    height = float(rng.uniform(0.08, 0.16)) if shape != "sphere" else side
    rgb = np.clip(np.asarray(target.color_rgba[:3]) + rng.uniform(-0.06, 0.06, 3), 0.0, 1.0)
    red, green, blue = (float(c) for c in rgb)
    return ObjectKind(f"look-alike-{index}", shape, (side, side, height), (red, green, blue, 1.0))


def filler(index: int, rng: np.random.Generator) -> ObjectKind:
    """A small neutral-coloured box or cylinder (clutter beyond the six known kinds)."""
    shape = str(rng.choice(["box", "cylinder"]))
    side = float(rng.uniform(0.08, 0.14))
    colour = NEUTRAL_COLOURS[int(rng.integers(len(NEUTRAL_COLOURS)))]
    return ObjectKind(f"thing-{index}", shape, (side, side, float(rng.uniform(0.06, 0.14))), colour)
