"""Which pose a plan acts from: the paper's expected-time planner and its alternatives.

The maps of a plan (gesture_plan, observation_plan) hold everything the alternatives need;
only the choice differs, so campaigns can compare them on the same seeds:

- gesturer ``expected-time`` (Sec. IV-C, eqs 4-8): argmin of the expected total time;
  ``max-probability`` (the paper's earlier work [25]): the exhaustive argmax of eq 3 over the
  reachable cells, exact ties to the cell reached soonest; ``stay``: point from where it stands.
- observer ``expected-time`` (Sec. V-D, eq 13): argmin of the expected total time among the
  cells from which the gesturer stays in view; ``nearest``: the cell reached soonest (motion
  plus the final turn) from which the gesturer and the area it points into are in view,
  by geometry alone (the gesturer in view and some FOV overlap, P(O) > 0), ignoring the
  detection model P(D) and the expected time; ``stay``: watch from where it stands.

Pure: numpy and the planning library. Times in seconds. The settings of both agents import
the planner names from here while ``anchoring --help`` builds its parsers, so this module
imports nothing heavy at the top (the plans' types only for the type checker).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, get_args

if TYPE_CHECKING:
    import numpy as np

    from agents.planning.candidates import CandidatePose
    from agents.planning.lattice import Pose
    from agents.planning.observation_plan import ObservationPlan

GesturerPlanner = Literal["expected-time", "max-probability", "stay"]
ObserverPlanner = Literal["expected-time", "nearest", "stay"]
GESTURER_PLANNERS: tuple[str, ...] = get_args(GesturerPlanner)
OBSERVER_PLANNERS: tuple[str, ...] = get_args(ObserverPlanner)


def choose_pointing(
    expected_time: CandidatePose, max_success: CandidatePose, stay: CandidatePose, planner: str
) -> CandidatePose:
    """The gesturer's pose under ``planner`` from the plan's three candidates."""
    if planner == "expected-time":
        return expected_time
    if planner == "max-probability":
        return max_success
    if planner == "stay":
        return stay
    raise ValueError(f"unknown gesturer planner {planner!r}; one of {', '.join(GESTURER_PLANNERS)}")


def _argmin(values: np.ndarray) -> tuple[int, int] | None:
    import numpy as np

    if not np.isfinite(values).any():
        return None
    iy, ix = np.unravel_index(int(np.argmin(values)), values.shape)
    return int(iy), int(ix)


def choose_observation(plan: ObservationPlan, planner: str, in_view: np.ndarray) -> tuple[CandidatePose, list[Pose]]:
    """The observer's pose and path under ``planner``; ``plan`` is an ObservationPlan and
    ``in_view`` the (ny, nx) cells whose observation heading keeps the gesturer in view.

    ``expected-time`` and ``nearest`` fall back to the plan's own optimum when no cell keeps
    the gesturer in view (as the observer did before the alternatives existed)."""
    import numpy as np

    if planner == "stay":
        return plan.stay, plan.stay.path
    if planner == "expected-time":
        cell = _argmin(np.where(in_view, plan.t_total_s, np.inf))
    elif planner == "nearest":
        seen = in_view & (plan.p_overlap > 0.0) & np.isfinite(plan.t_motion_s)
        cell = _argmin(np.where(seen, plan.t_motion_s + plan.t_point_s, np.inf))
    else:
        raise ValueError(f"unknown observer planner {planner!r}; one of {', '.join(OBSERVER_PLANNERS)}")
    if cell is None:
        return plan.best, plan.path
    return plan.candidate_at(*cell), plan.path_to(*cell)
