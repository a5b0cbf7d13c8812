"""Object layouts on the floor: validity checks and seeded shuffles. Pure (no pybullet).

Objects and robots are bounding circles in the floor plane (conservative and simple, as in
the scenario validator). A layout maps each object's symbol to its floor pose.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from world_sim.footprints import Footprint
from world_sim.motion import Pose
from world_sim.scenario import Workspace


@dataclass(frozen=True)
class Disc:
    """A robot's footprint: centre and radius in metres."""

    name: str
    x_m: float
    y_m: float
    radius_m: float


def layout_problem(
    workspace: Workspace,
    radii_m: Mapping[str, float],
    layout: Mapping[str, Pose],
    robots: list[Disc],
    clearance_m: float,
    only: Collection[str] | None = None,
    structures: Sequence[Footprint] = (),
) -> str | None:
    """Why ``layout`` is invalid, or None: every object inside the workspace, ``clearance_m``
    apart from the others, from every robot and from the static ``structures``. ``only``:
    check just these objects (against all the others), e.g. the ones being moved."""
    for symbol, pose in layout.items():
        if only is not None and symbol not in only:
            continue
        r = radii_m[symbol]
        if not workspace.contains_disc(pose.x_m, pose.y_m, r):
            return f"objects[{symbol!r}]: pose ({pose.x_m:.3f}, {pose.y_m:.3f}) outside the workspace"
        for other, other_pose in layout.items():
            if (
                other != symbol
                and math.hypot(pose.x_m - other_pose.x_m, pose.y_m - other_pose.y_m) < r + radii_m[other] + clearance_m
            ):
                return f"objects[{symbol!r}]: overlaps {other!r}"
        for robot in robots:
            if math.hypot(pose.x_m - robot.x_m, pose.y_m - robot.y_m) < r + robot.radius_m + clearance_m:
                return f"objects[{symbol!r}]: overlaps robot {robot.name!r}"
        for structure in structures:
            if structure.overlaps_disc(pose.x_m, pose.y_m, r + clearance_m):
                return f"objects[{symbol!r}]: overlaps structure {structure.name!r}"
    return None


def sample_layout(
    rng: np.random.Generator,
    workspace: Workspace,
    radii_m: Mapping[str, float],
    region: tuple[float, float, float, float],
    robots: list[Disc],
    clearance_m: float,
    attempts: int = 200,
    tries_per_object: int = 100,
    structures: Sequence[Footprint] = (),
) -> dict[str, Pose] | None:
    """A random valid layout: objects placed one by one, uniformly in ``region`` (x_min, x_max,
    y_min, y_max, clipped to the workspace) with uniform headings, by rejection; the whole
    layout is restarted when an object finds no place. None after ``attempts`` restarts."""
    for _ in range(attempts):
        layout: dict[str, Pose] = {}
        for symbol, r in radii_m.items():
            lo_x, hi_x = max(region[0], workspace.x_min_m + r), min(region[1], workspace.x_max_m - r)
            lo_y, hi_y = max(region[2], workspace.y_min_m + r), min(region[3], workspace.y_max_m - r)
            if lo_x > hi_x or lo_y > hi_y:
                return None
            for _ in range(tries_per_object):
                x, y, yaw = rng.uniform(lo_x, hi_x), rng.uniform(lo_y, hi_y), rng.uniform(-math.pi, math.pi)
                candidate = {**layout, symbol: Pose(float(x), float(y), float(yaw))}
                if layout_problem(workspace, radii_m, candidate, robots, clearance_m, (symbol,), structures) is None:
                    layout = candidate
                    break
            else:
                break
        if len(layout) == len(radii_m):
            return layout
    return None
