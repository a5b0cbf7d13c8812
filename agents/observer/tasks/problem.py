"""PDDL problems from what the observer knows: which symbols it has anchored, which gesturers
are present and which symbols they can show, and which of those beliefs a failed step refuted.

The problem is the paper's (Sec. VI-A): objects are the task's symbol and the robots; the
initial state says who has the symbol anchored; the goal is ``(has symbol observer)``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from protocol.identifiers import IDENTIFIER_PATTERN

PDDL_NAME = re.compile(IDENTIFIER_PATTERN)  # symbols and agent ids are PDDL object names as they are


@dataclass(frozen=True)
class Fact:
    """One ground atom ``(predicate obj robot)`` of the domain."""

    predicate: str
    obj: str
    robot: str

    def pddl(self) -> str:
        return f"({self.predicate} {self.obj} {self.robot})"


@dataclass(frozen=True)
class Knowledge:
    """What the observer believes when it plans a task for ``symbol``.

    ``anchored_symbols``: symbols with a stored model in the anchor store.
    ``gesturers``: (gesturer id, the symbols it can show or None when not known) in order of
    preference; None means assumed able (it refuses a symbol it lacks, P-5.2, and the refusal
    refutes the belief).
    ``refuted``: facts a failed plan step showed false during this task; they are left out of
    the initial state, so replanning takes another way (e.g. a failed detection by the stored
    model makes the planner ask a gesturer again, paper Fig. 11 fallback).
    """

    observer_id: str
    symbol: str
    anchored_symbols: frozenset[str] = frozenset()
    gesturers: tuple[tuple[str, frozenset[str] | None], ...] = ()
    refuted: frozenset[Fact] = field(default_factory=frozenset)

    def helper(self) -> str | None:
        """The most preferred gesturer believed able to show the symbol.

        Only this one enters the problem: gesturers are symmetric in the domain, so with
        several the planner's choice would follow pyperplan's set iteration order (the hash
        seed), not the observer's preference. Refuting it brings in the next one."""
        for gesturer_id, symbols in self.gesturers:
            if (symbols is None or self.symbol in symbols) and Fact(
                "object-anchored", self.symbol, gesturer_id
            ) not in self.refuted:
                return gesturer_id
        return None

    def robots(self) -> tuple[str, ...]:
        helper = self.helper()
        return (self.observer_id,) if helper is None else (self.observer_id, helper)

    def initial_facts(self) -> tuple[Fact, ...]:
        facts = [Fact("object-anchored", self.symbol, robot) for robot in self.robots()[1:]]
        own = Fact("object-anchored", self.symbol, self.observer_id)
        if self.symbol in self.anchored_symbols and own not in self.refuted:
            facts.insert(0, own)
        return tuple(facts)

    def goal(self) -> Fact:
        return Fact("has", self.symbol, self.observer_id)


def problem_pddl(knowledge: Knowledge, name: str = "observer-task") -> str:
    """The PDDL problem text for ``knowledge``; raises ValueError on names PDDL cannot carry
    or that collide (a symbol spelled like an agent id would be one PDDL object)."""
    every_robot = [knowledge.observer_id, *(gesturer_id for gesturer_id, _ in knowledge.gesturers)]
    for value in (knowledge.symbol, *every_robot):
        if not PDDL_NAME.match(value):
            raise ValueError(f"{value!r} is not a valid PDDL object name (expected {PDDL_NAME.pattern})")
    if len(set(every_robot)) != len(every_robot):
        raise ValueError(f"robot ids must be distinct, got {every_robot}")
    robots = knowledge.robots()
    if knowledge.symbol in every_robot:
        raise ValueError(f"symbol {knowledge.symbol!r} is also a robot id; PDDL needs distinct object names")
    init = "\n    ".join(fact.pddl() for fact in knowledge.initial_facts())
    return (
        f"(define (problem {name})\n"
        f"  (:domain gesture-anchoring)\n"
        f"  (:objects {knowledge.symbol} - obj {' '.join(robots)} - robot)\n"
        f"  (:init\n    {init})\n"
        f"  (:goal {knowledge.goal().pddl()}))\n"
    )
