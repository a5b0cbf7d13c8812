"""Issue 18, item 5 (part): faults injected into real processes end in a clean, typed result
within a bound. The operator (`anchoring operate`) watches the world's and the agents' tokens:
a killed world, a killed observer and one stopped longer than its lease each end it with exit
1 and one line naming what is gone; a stop shorter than the lease ends nothing.

Agents are stood in for by a token holder (tests/faults/token_holder.py) with a 1 s lease, so
the lease cases take seconds. Bounds are wall-clock: liveliness loss of a killed process is
seen when its TCP connection closes (about 0.03 s measured), of a stopped one at its lease."""

from __future__ import annotations

import signal
import sys
import time

import pytest

from anchoring.processes import ManagedProcess, anchoring_command, start_router

from ..compose_config import REPO

pytestmark = pytest.mark.process

LEASE_MS = 1000
LOSS_BOUND_S = 10.0  # the lease plus a margin for a loaded 2-core machine
WORLD_UP_S = 120.0


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """One router and one world for the module (a world takes seconds to start); the test that
    kills the world runs last."""
    directory = tmp_path_factory.mktemp("faults")
    router, endpoint = start_router(directory)
    world = ManagedProcess(
        "world",
        anchoring_command("world", "--scenario", "scenarios/demo.yaml", "--connect", endpoint),
        directory / "world.log",
        cwd=REPO,
    )
    try:
        world.wait_for_output("; ready", WORLD_UP_S)
        yield endpoint, world, directory
    finally:
        world.stop()
        router.stop()


@pytest.fixture
def deployment(world):
    endpoint, world_process, directory = world
    started: list[ManagedProcess] = []

    def start(name: str, argv: list[str]) -> ManagedProcess:
        process = ManagedProcess(name, argv, directory / f"{name}-{len(started)}.log", cwd=REPO)
        started.append(process)
        return process

    try:
        yield endpoint, start, world_process
    finally:
        for process in reversed(started):
            process.kill(signal.SIGCONT)
            process.stop()


def _holder(start, endpoint: str, *agents: str) -> ManagedProcess:
    holder = start("agents", [sys.executable, "-m", "tests.faults.token_holder", endpoint, str(LEASE_MS), *agents])
    holder.wait_for_output("holding", 60.0)
    return holder


def _operate(start, endpoint: str) -> ManagedProcess:
    return start("operate", anchoring_command("operate", "--connect", endpoint, "--wait-for-agents-s", "600"))


def _ends_with(operator: ManagedProcess, line: str, bound_s: float) -> float:
    """Seconds until ``operator`` exited 1 with ``line`` in its output (fails past ``bound_s``)."""
    started = time.monotonic()
    while operator.alive() and time.monotonic() - started < bound_s:
        time.sleep(0.02)
    took_s = time.monotonic() - started
    assert not operator.alive(), f"operate still running {bound_s} s after the fault:\n{operator.output()[-2000:]}"
    assert operator.popen.returncode == 1 and line in operator.output(), operator.output()[-2000:]
    return took_s


def _watching_operator(endpoint: str):
    """An Operator (anchoring/session.py, what `anchoring operate` runs) in this process, watching
    the gesturer and the observer; the exit line of the subprocess is checked with the world."""
    from anchoring.session import Operator
    from protocol.bus_config import BusConfig
    from protocol.zenoh_bus import ZenohBus

    bus = ZenohBus(BusConfig(connect=[endpoint]))
    operator = Operator(bus, lambda _text: None, list)
    operator.wait_for_agents(["gesturer", "observer"], 60.0)
    return bus, operator


def _pump_until_gone(operator, bound_s: float) -> tuple[float, str]:
    from anchoring.session import PeerGone

    started = time.monotonic()
    while time.monotonic() - started < bound_s:
        try:
            operator.pump()
        except PeerGone as gone:
            return time.monotonic() - started, str(gone)
        time.sleep(0.02)
    return time.monotonic() - started, ""


@pytest.mark.parametrize("fault", ["SIGKILL", "SIGSTOP past the lease"])
def test_a_lost_observer_ends_the_operator_with_a_reason(deployment, fault):
    endpoint, start, _ = deployment
    _holder(start, endpoint, "gesturer")
    observer = _holder(start, endpoint, "observer")
    bus, operator = _watching_operator(endpoint)
    try:
        observer.kill(signal.SIGKILL if fault == "SIGKILL" else signal.SIGSTOP)
        took_s, reason = _pump_until_gone(operator, LOSS_BOUND_S)
    finally:
        operator.close()
        bus.close()
    assert reason.startswith("observer is gone"), f"no end within {LOSS_BOUND_S} s"
    print(f"the operator ended {took_s:.2f} s after {fault} of the observer")


def test_a_stop_shorter_than_the_lease_ends_nothing(deployment):
    endpoint, start, _ = deployment
    observer = _holder(start, endpoint, "gesturer", "observer")
    bus, operator = _watching_operator(endpoint)
    try:
        observer.kill(signal.SIGSTOP)
        time.sleep(LEASE_MS / 1000 / 4)  # the fault itself: a pause well inside the lease
        observer.kill(signal.SIGCONT)
        took_s, reason = _pump_until_gone(operator, 2 * LEASE_MS / 1000)  # past the lease: a loss would show
    finally:
        operator.close()
        bus.close()
    assert reason == "", f"{reason} after a {LEASE_MS / 4000:g} s stop ({took_s:.2f} s)"


def test_a_killed_world_ends_the_operator_with_a_reason(deployment):
    """Last in the module: it kills the shared world."""
    endpoint, start, world = deployment
    _holder(start, endpoint, "gesturer", "observer")
    operator = _operate(start, endpoint)
    operator.wait_for_output("task op", 60.0)
    world.kill(signal.SIGKILL)
    took_s = _ends_with(operator, "the world is gone", LOSS_BOUND_S)
    print(f"operate ended {took_s:.2f} s after the world was killed")
