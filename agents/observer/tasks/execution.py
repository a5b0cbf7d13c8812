"""What each ground action of a plan means for the observer, and which belief its failure
refutes (so that replanning takes another way).

The gesturer's actions (``detect-object X GA``, ``move-to-pointing X GA``) and the joint ones
(``move-to-observation X OA GA``, ``point X GA OA``) are carried out together by one anchoring
dialogue with GA (docs/protocol.md Section 5): the observer starts it at the first of them and
the dialogue's success completes all of them, up to and including ``point``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from agents.observer.tasks.planner import PlanStep
from agents.observer.tasks.problem import Fact


class StepKind(Enum):
    ASK_GESTURER = "ask_gesturer"
    DETECT_BY_MODEL = "detect_by_model"
    PICK_UP = "pick_up"
    PUT_DOWN = "put_down"  # at a free spot, to free the gripper
    PLACE = "place"  # at the task's point
    UNEXECUTABLE = "unexecutable"


@dataclass(frozen=True)
class StepMeaning:
    """``gesturer_id`` is set for ASK_GESTURER; ``dialogue_end`` is the index of the plan's
    ``point`` step that the dialogue completes; ``refutes`` is the fact a failure shows false."""

    kind: StepKind
    symbol: str
    gesturer_id: str | None = None
    dialogue_end: int | None = None
    refutes: Fact | None = None


DIALOGUE_ACTIONS = ("detect-object", "move-to-pointing", "move-to-observation", "point")


def interpret(plan: tuple[PlanStep, ...], index: int, observer_id: str) -> StepMeaning:
    """The meaning of ``plan[index]`` for the observer ``observer_id``."""
    step = plan[index]
    symbol = step.args[0]
    if step.action == "pick-up" and step.args[1] == observer_id:
        return StepMeaning(StepKind.PICK_UP, symbol)
    if step.action == "put-down" and step.args[1] == observer_id:
        return StepMeaning(StepKind.PUT_DOWN, symbol)
    if step.action == "place" and step.args[1] == observer_id:
        return StepMeaning(StepKind.PLACE, symbol)
    if step.action == "detect-object" and step.args[1] == observer_id:
        return StepMeaning(StepKind.DETECT_BY_MODEL, symbol, refutes=Fact("object-anchored", symbol, observer_id))
    gesturer_id = _gesturer_of(step, observer_id)
    if step.action in DIALOGUE_ACTIONS and gesturer_id is not None:
        end = next(
            (
                i
                for i in range(index, len(plan))
                if plan[i].action == "point" and plan[i].args[1:] == (gesturer_id, observer_id)
            ),
            None,
        )
        if end is not None:
            return StepMeaning(
                StepKind.ASK_GESTURER, symbol, gesturer_id, end, refutes=Fact("object-anchored", symbol, gesturer_id)
            )
    return StepMeaning(StepKind.UNEXECUTABLE, symbol)


def _gesturer_of(step: PlanStep, observer_id: str) -> str | None:
    if step.action in ("detect-object", "move-to-pointing"):
        return step.args[1] if step.args[1] != observer_id else None
    if step.action == "move-to-observation" and step.args[1] == observer_id:
        return step.args[2]
    if step.action == "point" and step.args[2] == observer_id:
        return step.args[1]
    return None
