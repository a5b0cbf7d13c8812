"""The gesturer's pointing-pose planner (Sec. IV-C): where to stand to point at the target.

``plan_pointing`` combines the motion field (eq 5), the time to point (turn to face the
target + detection + arm motion, Sec. IV-C a-c), the vMF success map (eq 3) and the
expected-time objective (eqs 4, 6-8), and returns every map plus the optimum and the two
baselines a user compares with: "max success probability" (the paper's earlier work [25],
argmax of eq 3 over reachable cells) and "stay" (point from the start pose). ``best`` is the
one ``PointingParams.planner`` chooses (agents/planning/planners.py), the optimum by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agents.planning.candidates import CandidatePose, PlanMaps, candidate_from_maps, max_success_cell
from agents.planning.grid import GridSpec, OccupancyGrid
from agents.planning.inputs import pose_problem
from agents.planning.lattice import MotionField, MotionParams, Pose, motion_field, wrap_angle_rad
from agents.planning.objective import ExpectedTime, NoPlan, argmin_cell, expected_time, total_at
from agents.planning.planners import GesturerPlanner, choose_pointing
from agents.planning.pointing import PAPER_KAPPA, success_probability


@dataclass(frozen=True)
class PointingParams:
    """Gesturer planning parameters. Times in seconds, lengths in metres.

    ``shoulder_height_m`` is the height of the pointing origin above the floor (a NAO's
    shoulder is about 0.43 m up); ``t_detect_s`` is the object detection at the new pose and
    ``t_arm_s`` the arm motion of the gesture (the paper gives neither: our choices).
    ``planner`` chooses ``PointingPlan.best`` (agents/planning/planners.py).
    """

    motion: MotionParams = field(default_factory=MotionParams)
    kappa: float = PAPER_KAPPA
    shoulder_height_m: float = 0.43
    t_detect_s: float = 1.0
    t_arm_s: float = 2.0
    planner: GesturerPlanner = "expected-time"


@dataclass(frozen=True)
class PointingPlan:
    """All maps are (ny, nx) over ``spec``; times in seconds, inf where unreachable.

    ``t_motion_s`` is the motion time with the arrival heading that minimizes motion plus the
    final turn (``arrival_heading_index``), ``t_motion_any_heading_s`` the plain fastest arrival
    (target-independent, the paper's Fig. 13), ``final_yaw_rad`` the yaw facing the target.
    """

    spec: GridSpec
    target_index: int
    success: np.ndarray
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
        """Path to any reachable cell, ending facing the target."""
        return self.motion.path_to(iy, ix, int(self.arrival_heading_index[iy, ix]), float(self.final_yaw_rad[iy, ix]))

    def candidate_at(self, iy: int, ix: int) -> CandidatePose:
        return candidate_from_maps(self, iy, ix)


def try_plan_pointing(
    grid: OccupancyGrid,
    start_pose: Pose,
    objects_xyz: np.ndarray,
    target_index: int,
    params: PointingParams = PointingParams(),
) -> PointingPlan | NoPlan:
    """``plan_pointing`` as a typed outcome: NoPlan (its reason) for a start that is not
    finite or outside the grid, objects that are none, not finite or of the wrong shape, a
    target index out of range, or no reachable cell with a chance of success."""
    objects = np.asarray(objects_xyz, dtype=float)
    problem = pose_problem(grid.spec, start_pose, "start")
    if problem is None and (objects.ndim != 2 or objects.shape[1:] != (3,) or len(objects) == 0):
        problem = f"objects_xyz must have shape (n >= 1, 3), got {objects.shape}"
    if problem is None and not np.isfinite(objects).all():
        problem = "objects_xyz is not finite"
    if problem is None and not 0 <= target_index < len(objects):
        problem = f"target_index {target_index} out of range for {len(objects)} objects"
    if problem is not None:
        return NoPlan(problem)
    try:
        return plan_pointing(grid, start_pose, objects, target_index, params)
    except ValueError as error:  # expected_time: no active cell (the only ValueError left)
        return NoPlan(str(error))


def plan_pointing(
    grid: OccupancyGrid,
    start_pose: Pose,
    objects_xyz: np.ndarray,
    target_index: int,
    params: PointingParams = PointingParams(),
    no_pointing: np.ndarray | None = None,
) -> PointingPlan:
    """Plan where the gesturer stands to point at ``objects_xyz[target_index]``.

    ``grid`` already holds the occupancy (objects inflated, no-go zones); ``objects_xyz``
    (n, 3) are the object centroids in the grid's frame, metres, as the gesturer perceived
    them; ``start_pose`` is (x_m, y_m, yaw_rad). ``no_pointing`` (bool, the grid's shape):
    cells not to point from even when the robot may stand there (the start cell, always free
    to leave, inside the no-go disc of a pose that failed): their P(s) counts as 0. Raises
    ValueError on bad input or if no cell is reachable.
    """
    objects_xyz = np.asarray(objects_xyz, dtype=float)
    if objects_xyz.ndim != 2 or objects_xyz.shape[1] != 3 or len(objects_xyz) == 0:
        raise ValueError(f"objects_xyz must have shape (n >= 1, 3), got {objects_xyz.shape}")
    if not np.isfinite(objects_xyz).all():
        raise ValueError("objects_xyz must be finite")
    if not 0 <= target_index < len(objects_xyz):
        raise ValueError(f"target_index {target_index} out of range for {len(objects_xyz)} objects")
    spec = grid.spec
    field_ = motion_field(grid, start_pose, params.motion)

    x_m, y_m = spec.cell_centers_m()
    target_x, target_y = objects_xyz[target_index, 0], objects_xyz[target_index, 1]
    final_yaw = np.arctan2(target_y - y_m, target_x - x_m)
    t_motion, t_turn, heading_index = field_.best_arrival(final_yaw)
    t_point = t_turn + params.t_detect_s + params.t_arm_s

    origins = np.stack([x_m, y_m, np.full_like(x_m, params.shoulder_height_m)], axis=-1)
    success = success_probability(origins, objects_xyz, target_index, params.kappa)
    if no_pointing is not None:
        success = np.where(no_pointing, 0.0, success)
    objective = expected_time(success, t_motion, t_point)

    maps = PlanMaps(spec, field_, success, t_motion, t_point, objective.t_total_s, final_yaw, heading_index)
    max_success = candidate_from_maps(maps, *max_success_cell(success, objective.active, t_motion))
    stay = _stay(field_.start_cell, start_pose, objects_xyz, target_index, params, objective.t_rest_s)
    optimum = candidate_from_maps(maps, *argmin_cell(objective.t_total_s))
    return PointingPlan(
        spec=spec,
        target_index=target_index,
        success=success,
        t_motion_s=t_motion,
        t_motion_any_heading_s=field_.min_cost_s(),
        t_point_s=t_point,
        t_total_s=objective.t_total_s,
        final_yaw_rad=final_yaw,
        arrival_heading_index=heading_index,
        objective=objective,
        best=choose_pointing(optimum, max_success, stay, params.planner),
        max_success=max_success,
        stay=stay,
        motion=field_,
    )


def _stay(
    start_cell: tuple[int, int],
    start_pose: Pose,
    objects_xyz: np.ndarray,
    target_index: int,
    params: PointingParams,
    t_rest_s: float,
) -> CandidatePose:
    """Point from where the robot stands: no motion, turn to face the target, point."""
    x0, y0, yaw0 = (float(v) for v in start_pose)
    target = objects_xyz[target_index]
    yaw = math.atan2(target[1] - y0, target[0] - x0)
    t_point = (
        abs(float(wrap_angle_rad(yaw - yaw0))) / params.motion.angular_speed_rad_s + params.t_detect_s + params.t_arm_s
    )
    origin = np.array([x0, y0, params.shoulder_height_m])
    success = float(success_probability(origin, objects_xyz, target_index, params.kappa))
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
