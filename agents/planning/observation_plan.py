"""The observer's observation-pose planner (Sec. V-D, eq 13).

Success from a cell is P(D and O) = P(D | d, alpha) P(O | cell) (eq 9): the gesture-detection
GP for the pointing arm times the FOV overlap of the precomputed table, both evaluated in the
gesturer's frame (the gesturer's pose comes from the positioning system). The observer's
final heading in a cell is the table's best beta; t_point is the turn from the arrival heading
to beta plus the observation time. The rest is the gesturer's machinery: the motion field,
the expected-time objective (eqs 6-8) and the argmin, plus the same two baselines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agents.planning.candidates import CandidatePose, PlanMaps, candidate_from_maps, max_success_cell
from agents.planning.detection_gp import Arm, DetectionModel
from agents.planning.fov import FovTable
from agents.planning.grid import GridSpec, OccupancyGrid
from agents.planning.inputs import finite_problem, pose_problem
from agents.planning.lattice import MotionField, MotionParams, Pose, motion_field, wrap_angle_rad
from agents.planning.objective import (
    NO_ACTIVE_CELL,
    ExpectedTime,
    NoPlan,
    active_cells,
    argmin_cell,
    expected_time,
    total_at,
)


@dataclass(frozen=True)
class ObservationParams:
    """Observer planning parameters. ``t_observe_s`` is the time the observer spends watching
    the gesture once in place (the paper gives none: our choice, the gesturer's arm motion plus
    its hold). ``min_success``: cells with P(D and O) at or below it are inactive."""

    motion: MotionParams = field(default_factory=MotionParams)
    t_observe_s: float = 4.0
    min_success: float = 0.0


@dataclass(frozen=True)
class ObservationPlan:
    """All maps are (ny, nx) over ``spec``; times in seconds, inf where inactive.

    ``p_detect`` = P(D), ``p_overlap`` = P(O), ``success`` = their product (eq 9);
    ``final_yaw_rad`` = beta in the world frame; ``distance_m`` and ``direction_rad`` are the
    GP inputs (the observer's polar position in the gesturer's frame).
    """

    spec: GridSpec
    arm: Arm
    ga_pose: Pose
    p_detect: np.ndarray
    p_overlap: np.ndarray
    success: np.ndarray
    distance_m: np.ndarray
    direction_rad: np.ndarray
    t_motion_s: np.ndarray
    t_motion_any_heading_s: np.ndarray
    t_point_s: np.ndarray
    t_total_s: np.ndarray
    final_yaw_rad: np.ndarray
    arrival_heading_index: np.ndarray
    objective: ExpectedTime
    best: CandidatePose
    max_success: CandidatePose
    stay: CandidatePose
    motion: MotionField

    @property
    def path(self) -> list[Pose]:
        return self.best.path

    @property
    def final_heading_rad(self) -> float:
        return self.best.yaw_rad

    @property
    def predicted_success(self) -> float:
        return self.best.success

    @property
    def t_total(self) -> float:
        return self.best.t_total_s

    def path_to(self, iy: int, ix: int) -> list[Pose]:
        return self.motion.path_to(iy, ix, int(self.arrival_heading_index[iy, ix]), float(self.final_yaw_rad[iy, ix]))

    def candidate_at(self, iy: int, ix: int) -> CandidatePose:
        return candidate_from_maps(self, iy, ix)


def observation_success(
    x_m: np.ndarray, y_m: np.ndarray, ga_pose: Pose, arm: Arm, detection_model: DetectionModel, fov_table: FovTable
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """P(D), P(O), world-frame beta, distance and view direction for observers at world
    positions (x_m, y_m) of any matching shape, the gesturer at ``ga_pose``."""
    gx, gy, gyaw = ga_pose
    dx, dy = np.asarray(x_m) - gx, np.asarray(y_m) - gy
    cos_y, sin_y = math.cos(gyaw), math.sin(gyaw)
    rel = np.stack([cos_y * dx + sin_y * dy, -sin_y * dx + cos_y * dy], axis=-1)
    distance_m = np.hypot(rel[..., 0], rel[..., 1])
    direction_rad = np.arctan2(rel[..., 1], rel[..., 0])
    p_detect = detection_model.predict_success(distance_m, direction_rad, arm, tabulated=True)
    p_overlap, beta_ga = fov_table.lookup(rel)
    beta_world = wrap_angle_rad(beta_ga + gyaw)
    return p_detect, p_overlap, beta_world, distance_m, direction_rad


def plan_observation(
    grid: OccupancyGrid,
    start_pose: Pose,
    ga_pose: Pose,
    arm: Arm,
    detection_model: DetectionModel,
    fov_table: FovTable,
    params: ObservationParams = ObservationParams(),
) -> ObservationPlan:
    """``try_plan_observation``, raising ValueError where that returns NoPlan (for callers to
    whom no plan is an error: figures, benchmarks)."""
    plan = try_plan_observation(grid, start_pose, ga_pose, arm, detection_model, fov_table, params)
    if isinstance(plan, NoPlan):
        raise ValueError(plan.reason)
    return plan


def try_plan_observation(
    grid: OccupancyGrid,
    start_pose: Pose,
    ga_pose: Pose,
    arm: Arm,
    detection_model: DetectionModel,
    fov_table: FovTable,
    params: ObservationParams = ObservationParams(),
) -> ObservationPlan | NoPlan:
    """Plan where the observer stands and which way it looks to watch the gesture (eq 13).

    ``grid`` already holds the occupancy (objects inflated by the observer's radius, the
    no-go buffer around the gesturer); poses are (x_m, y_m, yaw_rad) in the grid's frame.
    NoPlan when no reachable cell has P(D and O) > min_success, and for inputs nothing can be
    planned from (an arm that is neither, poses not finite, a start outside the grid): the
    reason says which (agents/planning/inputs.py). An enclosed start reaches only its own
    cell: the plan is to stay, or NoPlan when nothing is seen from there.
    """
    spec = grid.spec
    problem = (
        (None if arm in ("left", "right") else f"arm must be 'left' or 'right', got {arm!r}")
        or pose_problem(spec, start_pose, "start")
        or (finite_problem(ga_pose, "gesturer pose") if len(ga_pose) == 3 else f"gesturer pose {ga_pose!r}")
    )
    if problem is not None:
        return NoPlan(problem)
    field_ = motion_field(grid, start_pose, params.motion)
    x_m, y_m = spec.cell_centers_m()
    p_detect, p_overlap, beta, distance_m, direction_rad = observation_success(
        x_m, y_m, ga_pose, arm, detection_model, fov_table
    )
    success = p_detect * p_overlap
    t_motion, t_turn, heading_index = field_.best_arrival(beta)
    t_point = t_turn + params.t_observe_s
    if not active_cells(success, t_motion, t_point, params.min_success).any():
        return NoPlan(NO_ACTIVE_CELL)
    objective = expected_time(success, t_motion, t_point, params.min_success)
    maps = PlanMaps(spec, field_, success, t_motion, t_point, objective.t_total_s, beta, heading_index)
    return ObservationPlan(
        spec=spec,
        arm=arm,
        ga_pose=(float(ga_pose[0]), float(ga_pose[1]), float(ga_pose[2])),
        p_detect=p_detect,
        p_overlap=p_overlap,
        success=success,
        distance_m=distance_m,
        direction_rad=direction_rad,
        t_motion_s=t_motion,
        t_motion_any_heading_s=field_.min_cost_s(),
        t_point_s=t_point,
        t_total_s=objective.t_total_s,
        final_yaw_rad=beta,
        arrival_heading_index=heading_index,
        objective=objective,
        best=candidate_from_maps(maps, *argmin_cell(objective.t_total_s)),
        max_success=candidate_from_maps(maps, *max_success_cell(success, objective.active, t_motion)),
        stay=_stay(field_.start_cell, start_pose, ga_pose, arm, detection_model, fov_table, params, objective.t_rest_s),
        motion=field_,
    )


def _stay(
    start_cell: tuple[int, int],
    start_pose: Pose,
    ga_pose: Pose,
    arm: Arm,
    detection_model: DetectionModel,
    fov_table: FovTable,
    params: ObservationParams,
    t_rest_s: float,
) -> CandidatePose:
    """Observe from where the observer stands, turning to that position's best beta."""
    x0, y0, yaw0 = (float(v) for v in start_pose)
    p_d, p_o, beta, _, _ = observation_success(np.array(x0), np.array(y0), ga_pose, arm, detection_model, fov_table)
    yaw = float(beta)
    t_point = abs(float(wrap_angle_rad(yaw - yaw0))) / params.motion.angular_speed_rad_s + params.t_observe_s
    success = float(p_d * p_o)
    return CandidatePose(
        cell=start_cell,
        x_m=x0,
        y_m=y0,
        yaw_rad=yaw,
        success=success,
        t_motion_s=0.0,
        t_point_s=t_point,
        t_total_s=total_at(success, 0.0, t_point, t_rest_s),
        path=[(x0, y0, yaw0), (x0, y0, yaw)],
    )
