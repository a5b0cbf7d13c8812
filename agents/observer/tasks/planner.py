"""Solve the observer's task with pyperplan: parse the shipped domain and a generated problem,
ground, and search with A* under the admissible h_max heuristic, so the plan is a shortest
one (fewest actions) and the same on every run.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

from pyperplan import grounding
from pyperplan.heuristics.relaxation import hMaxHeuristic
from pyperplan.pddl.parser import Parser
from pyperplan.search import astar_search

from agents.observer.tasks.problem import Knowledge, problem_pddl

DOMAIN_RESOURCE = "anchoring.pddl"


def domain_pddl() -> str:
    """The shipped domain text (agents/observer/tasks/anchoring.pddl)."""
    return resources.files("agents.observer.tasks").joinpath(DOMAIN_RESOURCE).read_text(encoding="utf-8")


@dataclass(frozen=True)
class PlanStep:
    """One ground action, e.g. ``PlanStep("point", ("car", "gesturer", "observer"))``."""

    action: str
    args: tuple[str, ...]

    def pddl(self) -> str:
        return f"({' '.join((self.action, *self.args))})"


@dataclass(frozen=True)
class Plan:
    """A solution; ``steps`` is empty when the goal already holds. ``found`` False: no plan."""

    found: bool
    steps: tuple[PlanStep, ...]

    def pddl(self) -> str:
        return "\n".join(step.pddl() for step in self.steps)


def solve_pddl(domain_text: str, problem_text: str) -> Plan:
    """Plan for PDDL texts (no files written: pyperplan's parser reads strings too)."""
    parser = Parser(None)
    parser.domInput = domain_text
    parser.probInput = problem_text
    domain = parser.parse_domain(read_from_file=False)
    problem = parser.parse_problem(domain, read_from_file=False)
    task = grounding.ground(problem)
    if task.goal_reached(task.initial_state):
        return Plan(True, ())
    solution = astar_search(task, hMaxHeuristic(task))
    if solution is None:
        return Plan(False, ())
    return Plan(True, tuple(_step(operator.name) for operator in solution))


def plan_task(knowledge: Knowledge, domain_text: str | None = None) -> Plan:
    """The plan that gets ``knowledge.symbol`` to the observer, from what it knows."""
    return solve_pddl(domain_text if domain_text is not None else domain_pddl(), problem_pddl(knowledge))


def _step(operator_name: str) -> PlanStep:
    action, *args = operator_name.strip("()").split()
    return PlanStep(action, tuple(args))
