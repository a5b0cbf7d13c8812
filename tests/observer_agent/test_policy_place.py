"""Several tasks in one session (protocol 1.2, P-9.5): the observer frees its gripper before a
later pick-up, places what it carries, brings a symbol to a point, and rejects a place of
nothing cleanly. The pure policy with a scripted gesturer and node (scripted.py)."""

from __future__ import annotations

from agents.observer import policy_io as io
from agents.observer.policy_state import Phase
from tests.observer_agent.scripted import GA, NodeScript, Run

TABLE = (1.0, 2.0)


def _pick_ups(run: Run, *symbols: str) -> None:
    """One pick-up task per symbol, in turn, each run to its result."""
    for index, symbol in enumerate(symbols, start=len(run.results) + 1):
        run.task(symbol, f"t{index}")
        run.run(until_results=index)


def _steps(run: Run) -> list[str]:
    return [type(i).__name__ for i in run.intents if isinstance(i, io.PickUp | io.PutDown | io.DetectByModel)]


def test_a_pick_up_while_carrying_another_object_puts_it_down_first():
    run = Run()
    run.task("car", "t1")
    run.run()
    assert run.state.carrying == "car"
    run.task("duck", "t2")
    run.run(until_results=2)
    second = run.results[1]
    assert second.outcome == "succeeded" and second.symbol == "duck"
    put_downs = run.of_type(io.PutDown)
    assert len(put_downs) == 1 and put_downs[0].symbol == "car" and put_downs[0].at_xy_m is None
    # put down before the new pick-up, and the gripper now holds the duck
    assert _steps(run) == ["PickUp", "PutDown", "PickUp"]
    assert run.state.carrying == "duck" and run.state.phase is Phase.IDLE
    # two different symbols anchored, each with its model
    assert {s.symbol for s in run.stored} == {"car", "duck"} and {"car", "duck"} <= run.state.anchored_symbols


def test_three_pick_ups_of_different_symbols_free_the_gripper_each_time():
    run = Run()
    _pick_ups(run, "car", "duck", "ball")
    assert [r.outcome for r in run.results] == ["succeeded"] * 3
    assert [p.symbol for p in run.of_type(io.PutDown)] == ["car", "duck"]
    assert run.state.carrying == "ball"


def test_place_puts_what_it_carries_at_the_point():
    run = Run()
    run.task("car", "t1")
    run.run()
    run.task(None, "t2", action="place", at=TABLE)
    run.run(until_results=2)
    placed = run.results[1]
    assert (placed.outcome, placed.symbol, placed.used_gesture) == ("succeeded", "car", False)
    assert placed.picked_body_handle == "body-7"
    assert run.of_type(io.PutDown)[-1].at_xy_m == TABLE
    assert run.state.carrying is None


def test_place_with_nothing_carried_is_rejected_cleanly():
    run = Run()
    run.task(None, "t1", action="place", at=TABLE)
    run.run()
    result = run.results[0]
    assert result.outcome == "rejected" and result.reason.startswith("not_carrying")
    assert result.symbol is None and (result.attempts, result.rounds) == (0, 0)
    assert run.of_type(io.PutDown) == [] and run.sent() == [] and not run.state.busy


def test_place_of_another_symbol_than_the_carried_one_is_rejected():
    run = Run()
    run.task("car", "t1")
    run.run()
    run.task("duck", "t2", action="place", at=TABLE)
    run.run(until_results=2)
    assert run.results[1].outcome == "rejected" and "not_carrying" in run.results[1].reason
    assert run.state.carrying == "car"


def test_bring_picks_up_then_places():
    run = Run()
    run.task("car", "t1", action="bring", at=TABLE)
    run.run()
    result = run.results[0]
    assert result.outcome == "succeeded" and result.used_gesture
    assert _steps(run) == ["PickUp", "PutDown"] and run.of_type(io.PutDown)[0].at_xy_m == TABLE
    assert run.state.carrying is None


def test_a_gripper_emptied_by_the_experimenter_corrects_the_belief():
    """The put-down finds the gripper empty (the experimenter took the car): not a failure."""
    run = Run(node=NodeScript(put_down=["not_carrying the gripper is empty"]))
    run.task("car", "t1")
    run.run()
    run.task("duck", "t2")
    run.run(until_results=2)
    assert run.results[1].outcome == "succeeded" and run.state.carrying == "duck"


def test_a_failed_place_replans_a_bounded_number_of_times_and_fails():
    run = Run(node=NodeScript(put_down=["out_of_reach"] * 10))
    run.task("car", "t1")
    run.run()
    run.task(None, "t2", action="place", at=TABLE)
    run.run(until_results=2)
    failed = run.results[1]
    assert failed.outcome == "failed" and "out_of_reach" in failed.reason
    assert len(run.of_type(io.PutDown)) == run.state.limits.max_task_replans + 1
    assert run.state.carrying == "car" and not run.state.busy


def test_pick_up_of_the_carried_symbol_plans_a_pick_again():
    """The carrying belief may be stale (an experimenter's move releases the object)."""
    run = Run()
    run.task("car", "t1")
    run.run()
    run.task("car", "t2")
    run.run(until_results=2)
    assert run.results[1].outcome == "succeeded" and len(run.of_type(io.PickUp)) == 2
    assert GA in dict(run.state.gesturers)


def test_what_a_task_put_down_is_set_aside_in_that_tasks_looks_only():
    """Multi-task seed 86: the duck the observer had just put down was taken for the block.
    Each task's looks pass over where that task put other objects down (scripted: at
    (0.5, 0.5)), and a later task's looks do not inherit it."""
    run = Run()
    _pick_ups(run, "car", "duck", "ball")
    assert [r.outcome for r in run.results] == ["succeeded"] * 3
    looks = run.of_type(io.ObserveGesture)
    assert [look.symbol for look in looks] == ["car", "duck", "ball"]
    assert [look.set_aside_xy_m for look in looks] == [(), ((0.5, 0.5),), ((0.5, 0.5),)]
    assert [p.symbol for p in run.of_type(io.PutDown)] == ["car", "duck"]


def test_a_scan_by_model_passes_over_what_the_task_put_down():
    run = Run()
    _pick_ups(run, "car", "duck", "car")  # the second car: anchored, found by its model
    assert run.results[2].outcome == "succeeded"
    [scan] = [i for i in run.of_type(io.DetectByModel) if i.symbol == "car"][-1:]
    assert scan.set_aside_xy_m == ((0.5, 0.5),)
