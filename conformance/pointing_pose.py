"""Where the kit's gesturer stands to point, when it plays the GA for an observer under test.
Pure (numpy only).

The kit is not a planner under test: it needs one pose from which its pointing ray singles
out the target, so that an observer that follows the protocol can anchor it. Candidates on a
circle around the target must keep clear of every object and of the workspace edge; those
whose straight drive from the start keeps clear come first, then the smallest distance from
any other object to the pointing ray on the floor (before or beyond the target: an error in
the arm's elevation moves the ray's floor point along the ray), up to 0.25 m, then the
shortest drive. Hand-written: 72 candidates and a few dot
products are all it takes, no library planner fits the kit's needs better.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GOOD_SEPARATION_M = 0.25  # from here on a wider gap to the ray buys nothing


@dataclass(frozen=True)
class Workspace:
    """The floor rectangle, metres."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float


def _segment_clearance_m(a: np.ndarray, b: np.ndarray, points: np.ndarray) -> float:
    """Smallest distance (m) from any of ``points`` (n, 2) to the segment a-b."""
    if len(points) == 0:
        return math.inf
    ab = b - a
    length2 = float(ab @ ab)
    t = np.zeros(len(points)) if length2 == 0.0 else np.clip((points - a) @ ab / length2, 0.0, 1.0)
    closest = a + t[:, None] * ab
    return float(np.min(np.linalg.norm(points - closest, axis=1)))


def choose_pointing_pose(
    target_xy_m: tuple[float, float],
    others_xy_m: list[tuple[float, float]],
    start_xy_m: tuple[float, float],
    workspace: Workspace,
    distance_m: float = 0.75,
    clearance_m: float = 0.3,
    edge_margin_m: float = 0.3,
    candidates: int = 72,
) -> tuple[float, float, float]:
    """(x_m, y_m, yaw_rad) at ``distance_m`` from the target, facing it.

    Raises ValueError when no candidate keeps ``clearance_m`` from every object and
    ``edge_margin_m`` from the workspace edge.
    """
    target = np.asarray(target_xy_m, dtype=float)
    others = np.asarray(others_xy_m, dtype=float).reshape(-1, 2)
    start = np.asarray(start_xy_m, dtype=float)
    everything = np.vstack([others, target[None, :]])
    best: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    for bearing in np.linspace(0.0, 2.0 * math.pi, candidates, endpoint=False):
        xy = target + distance_m * np.array([math.cos(bearing), math.sin(bearing)])
        if not (
            workspace.x_min_m + edge_margin_m <= xy[0] <= workspace.x_max_m - edge_margin_m
            and workspace.y_min_m + edge_margin_m <= xy[1] <= workspace.y_max_m - edge_margin_m
        ):
            continue
        if len(everything) and float(np.min(np.linalg.norm(everything - xy, axis=1))) < clearance_m - 1e-9:
            continue
        to_target = target - xy
        far_end = xy + to_target * (10.0 / float(np.linalg.norm(to_target)))  # the ray, well past the workspace
        gap_m = _segment_clearance_m(xy, far_end, others)
        drive_clear = _segment_clearance_m(start, xy, everything) >= clearance_m
        drive_m = float(np.linalg.norm(xy - start))
        score = (1.0 if drive_clear else 0.0, min(gap_m, GOOD_SEPARATION_M), -drive_m)
        pose = (float(xy[0]), float(xy[1]), math.atan2(float(to_target[1]), float(to_target[0])))
        if best is None or score > best[0]:
            best = (score, pose)
    if best is None:
        raise ValueError(
            f"no pose {distance_m} m from {target_xy_m} keeps {clearance_m} m from every object "
            f"and {edge_margin_m} m from the workspace edge"
        )
    return best[1]
