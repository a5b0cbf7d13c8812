"""Issue 18, item 5: faults injected into a live session (real router, world, gesturer and
observer processes, tests/faults/live_session.py) end with a typed result within a bound and
leave a session that runs the next task: agents stopped past their lease (a reconnect, P-4.17),
a paused router, a restarted router, the store file changed under the observer.

One session for the module, its tasks one after another; each test's fault leaves the session
running for the next. Bounds are wall-clock: the lease (1 s) plus a margin for a loaded 2-core
machine. Nothing here sleeps to wait; the sleeps are the faults themselves (how long a process
stays stopped), and after a paused router the wait for everyone's return asks that the tokens
then stay for one lease (the resumed router drops the sessions it held within its lease)."""

from __future__ import annotations

import signal
import threading
import time

import pytest

from anchoring.session import TaskOutcome

from .live_session import AGENTS, LEASE_MS, LiveSession

pytestmark = pytest.mark.process

LEASE_S = LEASE_MS / 1000
STOPPED_S = 3 * LEASE_S  # a stop well past the lease: the router drops the session
FAULT_AT_S = 1.0  # into the task
ENDED_S = FAULT_AT_S + STOPPED_S + LEASE_S + 10.0  # a task hit by a fault ends by then (10 s: the margin)
BACK_S = 30.0  # a dropped session is back (reconnect, tokens declared again): measured about 1-4 s


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    live = LiveSession(tmp_path_factory.mktemp("session-faults"))
    try:
        yield live.start()
    finally:
        live.stop()


def _typed(outcome: TaskOutcome | str) -> str:
    """What ended the task, as a line: its TaskResult or the operator's reason for stopping."""
    if isinstance(outcome, str):
        assert "is gone" in outcome, outcome
        return outcome
    assert outcome.success or outcome.reason, f"a failed task without a reason: {outcome}"
    return f"{'succeeded' if outcome.success else 'failed: ' + outcome.reason}"


def _answered(outcome: TaskOutcome | str) -> None:
    """The task after a fault got its dialogue answered and accepted: success, or a typed
    failure that is neither the lockstep's nor a lost reconnect's. The symptoms were 'no
    ShowReply within 10 s' (issue 18 finding 4; after a router fault, the first exchange timed
    from a clock the world had left far behind) and the gesturer's refusal 'not_found: target
    not seen within 8 s of looking' (its base never counted as standing still again: the
    MotionState that said it arrived was lost with the router)."""
    assert isinstance(outcome, TaskOutcome), outcome
    reason = outcome.reason
    assert "ShowReply" not in reason and "timeout" not in reason and "refused" not in reason, _typed(outcome)


def _after_a_router_fault(outcome: TaskOutcome | str) -> None:
    """The task after a router fault is answered (as after an agent's stop) and ends typed
    within an ordinary task's bound (run_task's TASK_WALL_S: it runs a whole dialogue now, up
    to 3 rounds, 8-18 s measured, where before it was refused or timed out at once). Not
    asserted: that it succeeds. The same tasks at the same point of the session fail without
    any fault too, for perception and planning (docs/faults.md)."""
    _answered(outcome)


def _stop_past_the_lease(process) -> None:
    process.kill(signal.SIGSTOP)
    time.sleep(STOPPED_S)  # the fault itself
    process.kill(signal.SIGCONT)


def test_a_store_changed_under_the_observer_fails_the_task_typed_and_the_observer_lives(session):
    """Issue 18 finding 7: the observer's store file changed between two tasks (a valid store
    edited by someone else, then garbage): the task that writes to it (the car, put back by
    the experimenter and found by its stored model, is marked matched) fails with store_error,
    and the observer keeps running and serving its info. The original bytes are put back after
    each change (the store then matches what the observer last wrote again), so later tests
    run on a sound store."""
    from protocol.messages import AgentInfo

    first, _ = session.run_task("t-1", "car")
    assert isinstance(first, TaskOutcome) and first.success, _typed(first)
    session.operator().shuffle(8)  # the car was picked: the experimenter puts everything back on the floor
    store = session.store
    original = store.read_bytes()
    changes = {
        "replaced": original.replace(b'"car"', b'"carx"'),
        "corrupted": b"\x00not json" * 10,
    }
    for change, content in changes.items():
        store.write_bytes(content)
        try:
            outcome, took_s = session.run_task(f"t-store-{change}", "car")
        finally:
            store.write_bytes(original)
        assert isinstance(outcome, TaskOutcome) and not outcome.success, f"{change}: {_typed(outcome)}"
        assert outcome.reason.startswith("store_error"), f"{change}: {outcome.reason}"
        assert session.processes["observer"].alive(), f"the observer died after the store was {change}"
        assert session.bus is not None
        replies = session.bus.request(session.bus.keys.info("observer"), None, 10.0)
        assert [type(r.message) for r in replies] == [AgentInfo], f"no info after the store was {change}"
        print(f"store {change}: the task failed in {took_s:.1f} s: {outcome.reason[:120]}")


def test_agents_stopped_past_the_lease_reconnect_and_the_next_dialogue_succeeds(session):
    """P-4.17: both agents' sessions drop and come back with their running wake counts; the
    world takes them as reconnected, and the next dialogue runs (it failed 3 of 3 before:
    'no ShowReply within 10 s')."""
    session.drop_operator()  # it watches the agents: their loss would end it
    seen = session.presence_changes()
    for agent in AGENTS:
        _stop_past_the_lease(session.processes[agent])
    back_s = session.wait_until_present(AGENTS, BACK_S)
    changes = seen()
    for agent in AGENTS:  # the fault happened: each session was dropped and came back
        assert (agent, False) in changes and changes[-1 - changes[::-1].index((agent, False)) :].count((agent, True))
    after, took_s = session.run_task("t-4", "duck")
    print(f"agents back {back_s:.1f} s after SIGCONT; the next task {_typed(after)} in {took_s:.1f} s")
    # The dialogue ran (a ShowReply came, the gesture was watched); whether the duck is then
    # found by its new model is perception, not the lockstep.
    _answered(after)
    assert isinstance(after, TaskOutcome) and after.used_gesture and after.attempts >= 1, _typed(after)
    assert not session.dead()


def _fault_during_task(session, task_id: str, symbol: str, fault) -> tuple[str, float]:
    """``fault`` runs on a thread ``FAULT_AT_S`` into the task; returns how the task ended and in what time.
    The experimenter first puts back on the floor what the observer picked before."""
    session.operator().shuffle(len(task_id))
    thread = threading.Timer(FAULT_AT_S, fault)
    thread.start()
    try:
        outcome, took_s = session.run_task(task_id, symbol)
    finally:
        thread.join()
    return _typed(outcome), took_s


def test_a_router_paused_past_the_lease_ends_the_task_typed_and_the_session_recovers(session):
    router = session.processes["router"]
    ended, took_s = _fault_during_task(session, "t-5", "mug", lambda: _stop_past_the_lease(router))
    print(f"router paused {STOPPED_S:g} s: the task ended in {took_s:.1f} s: {ended}")
    assert took_s < ENDED_S, f"the task ended {took_s:.1f} s after it started, past {ENDED_S:g} s"
    back_s = session.wait_until_present(AGENTS, BACK_S, steady_s=LEASE_S)
    after, took2_s = session.run_task("t-6", "mug")
    print(f"all back {back_s:.1f} s later; the next task {_typed(after)} in {took2_s:.1f} s")
    _after_a_router_fault(after)
    assert not session.dead()


def test_a_restarted_router_ends_the_task_typed_and_the_session_recovers(session):
    # the same port: every client reconnects by itself
    ended, took_s = _fault_during_task(session, "t-7", "ball", session.restart_router)
    print(f"router restarted: the task ended in {took_s:.1f} s: {ended}")
    assert took_s < ENDED_S, f"the task ended {took_s:.1f} s after it started, past {ENDED_S:g} s"
    back_s = session.wait_until_present(AGENTS, BACK_S)
    after, took2_s = session.run_task("t-8", "ball")
    print(f"all back {back_s:.1f} s later; the next task {_typed(after)} in {took2_s:.1f} s")
    _after_a_router_fault(after)
    assert not session.dead()
