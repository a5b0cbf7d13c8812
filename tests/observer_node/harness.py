"""In-process harness: the world on a MemoryBus thread, the observer node and a scripted
gesturer on threads of their own, and an operator that sends tasks and reads truth.

The operator is a lockstep participant, as `anchoring run`'s is (anchoring.session.Operator):
the world advances only while the test waits for a task's result or for truth, so whatever the
test does between tasks (stop and restart the observer, move objects) happens at one
simulation time on every run, however long it takes in wall time."""

from __future__ import annotations

import io
import threading
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from agents.observer.activities.base import Resources
from agents.observer.anchor_store import AnchorStore
from agents.observer.node import ObserverNode
from agents.observer.resources import load_resources
from agents.observer.settings import load_settings
from anchoring.session import OPERATOR_ID, Operator
from protocol.messages import (
    ExperimenterResult,
    Header,
    MoveObjects,
    ObjectPlacement,
    TaskRequest,
    TaskResult,
    TruthState,
)
from protocol.messages.geometry import PlanarPose
from recordings.recorder_node import run_recorder
from recordings.session_writer import SessionWriter
from tests.world_sim.world_sim_helpers import NodeThread, join_stopped
from world_sim.node import NodeSettings
from world_sim.scenario import load_scenario

from .scripted_gesturer import ScriptedGesturer

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "scenarios" / "demo.yaml"
# A pointing pose from which the car and the duck are about 20 deg apart (from the GA's start
# they lie on one ray); the GA faces the car.
POINTING_POSE = (-0.65, 0.27, -0.39)


@lru_cache(maxsize=1)
def resources() -> Resources:
    """Loaded once per test session (the GP takes seconds), with the demo room and the observer's
    body as the world describes them (the node reads them from the world at start-up)."""
    from tests.described import observer_drive

    return load_resources(ROOT / "agents" / "observer" / "models", observer_drive())


def car_xyz(scenario) -> tuple[float, float, float]:
    car = next(o for o in scenario.objects if o.symbol == "car")
    return (car.pose.x_m, car.pose.y_m, car.size_m[2] / 2)


class Runner:
    """Runs ``target(stop)`` on a daemon thread; ``stop()`` joins it and re-raises its error.
    ``bus``: the one the target's loop waits on, woken as the flag is set (Doorbell.wake)."""

    def __init__(self, target, name: str, bus=None) -> None:
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._target = target
        self._bus = bus
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self._target(self._stop)
        except BaseException as error:  # noqa: BLE001 - surfaced by stop()
            self._error = error

    def stop(self) -> None:
        self._stop.set()
        if self._bus is not None:
            self._bus.doorbell.wake()
        join_stopped(self._thread)
        if self._error is not None:
            raise self._error


@dataclass
class Session:
    """World + observer (+ gesturer when asked) on one MemoryNetwork."""

    store_path: Path
    with_gesturer: bool = True
    pointing_pose: tuple[float, float, float] = POINTING_POSE
    observer_resources: Resources | None = None  # default: the shipped models (resources())
    record_to: Path | None = None  # an MCAP of every message, as the recorder process writes it
    runners: list[Runner] = field(default_factory=list)

    def __enter__(self) -> Session:
        self.world = None
        self.recorder = None
        self.clock = None
        self.observer_runner = None
        try:
            return self._start()
        except BaseException:
            self.__exit__(None, None, None)  # a half-started session stops what it started
            raise

    def _start(self) -> Session:
        self.scenario = load_scenario(DEMO)
        # The first tick waits for the operator too, and the operator acknowledges a tick only
        # while it waits for something (a result, truth): the whole session runs in lockstep.
        waits = frozenset({"observer", OPERATOR_ID} | ({"gesturer"} if self.with_gesturer else set()))
        settings = NodeSettings(rate=None, wait_for=waits, participants=waits | {"gesturer"})
        self.world = NodeThread(self.scenario, settings, seed=self.scenario.seed).start()
        if self.record_to is not None:
            writer = SessionWriter.create(self.record_to)
            bus = self.world.client()
            self.recorder = Runner(lambda stop: run_recorder(bus, writer, stop, report=io.StringIO()), "recorder", bus)
            ready = bus.watch_presence(bus.keys.presence("recorder"))
            assert ready.get(10.0) is not None, "the recorder did not start"  # it subscribes before its token
            ready.close()
        self.operator = self.world.client()
        self.results = self.operator.subscribe(self.operator.keys.task_result("observer"), capacity=64)
        self.truth = self.operator.subscribe(self.operator.keys.truth_state(), capacity=1)
        self.last_result_ns = -1
        self.clock = Operator(self.world.client(), say=lambda _line: None, crashed=list)
        if self.with_gesturer:
            self.gesturer = ScriptedGesturer(self.world.client(), self.pointing_pose, car_xyz(self.scenario))
            self.runners.append(Runner(self.gesturer.run, "gesturer", self.gesturer.bus))
        self.start_observer()
        return self

    def start_observer(self) -> None:
        settings = load_settings(None, {}, {"store_path": self.store_path})
        self.store = AnchorStore.open(self.store_path, "observer")
        self.node = ObserverNode(self.world.client(), settings, self.store, self.observer_resources or resources())
        self.node.open()

        def run(stop: threading.Event) -> None:
            try:
                self.node.run(stop, poll_s=0.02)
            finally:
                self.node.close()

        self.observer_runner = Runner(run, "observer", self.node.bus)

    def stop_observer(self) -> None:
        self.observer_runner.stop()

    def task(self, task_id: str, symbol: str = "car", timeout_s: float = 240.0) -> TaskResult:
        """Send a pick-up task (once the observer is present) and wait for its result."""
        presence = self.operator.watch_presence(self.operator.keys.presence("observer"))
        assert presence.get(10.0) is not None, "the observer did not appear"
        presence.close()
        self.clock.shell.update_clock()
        self.clock.shell.publish(
            self.operator.keys.task("observer"),
            TaskRequest(header=self.clock.shell.header(), task_id=task_id, action="pick_up", symbol=symbol),
        )
        deadline = time.monotonic() + timeout_s
        while True:
            self.clock.next_tick(deadline, f"the result of {task_id}")
            for sample in self.results.drain():
                message = sample.decode("tasks")
                if isinstance(message, TaskResult) and message.task_id == task_id:
                    self.last_result_ns = message.header.stamp_ns
                    return message

    def move_object(self, symbol: str, x_m: float, y_m: float, yaw_rad: float) -> ExperimenterResult:
        """The experimenter puts ``symbol`` at the pose, at the current tick (the operator has
        not acknowledged it); the world's answer, checked to be ok."""
        placement = ObjectPlacement(symbol=symbol, pose=PlanarPose(x_m=x_m, y_m=y_m, yaw_rad=yaw_rad))
        replies = self.operator.request(
            self.operator.keys.experimenter(),
            MoveObjects(header=Header(sender="operator", seq=0, stamp_ns=0), placements=[placement]),
            10.0,
        )
        answer = replies[0].message if replies else None
        assert isinstance(answer, ExperimenterResult) and answer.ok, replies
        return answer

    def restart_observer_alone(self) -> None:
        """The gesturer leaves, the observer is stopped and started again (same anchor store)."""
        self.runners.pop().stop()
        self.stop_observer()
        self.start_observer()

    def carried_symbol(self, after_ns: int | None = None) -> str | None:
        """From truth: the symbol of the object the observer carries (None: nothing), in a
        state stamped after ``after_ns`` (default: the last TaskResult's stamp), so that a
        state queued before the pick (or the move) is not taken for the state after it."""
        since_ns = self.last_result_ns if after_ns is None else after_ns
        deadline = time.monotonic() + 10.0
        try:
            while True:
                for sample in self.truth.drain():
                    truth = sample.decode("truth")
                    if isinstance(truth, TruthState) and truth.header.stamp_ns > since_ns:
                        return next((b.symbol for b in truth.bodies if b.held_by == "observer"), None)
                self.clock.next_tick(deadline, f"a truth state stamped after {since_ns} ns")
        except TimeoutError:
            node = self.world.node
            blocking = node.lockstep.blocking(node.world.tick_index, node.world.stamp_ns)
            raise TimeoutError(
                f"no truth state stamped after {since_ns} ns: the world is at tick {node.world.tick_index}"
                f" ({node.world.stamp_ns} ns), waiting for {blocking or 'nobody'}"
            ) from None

    def __exit__(self, *exc) -> None:
        errors = []
        for runner in [self.observer_runner, *self.runners]:
            if runner is None:
                continue
            try:
                runner.stop()
            except BaseException as error:  # noqa: BLE001 - report all, stop all
                errors.append(error)
        try:
            if getattr(self, "clock", None) is not None:
                self.clock.close()
        finally:
            # The world before the recorder: with every participant gone it ticks at full rate,
            # faster than a recorder writes, and one left running would tick on through later tests.
            try:
                if self.world is not None:
                    self.world.stop()
            finally:
                if self.recorder is not None:  # last: it writes everything the others sent, then the footer
                    self.recorder.stop()
        if errors and exc[0] is None:
            raise errors[0]
