"""Is a generated scenario physically plausible? More than the loader asks for.

The loader (world_sim/scenario.py) already rejects overlaps and footprints outside the
workspace. A generated room must also let the observer do its task: every object has a pick
pose the observer can reach from its start, the way the world picks (the nearest object
within reach and the half angle is taken, so a pose from which a neighbour is nearer in the
cone would pick the neighbour). Hand-written: a flood fill over an occupancy grid and a ring
of candidate poses per object; scipy labels the connected free space.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from world_sim.scenario import Scenario

GRID_M = 0.05
PICK_DISTANCES_M = (0.45, 0.55, 0.65)  # inside the observer's approach band (0.42-0.70 m)
PICK_BEARINGS = 72
BASE_HALF_WIDTH_M = 0.22  # the base's half width (0.19 m) and a little: it drives in straight
CONE_SPARE_RAD = math.radians(5.0)
REACH_SPARE_M = 0.05


def _free_grid(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(free mask, x, y) over the workspace: the observer's centre clear of the walls by its
    footprint and of every object by the base's half width."""
    ws, observer = scenario.workspace, scenario.observer
    xs = np.arange(ws.x_min_m + GRID_M / 2, ws.x_max_m, GRID_M)
    ys = np.arange(ws.y_min_m + GRID_M / 2, ws.y_max_m, GRID_M)
    x, y = np.meshgrid(xs, ys)
    inset = observer.footprint_radius_m
    free = (x >= ws.x_min_m + inset) & (x <= ws.x_max_m - inset) & (y >= ws.y_min_m + inset) & (y <= ws.y_max_m - inset)
    for obj in scenario.objects:
        free &= np.hypot(x - obj.pose.x_m, y - obj.pose.y_m) >= obj.footprint_radius_m + BASE_HALF_WIDTH_M
    return free, x, y


def _would_pick(scenario: Scenario, index: int, px: float, py: float) -> bool:
    """Whether the world, asked to pick from (px, py) facing objects[index], takes that one."""
    obs = scenario.observer
    target = scenario.objects[index]
    facing = math.atan2(target.pose.y_m - py, target.pose.x_m - px)
    d_target = math.hypot(target.pose.x_m - px, target.pose.y_m - py)
    half = math.radians(obs.pick_half_angle_deg) + CONE_SPARE_RAD
    for j, other in enumerate(scenario.objects):
        if j == index:
            continue
        d = math.hypot(other.pose.x_m - px, other.pose.y_m - py)
        bearing = math.atan2(other.pose.y_m - py, other.pose.x_m - px)
        in_cone = abs(math.remainder(bearing - facing, math.tau)) <= half
        if in_cone and obs.pick_reach_min_m - REACH_SPARE_M <= d <= d_target + REACH_SPARE_M:
            return False
    return True


def plausibility_problem(scenario: Scenario) -> str | None:
    """Why the (already valid) scenario is not plausible, or None."""
    free, x, y = _free_grid(scenario)
    labels, _ = ndimage.label(free)
    start = scenario.observer.start
    iy = int(np.clip(round((start.y_m - y[0, 0]) / GRID_M), 0, free.shape[0] - 1))
    ix = int(np.clip(round((start.x_m - x[0, 0]) / GRID_M), 0, free.shape[1] - 1))
    home = labels[iy, ix]
    if home == 0:
        return "observer.start: not in free space (too near a wall or an object)"
    reach_max = scenario.observer.pick_reach_max_m
    bearings = np.linspace(-math.pi, math.pi, PICK_BEARINGS, endpoint=False)
    for index, obj in enumerate(scenario.objects):
        ok = False
        for distance in PICK_DISTANCES_M:
            if distance > reach_max:
                continue
            for a in bearings:
                px, py = obj.pose.x_m + distance * math.cos(a), obj.pose.y_m + distance * math.sin(a)
                jy, jx = round((py - y[0, 0]) / GRID_M), round((px - x[0, 0]) / GRID_M)
                if not (0 <= jy < free.shape[0] and 0 <= jx < free.shape[1]) or labels[jy, jx] != home:
                    continue
                if _would_pick(scenario, index, px, py):
                    ok = True
                    break
            if ok:
                break
        if not ok:
            return f"objects[{index}] (symbol {obj.symbol!r}): no pick pose the observer can reach"
    symbols = {o.symbol for o in scenario.objects}
    for i, task in enumerate(scenario.tasks):
        if task.action == "pick_up":
            if task.symbol not in symbols:
                return f"tasks[{i}]: {task.symbol!r} is not in the room"
            if task.symbol not in scenario.gesturer.known_symbols:
                return f"tasks[{i}]: the gesturer has no model for {task.symbol!r}"
    return None
