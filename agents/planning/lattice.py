"""Time-optimal motion to every cell at once over the (x, y, heading) pose lattice (eq 5).

The robot turns in place at ``angular_speed_rad_s`` and drives straight forward at
``linear_speed_m_s`` (the protocol's spellings, as in FollowPath); the two are never blended
(this is how the world simulator executes paths: turn-in-place and straight segments).
Headings are the directions of the primitive integer cell offsets ``(a, b)`` with
``max(|a|, |b|) <= lattice_radius``: radius 2 gives 16 headings (0, 26.6, 45, 63.4, 90 deg,
...), radius 3 gives 32. A forward move along heading h goes exactly from one cell centre to
another, so every lattice state sits on a cell centre and no discretisation error builds up;
the price is that the headings are not evenly spaced (turn costs use the true angles).

One Dijkstra from a virtual source node (joined to the start cell's headings by the turn
from the exact start yaw) gives the motion time to every (cell, heading) state and a
predecessor tree from which the path and arrival heading of any cell are recovered.
scipy.sparse.csgraph does the search; the graph is built directly in CSR form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import overload

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from agents.planning.grid import OccupancyGrid

Pose = tuple[float, float, float]
"""A planar pose (x_m, y_m, yaw_rad), yaw counter-clockwise from +x.

The planners' internal pose, deliberately a plain tuple and not the wire's
``protocol.messages.geometry.PlanarPose``: paths are lists of thousands of these built in the
lattice's inner loops. Callers convert at the boundary (telemetry, the agents' intents)."""

STAY_INDEX = -1
"""Arrival 'heading index' of the start cell when the robot just turns in place from its
start yaw (no lattice move at all)."""


@overload
def wrap_angle_rad(angle_rad: float) -> float: ...
@overload
def wrap_angle_rad(angle_rad: np.ndarray) -> np.ndarray: ...
def wrap_angle_rad(angle_rad: np.ndarray | float) -> np.ndarray | float:
    """Wrap to [-pi, pi) (a float in gives a numpy float out, an array an array)."""
    return (np.asarray(angle_rad) + np.pi) % (2.0 * np.pi) - np.pi


@lru_cache(maxsize=8)
def lattice_offsets(lattice_radius: int) -> tuple[tuple[int, int], ...]:
    """Primitive cell offsets (dx, dy) with max(|dx|, |dy|) <= radius, sorted by angle in [0, 2 pi)."""
    if lattice_radius < 1:
        raise ValueError(f"lattice_radius must be >= 1, got {lattice_radius}")
    offsets = [
        (dx, dy)
        for dx in range(-lattice_radius, lattice_radius + 1)
        for dy in range(-lattice_radius, lattice_radius + 1)
        if (dx, dy) != (0, 0) and math.gcd(dx, dy) == 1
    ]
    offsets.sort(key=lambda o: math.atan2(o[1], o[0]) % (2.0 * math.pi))
    return tuple(offsets)


def lattice_headings_rad(lattice_radius: int) -> np.ndarray:
    """Heading of each lattice direction, radians in [0, 2 pi), shape (H,)."""
    return np.array([math.atan2(dy, dx) % (2.0 * math.pi) for dx, dy in lattice_offsets(lattice_radius)])


@lru_cache(maxsize=32)
def _swept_cells(dx: int, dy: int) -> tuple[tuple[int, int], ...]:
    """Cells (other than the two ends) the straight move between two cell centres touches.

    Sampled densely on both sides of the segment so that a diagonal move through a cell
    corner counts both corner cells as touched: no cutting corners past an obstacle.
    """
    length = max(abs(dx), abs(dy))
    t = np.linspace(0.0, 1.0, 32 * length + 1)
    normal = np.array([-dy, dx], dtype=float) / math.hypot(dx, dy)
    cells: set[tuple[int, int]] = set()
    for side in (-1e-3, 1e-3):
        px = 0.5 + t * dx + side * normal[0]
        py = 0.5 + t * dy + side * normal[1]
        cells.update(zip(np.floor(px).astype(int).tolist(), np.floor(py).astype(int).tolist()))
    cells.discard((0, 0))
    cells.discard((dx, dy))
    return tuple(sorted(cells))


@dataclass(frozen=True)
class MotionParams:
    """Robot speeds and lattice size. Defaults are the paper's (Sec. VII-A)."""

    linear_speed_m_s: float = 0.4
    angular_speed_rad_s: float = 0.1
    lattice_radius: int = 2

    def __post_init__(self) -> None:
        if not (self.linear_speed_m_s > 0.0 and self.angular_speed_rad_s > 0.0):
            raise ValueError(
                f"speeds must be positive, got v={self.linear_speed_m_s} m/s, w={self.angular_speed_rad_s} rad/s"
            )


@dataclass(frozen=True)
class MotionField:
    """Result of the single-source search.

    ``cost_s`` has shape (ny, nx, H): the least time (s) to stand in cell (iy, ix) with lattice
    heading h (``inf`` where unreachable). ``predecessors`` is scipy's predecessor array over
    lattice nodes ``(iy * nx + ix) * H + h`` plus the virtual source (the last node).
    """

    grid: OccupancyGrid
    params: MotionParams
    start_pose: Pose
    start_cell: tuple[int, int]
    headings_rad: np.ndarray
    cost_s: np.ndarray
    predecessors: np.ndarray

    @property
    def n_headings(self) -> int:
        return int(self.headings_rad.size)

    def min_cost_s(self) -> np.ndarray:
        """Motion time to each cell with whichever heading arrives first, (ny, nx) seconds."""
        return self.cost_s.min(axis=2)

    def reachable(self) -> np.ndarray:
        return np.isfinite(self.min_cost_s())

    def best_arrival(self, final_yaw_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For a wanted final yaw per cell (ny, nx), pick the arrival heading minimizing
        motion time plus the last turn in place. Returns (t_motion_s, t_turn_s, heading_index),
        each (ny, nx); unreachable cells have inf times and heading index 0; the start cell
        may get STAY_INDEX (turn in place from the start yaw, t_motion 0).
        """
        turn_rad = np.abs(wrap_angle_rad(final_yaw_rad[..., None] - self.headings_rad))
        t_turn = turn_rad / self.params.angular_speed_rad_s
        total = self.cost_s + t_turn
        # Turning earlier or later costs the same, so near-equal totals are common; among
        # them prefer the arrival needing the least final turn (deterministic and
        # mirror-symmetric, unlike "lowest heading index").
        best_total = total.min(axis=2, keepdims=True)
        tied = total <= best_total + 1e-9 * np.maximum(1.0, np.abs(best_total))
        index = np.argmin(np.where(tied, t_turn, np.inf), axis=2)
        t_motion = np.take_along_axis(self.cost_s, index[..., None], axis=2)[..., 0]
        t_final_turn = np.take_along_axis(t_turn, index[..., None], axis=2)[..., 0]
        t_final_turn = np.where(np.isfinite(t_motion), t_final_turn, np.inf)
        # In the start cell the robot may also turn straight from its start yaw to the final
        # yaw without passing a lattice heading: heading index STAY_INDEX.
        sy, sx = self.start_cell
        t_direct = (
            abs(float(wrap_angle_rad(float(final_yaw_rad[sy, sx]) - self.start_pose[2])))
            / self.params.angular_speed_rad_s
        )
        if t_direct <= t_motion[sy, sx] + t_final_turn[sy, sx]:
            t_motion[sy, sx], t_final_turn[sy, sx], index[sy, sx] = 0.0, t_direct, STAY_INDEX
        return t_motion, t_final_turn, index

    def path_to(self, iy: int, ix: int, heading_index: int, final_yaw_rad: float | None = None) -> list[Pose]:
        """Waypoints from the start to cell (iy, ix) arriving with lattice heading h, then
        (optionally) turning in place to ``final_yaw_rad``. Consecutive waypoints differ
        either by a turn in place or by a straight move along the current yaw; the first
        waypoint is the start cell's centre with the start yaw.
        """
        spec = self.grid.spec
        n_h = self.n_headings
        if heading_index == STAY_INDEX:
            if (iy, ix) != self.start_cell:
                raise ValueError("heading index STAY_INDEX (-1) is only valid for the start cell")
            sx_m, sy_m = spec.cell_center_m(iy, ix)
            poses = [(sx_m, sy_m, float(self.start_pose[2]))]
            if final_yaw_rad is not None:
                poses.append((sx_m, sy_m, float(final_yaw_rad)))
            return _compress(poses)
        if not np.isfinite(self.cost_s[iy, ix, heading_index]):
            raise ValueError(f"cell ({iy}, {ix}) with heading index {heading_index} is unreachable")
        source = spec.n_cells * n_h
        nodes: list[int] = []
        node = (iy * spec.nx + ix) * n_h + heading_index
        while node != source:
            nodes.append(node)
            node = int(self.predecessors[node])
            if node < 0:
                raise RuntimeError("broken predecessor chain")  # cannot happen for finite cost
        nodes.reverse()
        sx, sy = spec.cell_center_m(*self.start_cell)
        poses: list[Pose] = [(sx, sy, float(self.start_pose[2]))]
        for node in nodes:
            cell, h = divmod(node, n_h)
            cy, cx = divmod(cell, spec.nx)
            x_m, y_m = spec.cell_center_m(cy, cx)
            poses.append((x_m, y_m, float(self.headings_rad[h])))
        if final_yaw_rad is not None:
            x_m, y_m, _ = poses[-1]
            poses.append((x_m, y_m, float(final_yaw_rad)))
        return _compress(poses)


def path_waypoints(path: list[Pose], min_step_m: float = 0.02) -> list[tuple[float, float]]:
    """A lattice path's positions for a FollowPath command (metres): without the first pose,
    which is the start cell's centre (up to half a cell from where the robot really stands:
    driving there first can mean turning round and back, seconds the plan never counted), and
    without repeats closer than ``min_step_m`` (the lattice's turns in place; the robot turns
    towards each waypoint by itself)."""
    points: list[tuple[float, float]] = []
    if not path:
        return points
    last = (path[0][0], path[0][1])
    for x_m, y_m, _ in path[1:]:
        if math.dist(last, (x_m, y_m)) > min_step_m:
            points.append((float(x_m), float(y_m)))
            last = (x_m, y_m)
    return points


def _compress(poses: list[Pose]) -> list[Pose]:
    """Merge runs of straight moves along one yaw, and runs of turns in one direction whose
    total stays below half a turn (so the merged turn is still the short way round); drop
    no-ops. The execution time of the path does not change."""
    kept: list[Pose] = [poses[0]]
    turn_run_rad = 0.0  # signed angle of the turn run ending at kept[-1], 0 if none
    for pose in poses[1:]:
        last = kept[-1]
        delta_rad = float(wrap_angle_rad(pose[2] - last[2]))
        if _same_place(pose, last):
            if abs(delta_rad) < 1e-12:
                continue
            if turn_run_rad != 0.0 and turn_run_rad * delta_rad > 0 and abs(turn_run_rad + delta_rad) < math.pi - 1e-9:
                kept[-1] = pose
                turn_run_rad += delta_rad
            else:
                kept.append(pose)
                turn_run_rad = delta_rad
        else:
            if len(kept) >= 2 and turn_run_rad == 0.0 and abs(delta_rad) < 1e-12:
                kept[-1] = pose
            else:
                kept.append(pose)
            turn_run_rad = 0.0
    return kept


def _same_place(a: Pose, b: Pose) -> bool:
    return math.isclose(a[0], b[0], abs_tol=1e-9) and math.isclose(a[1], b[1], abs_tol=1e-9)


def motion_field(
    grid: OccupancyGrid,
    start_pose: Pose,
    params: MotionParams = MotionParams(),
    standing: np.ndarray | None = None,
) -> MotionField:
    """Single-source time-optimal motion from ``start_pose`` to every (cell, heading).

    The start cell counts as free even if the occupancy marks it (a robot that starts inside
    an inflated margin may still drive out of it). Raises ValueError if the start is outside
    the grid or not finite.

    ``standing`` (ny, nx, H) bool, optional: where a long base may stand facing each lattice
    heading (its box clear). Then ``grid.free`` is only where it may turn in place (the disc
    its corners sweep is clear): a turn needs that and the box clear at the next heading, a
    straight move the box clear at both ends and at every cell between, so the base drives
    along a passage narrower than the disc it turns in. The start cell stands at every
    heading. Without it a state is free where its cell is, as for a round robot.
    """
    if not all(math.isfinite(v) for v in start_pose):
        raise ValueError(f"start_pose must be finite, got {start_pose}")
    spec = grid.spec
    start_cell = spec.cell_of(start_pose[0], start_pose[1])
    offsets = lattice_offsets(params.lattice_radius)
    headings = lattice_headings_rad(params.lattice_radius)
    n_h = len(offsets)
    ny, nx = spec.shape
    free = grid.free.copy()
    free[start_cell] = True
    if standing is None:
        stand = np.broadcast_to(free[..., None], (ny, nx, n_h))
    else:
        if standing.shape != (ny, nx, n_h):
            raise ValueError(f"standing must have shape {(ny, nx, n_h)}, got {standing.shape}")
        stand = standing.astype(bool, copy=True)
        stand[start_cell] = True

    pad = params.lattice_radius
    stand_pad = np.zeros((ny + 2 * pad, nx + 2 * pad, n_h), dtype=bool)
    stand_pad[pad : pad + ny, pad : pad + nx] = stand

    def shifted(dx: int, dy: int, h: int) -> np.ndarray:
        return stand_pad[pad + dy : pad + dy + ny, pad + dx : pad + dx + nx, h]

    n_cells = ny * nx
    n_nodes = n_cells * n_h
    # Every lattice node has exactly three out-edges: turn CCW, turn CW, drive forward.
    # A blocked forward move becomes a self-loop, which Dijkstra never uses, so the CSR
    # rows need no compaction. Nodes in occupied cells are never entered.
    n_edges = 3 * n_nodes + n_h
    index_type = np.int32 if n_edges < 2**31 - 1 else np.int64
    cell_base = (np.arange(n_cells, dtype=index_type) * n_h).reshape(ny, nx)
    h_range = np.arange(n_h, dtype=index_type)
    indices = np.empty(n_edges, dtype=index_type)
    dst = indices[: 3 * n_nodes].reshape(ny, nx, n_h, 3)
    here = cell_base[..., None] + h_range
    if standing is None:
        dst[..., 0] = cell_base[..., None] + (h_range + 1) % n_h
        dst[..., 1] = cell_base[..., None] + (h_range - 1) % n_h
    else:  # a turn it has no room for is a self-loop, as a blocked forward move is
        dst[..., 0] = np.where(
            free[..., None] & np.roll(stand, -1, axis=2), cell_base[..., None] + (h_range + 1) % n_h, here
        )
        dst[..., 1] = np.where(
            free[..., None] & np.roll(stand, 1, axis=2), cell_base[..., None] + (h_range - 1) % n_h, here
        )
    for h, (dx, dy) in enumerate(offsets):
        ok = stand[..., h] & shifted(dx, dy, h)
        for sx, sy in _swept_cells(dx, dy):
            ok &= shifted(sx, sy, h)
        dst[..., h, 2] = np.where(ok, cell_base + ((dy * nx + dx) * n_h + h), cell_base + h)

    step_ccw_s = ((np.roll(headings, -1) - headings) % (2.0 * np.pi)) / params.angular_speed_rad_s
    step_cw_s = np.roll(step_ccw_s, 1)
    trans_s = np.array([math.hypot(dx, dy) * spec.resolution_m / params.linear_speed_m_s for dx, dy in offsets])
    data = np.empty(n_edges, dtype=np.float64)
    data[: 3 * n_nodes].reshape(n_cells, n_h, 3)[...] = np.stack([step_ccw_s, step_cw_s, trans_s], axis=1)

    start_node0 = (start_cell[0] * nx + start_cell[1]) * n_h
    indices[3 * n_nodes :] = start_node0 + h_range
    data[3 * n_nodes :] = np.abs(wrap_angle_rad(headings - start_pose[2])) / params.angular_speed_rad_s
    indptr = np.arange(0, 3 * n_nodes + 1, 3, dtype=index_type)
    indptr = np.append(indptr, index_type(n_edges))
    graph = csr_matrix((data, indices, indptr), shape=(n_nodes + 1, n_nodes + 1))
    # A 0-d index array: the same (N,) results as a plain int, in the type scipy's stubs declare.
    dist, pred = dijkstra(graph, directed=True, indices=np.array(n_nodes), return_predecessors=True)
    return MotionField(
        grid=grid,
        params=params,
        start_pose=(float(start_pose[0]), float(start_pose[1]), float(start_pose[2])),
        start_cell=start_cell,
        headings_rad=headings,
        cost_s=dist[:n_nodes].reshape(ny, nx, n_h),
        predecessors=pred,
    )
