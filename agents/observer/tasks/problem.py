"""PDDL problems from what the observer knows: which symbols it has anchored, which gesturers
are present and which symbols they can show, and which of those beliefs a failed step refuted.

The problem is the paper's (Sec. VI-A): objects are the task's symbol and the robots; the
initial state says who has the symbol anchored; the goal is ``(has symbol observer)``. Since
protocol 1.2 the gripper is in it too: ``(hand-empty observer)`` or ``(has carried observer)``,
and a ``place``/``bring`` task's goal is ``(placed symbol observer)``.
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
        """``obj`` empty: a predicate of the robot alone, ``(hand-empty robot)``."""
        return f"({self.predicate} {self.obj} {self.robot})" if self.obj else f"({self.predicate} {self.robot})"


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
    ``carrying``: the symbol of the object in the gripper, None when it is empty.
    ``deliver``: the goal is to put ``symbol`` down at the task's point (place, bring), not to hold it.
    """

    observer_id: str
    symbol: str
    anchored_symbols: frozenset[str] = frozenset()
    gesturers: tuple[tuple[str, frozenset[str] | None], ...] = ()
    refuted: frozenset[Fact] = field(default_factory=frozenset)
    carrying: str | None = None
    deliver: bool = False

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
        if self.carrying is None:
            facts.append(Fact("hand-empty", "", self.observer_id))
        else:
            facts.append(Fact("has", self.carrying, self.observer_id))
        if self.deliver:
            facts.append(Fact("place-target", self.symbol, self.observer_id))
        return tuple(facts)

    def objects(self) -> tuple[str, ...]:
        """The PDDL objects of type obj: the task's symbol and what the gripper holds."""
        if self.carrying is None or self.carrying == self.symbol:
            return (self.symbol,)
        return (self.symbol, self.carrying)

    def goal(self) -> Fact:
        return Fact("placed" if self.deliver else "has", self.symbol, self.observer_id)


def problem_pddl(knowledge: Knowledge, name: str = "observer-task") -> str:
    """The PDDL problem text for ``knowledge``; raises ValueError on names PDDL cannot carry
    or that collide (a symbol spelled like an agent id would be one PDDL object)."""
    every_robot = [knowledge.observer_id, *(gesturer_id for gesturer_id, _ in knowledge.gesturers)]
    for value in (*knowledge.objects(), *every_robot):
        if not PDDL_NAME.match(value):
            raise ValueError(f"{value!r} is not a valid PDDL object name (expected {PDDL_NAME.pattern})")
    if len(set(every_robot)) != len(every_robot):
        raise ValueError(f"robot ids must be distinct, got {every_robot}")
    robots = knowledge.robots()
    for symbol in knowledge.objects():
        if symbol in every_robot:
            raise ValueError(f"symbol {symbol!r} is also a robot id; PDDL needs distinct object names")
    init = "\n    ".join(fact.pddl() for fact in knowledge.initial_facts())
    return (
        f"(define (problem {name})\n"
        f"  (:domain gesture-anchoring)\n"
        f"  (:objects {' '.join(knowledge.objects())} - obj {' '.join(robots)} - robot)\n"
        f"  (:init\n    {init})\n"
        f"  (:goal {knowledge.goal().pddl()}))\n"
    )
