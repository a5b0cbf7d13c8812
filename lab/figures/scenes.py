"""Planning inputs from a scenario (for figures, benchmarks and tests; not used by the core).

The agents build their planning scenes from what they perceive; these helpers build the
same inputs from a scenario's layout so the paper's set-ups can be reproduced. The scenario
object is the world simulator's pydantic model (duck-typed here, no import at run time).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from agents.planning.grid import Disc, GridSpec, OccupancyGrid, build_occupancy
from agents.planning.lattice import Pose

if TYPE_CHECKING:
    from world_sim.scenario import Scenario

SAFETY_MARGIN_M = 0.05
"""Clearance added to every inflation, metres."""


@dataclass(frozen=True)
class GesturerScene:
    grid: OccupancyGrid
    start_pose: Pose
    symbols: list[str]
    objects_xyz: np.ndarray


@dataclass(frozen=True)
class ObserverScene:
    grid: OccupancyGrid
    start_pose: Pose
    ga_pose: Pose
    objects_xyz: np.ndarray


def _objects(scenario: Scenario) -> tuple[list[Disc], np.ndarray]:
    discs = [Disc(o.pose.x_m, o.pose.y_m, o.footprint_radius_m) for o in scenario.objects]
    xyz = np.array([[o.pose.x_m, o.pose.y_m, o.height_m / 2] for o in scenario.objects], dtype=float)
    return discs, xyz


def _spec(scenario: Scenario, resolution_m: float) -> GridSpec:
    w = scenario.workspace
    return GridSpec.from_bounds(w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m, resolution_m)


def gesturer_scene(scenario: Scenario) -> GesturerScene:
    """The gesturer's grid at its planning resolution: objects inflated by its footprint
    radius plus a margin, the observer's start as a no-go disc (both footprints + margin)."""
    ga, oa = scenario.gesturer, scenario.observer
    discs, xyz = _objects(scenario)
    no_go = [Disc(oa.start.x_m, oa.start.y_m, oa.footprint_radius_m + ga.footprint_radius_m + SAFETY_MARGIN_M)]
    grid = build_occupancy(
        _spec(scenario, ga.planning_resolution_m), discs, ga.footprint_radius_m + SAFETY_MARGIN_M, no_go
    )
    return GesturerScene(
        grid, (ga.start.x_m, ga.start.y_m, ga.start.yaw_rad), [o.symbol for o in scenario.objects], xyz
    )


def observer_scene(scenario: Scenario) -> ObserverScene:
    """The observer's grid: objects inflated by its footprint radius plus a margin, and the
    no-go buffer around the gesturer (both footprints + margin)."""
    ga, oa = scenario.gesturer, scenario.observer
    discs, xyz = _objects(scenario)
    no_go = [Disc(ga.start.x_m, ga.start.y_m, ga.footprint_radius_m + oa.footprint_radius_m + SAFETY_MARGIN_M)]
    grid = build_occupancy(
        _spec(scenario, oa.planning_resolution_m), discs, oa.footprint_radius_m + SAFETY_MARGIN_M, no_go
    )
    return ObserverScene(
        grid, (oa.start.x_m, oa.start.y_m, oa.start.yaw_rad), (ga.start.x_m, ga.start.y_m, ga.start.yaw_rad), xyz
    )
