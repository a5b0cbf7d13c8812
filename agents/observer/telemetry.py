"""The observer's telemetry, apart from its decisions: records of what an activity saw, planned
and decided, and the wire messages published for each (P-2.5) on ``{oa}/viz/<name>``.

An activity hands the node a record (``Show``); the node renders it here with the current
stamp, its next headers and the visualization's own random generator (the cloud's
subsampling), so no visualization setting can change a decision. Pure builders: the node
publishes what ``render`` returns, in order.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from agents.observer.perception.segmentation import Cluster
from agents.observer.viz import cloud_message, grid_message, scene_message
from agents.planning.candidates import CandidatePose
from agents.planning.grid import OccupancyGrid
from agents.planning.lattice import Pose
from agents.planning.observation_plan import ObservationPlan
from protocol.messages import CameraFrame, Header, PerceptionInput, PlanSummary, WireModel
from protocol.messages.geometry import PlanarPose, Point2D


@dataclass(frozen=True)
class CloudSeen:
    """A coloured cloud the observer perceived: (N, 3) points (m, world) and colours in [0, 1]."""

    points_m: np.ndarray
    rgb: np.ndarray


@dataclass(frozen=True)
class CandidatesSeen:
    """The object candidates of a gesture observation or a detection by the stored models, the
    selected one (index or None), the pointing ray (origin, unit direction) and a label."""

    entity: str  # "gesture" or "detection"
    clusters: Sequence[Cluster]
    selected: int | None = None
    ray: tuple[np.ndarray, np.ndarray] | None = None
    label: str = ""


@dataclass(frozen=True)
class DecisionInput:
    """What one perception decision ran on and what it decided (anchoring.PerceptionInput),
    so that `anchoring evaluate` can run it again on a recording."""

    step: Literal["gesture", "detection"]
    symbol: str
    ga_pose: PlanarPose | None
    frames_before: tuple[CameraFrame, ...]
    frame_during: CameraFrame
    decision: str
    selected_m: np.ndarray | None
    round: int | None = None
    attempt: int | None = None
    set_aside_xy_m: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class ObservationPlanned:
    """An observation pose planned (eq 13) and about to be driven to; ``plan_time_ms`` is the
    wall time the planning took (reported, never used)."""

    symbol: str
    round: int
    plan: ObservationPlan
    best: CandidatePose
    start: Pose
    yaw_rad: float
    grid: OccupancyGrid
    plan_time_ms: float


Record = CloudSeen | CandidatesSeen | DecisionInput | ObservationPlanned


def render(
    record: Record, stamp_ns: int, header: Callable[[], Header], viz_rng: np.random.Generator
) -> list[tuple[str, WireModel]]:
    """The (viz name, message) pairs to publish for ``record``, in order."""
    if isinstance(record, CloudSeen):
        return [("perception/cloud", cloud_message(record.points_m, record.rgb, stamp_ns, viz_rng))]
    if isinstance(record, CandidatesSeen):
        scene = scene_message(stamp_ns, record.entity, record.clusters, record.selected, record.ray, record.label)
        return [(f"perception/{record.entity}", scene)]
    if isinstance(record, DecisionInput):
        return _decision_input(record, header)
    if isinstance(record, ObservationPlanned):
        return _observation_plan(record, stamp_ns, header)
    raise TypeError(f"not a telemetry record: {record!r}")


def _decision_input(record: DecisionInput, header: Callable[[], Header]) -> list[tuple[str, WireModel]]:
    """The newest frame taken is the one perceived (``frames_during``); the same frame also
    goes out as Foxglove's own image and calibration schemas, for the Image and 3D panels."""
    ga, selected = record.ga_pose, record.selected_m
    message = PerceptionInput(
        header=header(),
        step=record.step,
        symbol=record.symbol,
        round=record.round,
        attempt=record.attempt,
        ga_pose=ga,
        frames_before=list(record.frames_before),
        frames_during=[record.frame_during],
        decision=record.decision,
        selected_xy_m=None if selected is None else Point2D(x_m=float(selected[0]), y_m=float(selected[1])),
        set_aside_xy_m=[Point2D(x_m=x, y_m=y) for x, y in record.set_aside_xy_m] or None,
    )
    return [
        ("perception/input", message),
        ("camera/rgb", record.frame_during.rgb),
        ("camera/calibration", record.frame_during.calibration),
    ]


def _observation_plan(
    record: ObservationPlanned, stamp_ns: int, header: Callable[[], Header]
) -> list[tuple[str, WireModel]]:
    plan, best, start, spec = record.plan, record.best, record.start, record.plan.spec
    grids: list[tuple[str, WireModel]] = [
        ("observation/success", grid_message(plan.success, spec, stamp_ns, "p_success")),
        ("observation/t_total", grid_message(plan.t_total_s, spec, stamp_ns, "t_total_s")),
        ("observation/occupancy", grid_message(record.grid.occupied.astype(np.float32), spec, stamp_ns, "occupied")),
    ]
    top = plan.max_success
    summary = PlanSummary(
        header=header(),
        planner="observation",
        symbol=record.symbol,
        round=record.round,
        start=PlanarPose(x_m=start[0], y_m=start[1], yaw_rad=start[2]),
        goal=PlanarPose(x_m=best.x_m, y_m=best.y_m, yaw_rad=record.yaw_rad),
        path=[Point2D(x_m=x, y_m=y) for x, y, _ in best.path],
        predicted_success=float(np.clip(best.success, 0.0, 1.0)),
        t_total_s=float(best.t_total_s) if math.isfinite(best.t_total_s) else 0.0,
        t_motion_s=float(best.t_motion_s) if math.isfinite(best.t_motion_s) else 0.0,
        max_success_goal=PlanarPose(x_m=top.x_m, y_m=top.y_m, yaw_rad=top.yaw_rad),
        max_success=float(np.clip(top.success, 0.0, 1.0)),
        plan_time_ms=record.plan_time_ms,
    )
    return [*grids, ("observation/plan", summary)]
