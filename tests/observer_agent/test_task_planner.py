"""The PDDL task logic: the paper's example (Sec. VI-A), anchored symbols, refuted beliefs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.observer.tasks.execution import StepKind, interpret
from agents.observer.tasks.planner import domain_pddl, plan_task, solve_pddl
from agents.observer.tasks.problem import Fact, Knowledge, problem_pddl

PAPER_PLAN = """(detect-object car ga)
(move-to-pointing car ga)
(move-to-observation car oa ga)
(point car ga oa)
(pick-up car oa)"""

# Sec. VI-A's problem as the paper writes it, with its "object" type spelled as the domain's
# "obj" and its "robot-has" spelled "has" (the naming the domain file makes consistent), and
# the observer's empty gripper, which the paper leaves implicit (protocol 1.2's put-down made it
# a fact of the domain).
PAPER_PROBLEM = """(define (problem get-car)
  (:domain gesture-anchoring)
  (:objects car - obj ga oa - robot)
  (:init (object-anchored car ga) (hand-empty oa))
  (:goal (has car oa)))"""


def test_paper_example_problem_yields_the_paper_plan():
    assert solve_pddl(domain_pddl(), PAPER_PROBLEM).pddl() == PAPER_PLAN


def test_generated_problem_for_the_paper_situation_yields_the_paper_plan():
    knowledge = Knowledge(observer_id="oa", symbol="car", gesturers=(("ga", frozenset({"car", "ball"})),))
    assert "(object-anchored car ga)" in problem_pddl(knowledge)
    assert plan_task(knowledge).pddl() == PAPER_PLAN


def test_anchored_symbol_plans_detection_by_model_and_no_pointing():
    knowledge = Knowledge("oa", "car", anchored_symbols=frozenset({"car"}), gesturers=(("ga", None),))
    plan = plan_task(knowledge)
    assert plan.pddl() == "(detect-object car oa)\n(pick-up car oa)"
    assert not any(step.action == "point" for step in plan.steps)


def test_failed_detection_refutes_the_anchor_and_replanning_asks_the_gesturer():
    knowledge = Knowledge("oa", "car", anchored_symbols=frozenset({"car"}), gesturers=(("ga", None),))
    first = plan_task(knowledge)
    failure = interpret(first.steps, 0, "oa")
    assert failure.kind is StepKind.DETECT_BY_MODEL and failure.refutes == Fact("object-anchored", "car", "oa")
    replanned = plan_task(Knowledge("oa", "car", frozenset({"car"}), (("ga", None),), frozenset({failure.refutes})))
    assert replanned.pddl() == PAPER_PLAN


def test_refused_gesturer_is_replaced_by_another_one():
    gesturers = (("ga", None), ("gb", None))
    first = plan_task(Knowledge("oa", "car", gesturers=gesturers))
    meaning = interpret(first.steps, 0, "oa")
    assert meaning.kind is StepKind.ASK_GESTURER
    again = plan_task(Knowledge("oa", "car", gesturers=gesturers, refuted=frozenset({meaning.refutes})))
    other = interpret(again.steps, 0, "oa")
    assert other.kind is StepKind.ASK_GESTURER and other.gesturer_id != meaning.gesturer_id
    assert (
        plan_task(
            Knowledge("oa", "car", gesturers=gesturers, refuted=frozenset({meaning.refutes, other.refutes}))
        ).found
        is False
    )


def test_no_plan_when_nobody_can_show_the_symbol():
    assert plan_task(Knowledge("oa", "car")).found is False
    assert plan_task(Knowledge("oa", "car", gesturers=(("ga", frozenset({"ball"})),))).found is False


def test_dialogue_covers_the_gesturer_steps_up_to_point():
    plan = plan_task(Knowledge("oa", "car", gesturers=(("ga", None),))).steps
    meaning = interpret(plan, 0, "oa")
    assert meaning.gesturer_id == "ga" and plan[meaning.dialogue_end].action == "point"
    assert interpret(plan, len(plan) - 1, "oa").kind is StepKind.PICK_UP


@pytest.mark.parametrize("symbol, robots", [("oa", ("oa", "ga")), ("Car", ("oa", "ga")), ("car", ("oa", "oa"))])
def test_names_pddl_cannot_carry_are_refused(symbol, robots):
    with pytest.raises(ValueError):
        problem_pddl(Knowledge(robots[0], symbol, gesturers=((robots[1], None),)))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    anchored=st.booleans(),
    shows=st.lists(st.sampled_from([None, True, False]), max_size=3),
    refute_own=st.booleans(),
    refute_mask=st.lists(st.booleans(), min_size=3, max_size=3),
)
def test_plans_are_sound_and_use_pointing_only_when_needed(anchored, shows, refute_own, refute_mask):
    gesturers = tuple(
        (f"g{i}", None if s is None else frozenset({"car"} if s else {"ball"})) for i, s in enumerate(shows)
    )
    refuted = {Fact("object-anchored", "car", f"g{i}") for i in range(len(shows)) if refute_mask[i]}
    if refute_own:
        refuted.add(Fact("object-anchored", "car", "oa"))
    knowledge = Knowledge("oa", "car", frozenset({"car"}) if anchored else frozenset(), gesturers, frozenset(refuted))
    plan = plan_task(knowledge)
    own_model = anchored and not refute_own
    helpers = [
        g for g, s in gesturers if (s is None or "car" in s) and Fact("object-anchored", "car", g) not in refuted
    ]
    assert plan.found == (own_model or bool(helpers))
    if not plan.found:
        return
    # executing the plan by the domain's semantics is possible step by step and reaches the goal
    facts = set(knowledge.initial_facts())
    preconditions = {
        "pick-up": lambda a: {Fact("object-detected", a[0], a[1])},
        "point": lambda a: {Fact("ready-to-point", a[0], a[1]), Fact("ready-to-observe", a[0], a[2])},
        "move-to-pointing": lambda a: {Fact("object-detected", a[0], a[1])},
        "move-to-observation": lambda a: {Fact("ready-to-point", a[0], a[2])},
        "detect-object": lambda a: {Fact("object-anchored", a[0], a[1])},
    }
    effects = {
        "pick-up": lambda a: {Fact("has", a[0], a[1])},
        "point": lambda a: {Fact("object-anchored", a[0], a[2]), Fact("object-detected", a[0], a[2])},
        "move-to-pointing": lambda a: {Fact("ready-to-point", a[0], a[1])},
        "move-to-observation": lambda a: {Fact("ready-to-observe", a[0], a[1])},
        "detect-object": lambda a: {Fact("object-detected", a[0], a[1])},
    }
    for step in plan.steps:
        assert preconditions[step.action](step.args) <= facts, step
        facts |= effects[step.action](step.args)
    assert Fact("has", "car", "oa") in facts
    assert any(step.action == "point" for step in plan.steps) == (not own_model)
    assert len(plan.steps) == (2 if own_model else 5)


def test_several_gesturers_the_most_preferred_able_one_is_asked_whatever_the_hash_seed():
    code = (
        "from agents.observer.tasks.planner import plan_task\n"
        "from agents.observer.tasks.problem import Knowledge\n"
        "g = (('gc', frozenset({'ball'})), ('gb', None), ('ga', None))\n"
        "print(plan_task(Knowledge('oa', 'car', gesturers=g)).pddl())\n"
    )
    repo = Path(__file__).resolve().parents[2]
    plans = {
        subprocess.run(
            [sys.executable, "-c", code],
            cwd=repo,
            capture_output=True,
            text=True,
            check=True,
            env=dict(os.environ, PYTHONHASHSEED=str(seed), PYTHONPATH=str(repo)),
        ).stdout
        for seed in (1, 2, 3)
    }
    assert plans == {PAPER_PLAN.replace("ga", "gb") + "\n"}


def _plan(knowledge: Knowledge) -> list[str]:
    return [step.pddl() for step in plan_task(knowledge).steps]


def test_a_pick_up_while_carrying_another_object_plans_a_put_down():
    knowledge = Knowledge("oa", "duck", frozenset({"duck", "car"}), (("ga", None),), carrying="car")
    assert _plan(knowledge) == ["(put-down car oa)", "(detect-object duck oa)", "(pick-up duck oa)"]


def test_place_and_bring_end_with_the_place_at_the_point():
    place = Knowledge("oa", "car", frozenset({"car"}), (("ga", None),), carrying="car", deliver=True)
    assert _plan(place) == ["(place car oa)"]
    bring = Knowledge("oa", "duck", frozenset({"duck"}), (("ga", None),), carrying="car", deliver=True)
    steps = _plan(bring)
    assert steps[-2:] == ["(pick-up duck oa)", "(place duck oa)"] and "(put-down car oa)" in steps
    assert "(place car oa)" not in steps  # only the task's object goes to the point


def test_an_empty_gripper_is_in_the_problem():
    text = problem_pddl(Knowledge("oa", "car"))
    assert "(hand-empty oa)" in text
    carrying = problem_pddl(Knowledge("oa", "car", carrying="duck"))
    assert "(has duck oa)" in carrying and "car duck - obj" in carrying and "hand-empty" not in carrying
