"""One anchoring session end to end: every process on loopback, the scenario's tasks, a summary.

Starts a Zenoh router, the recorder, the world, the gesturer and the observer as separate OS
processes; plays the operator (sends the scenario's tasks to the observer one after another,
asks the world's experimenter to shuffle between them); shows progress from the dialogue as it
happens; judges from ground truth whether the right object was picked; then stops every
process (recorder last, so the file holds everything) and reports. Any process that dies on
its own makes the session fail.

Campaigns (lab/campaign) run many of these at once: a ``WallBound`` ends a session whose
simulated time stops advancing for too long (a hang), ``should_stop`` ends it from outside
(Ctrl-C of the campaign), ``on_start`` sees every process as it starts, and the summary says
where the wall time went (start-up, running, stopping) and each process's peak memory.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from anchoring.processes import ManagedProcess, WarmLauncher, anchoring_command, start_router, stop_together

if TYPE_CHECKING:
    from protocol.messages.tasks import TaskAction

TASK_WALL_TIMEOUT_S = 600.0
STARTUP_WALL_TIMEOUT_S = 120.0
TRUTH_WAIT_S = 10.0
PROCESS_STOP_GRACE_S = 10.0  # wall seconds from SIGTERM to SIGKILL for the agents, the world, the router
RECORDER_STOP_GRACE_S = 60.0
"""The recorder's, longer: on SIGTERM it writes what its inbox still holds, then the summary
and footer, and on a loaded machine that took more than 10 s (a `make test` beside a
campaign: the demo's file was cut off, killed at 10 s); a lost recording costs more than a
wait."""
OPERATOR_ID = "operator"
RECORDER_ID = "recorder"  # the recorder's presence token (recordings/recorder_node.py)


class SessionHung(TimeoutError):
    """The session's wall-clock bound passed: its simulated time stopped advancing."""


class PeerGone(RuntimeError):
    """The world's or a watched agent's liveliness token disappeared (P-3.2, P-3.4): what the
    session waited for can no longer come."""


class SessionStopped(KeyboardInterrupt):
    """Asked to stop from outside (``SessionConfig.should_stop``); handled as Ctrl-C is."""


@dataclass(frozen=True)
class WallBound:
    """How long a session may take in wall time: ``base_s`` for start-up and stopping plus
    ``per_sim_s`` wall seconds per simulated second (the inverse of the slowest real-time
    factor accepted). In lockstep a hung process stops the clock, so the bound is passed."""

    base_s: float = 120.0
    per_sim_s: float = 2.0

    def deadline(self, started_monotonic: float, sim_s: float) -> float:
        return started_monotonic + self.base_s + self.per_sim_s * sim_s


@dataclass
class SessionConfig:
    scenario_path: Path
    rate: str = "max"
    out_dir: Path = Path("out/demo")
    gesturer_args: list[str] = field(default_factory=list)
    observer_args: list[str] = field(default_factory=list)
    view_port: int | None = None
    """Serve the session live to Foxglove on this port (`anchoring view`; 0: any free port)."""
    wall_bound: WallBound | None = None
    should_stop: Callable[[], bool] | None = None
    on_start: Callable[[ManagedProcess], None] | None = None
    launcher: WarmLauncher | None = None  # fork the processes from a warm server (campaigns)
    secure: bool = True
    """User/password authentication and the generated ACL on the session's router (docs/security.md)."""


@dataclass
class TaskOutcome:
    symbol: str
    success: bool
    used_gesture: bool
    attempts: int
    rounds: int
    sim_time_s: float
    picked_correct: bool | None
    picked_symbol: str | None
    reason: str = ""
    action: str = "pick_up"
    placed_symbol: str | None = None  # place, bring and a pick-up's automatic put-down: from truth
    placed_at_m: tuple[float, float] | None = None


def _describe(message) -> str:
    """A short human line for a dialogue message."""
    fields = message.model_dump(exclude={"header", "kind"})
    inner = ", ".join(
        f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in fields.items() if v not in (None, "", [], {})
    )
    return f"{message.header.sender} {message.kind}({inner})"


class SessionRunner:
    """Owns the processes of one session; ``run`` returns the summary dict."""

    def __init__(self, config: SessionConfig, say: Callable[[str], None]) -> None:
        from world_sim.scenario import load_scenario

        self.config = config
        self.say = say
        self.scenario = load_scenario(config.scenario_path)
        self.processes: list[ManagedProcess] = []
        self._users: dict[str, str] = {}  # process name -> its user on the bus
        self._security = None
        self.peak_rss_mb: dict[str, float] = {}
        self.cpu_s: dict[str, float] = {}  # CPU seconds each process used, read before stopping it
        stamp = time.strftime("%Y%m%d-%H%M%S")
        self.mcap_path = config.out_dir / f"{self.scenario.name}-{stamp}.mcap"
        self.view_url: str | None = None

    # -- processes -------------------------------------------------------------------------------
    def _start(self, name: str, *args: str) -> ManagedProcess:
        user = self._users.get(name, name)
        if self._security is not None and user in self._security.client_configs:
            args = (*args, "--zenoh-config", str(self._security.client(user)))  # its credentials only
        process = ManagedProcess(
            name, anchoring_command(*args), self.config.out_dir / f"{name}.log", launcher=self.config.launcher
        )
        self._started(process)
        return process

    def _started(self, process: ManagedProcess) -> None:
        self.processes.append(process)
        if self.config.on_start is not None:
            self.config.on_start(process)

    def _crashed(self) -> list[str]:
        return [f"{p.name} exited with {p.popen.returncode}" for p in self.processes if not p.alive()]

    def _stop_all(self) -> dict[str, int]:
        for process in self.processes:
            if (peak := process.peak_rss_mb()) is not None:
                self.peak_rss_mb[process.name] = round(peak, 1)
            if (cpu := process.cpu_s()) is not None:
                self.cpu_s[process.name] = round(cpu, 2)
        # The agents and the world stop together (each closes its session on SIGTERM), then
        # the recorder, so that its file holds everything they sent, then the router.
        codes = {}
        for names in (("observer", "gesturer", "world", "view"), ("recorder",), ("router",)):
            grace_s = RECORDER_STOP_GRACE_S if names == ("recorder",) else PROCESS_STOP_GRACE_S
            codes |= stop_together([p for p in self.processes if p.name in names], grace_s)
        return codes

    def _start_view(self, endpoint: str) -> ManagedProcess:
        return self._start("view", "view", "--port", str(self.config.view_port), "--connect", endpoint)

    @staticmethod
    def _view_url(view: ManagedProcess) -> str:
        view.wait_for_output("view ready: ", STARTUP_WALL_TIMEOUT_S)
        line = next(line for line in view.output().splitlines() if line.startswith("view ready: "))
        return line.removeprefix("view ready: ").split()[0]

    # -- the session -----------------------------------------------------------------------------
    def run(self) -> dict:
        from protocol.bus_config import BusConfig
        from protocol.zenoh_bus import ZenohBus

        scenario = self.scenario
        gid, oid = scenario.gesturer.agent_id, scenario.observer.agent_id
        self.config.out_dir.mkdir(parents=True, exist_ok=True)
        started = time.monotonic()
        bound = self.config.wall_bound
        startup_timeout_s = min(STARTUP_WALL_TIMEOUT_S, bound.base_s) if bound else STARTUP_WALL_TIMEOUT_S
        outcomes: list[TaskOutcome] = []
        sim_time_s = 0.0
        error: str | None = None
        hung = interrupted = False
        operator: Operator | None = None
        first_tick: float | None = None
        tasks_done: float | None = None
        self._users = {"gesturer": gid, "observer": oid}
        self._security = None
        if self.config.secure:
            from anchoring.security import write_security_files
            from protocol.access import Deployment

            self._security = write_security_files(self.config.out_dir / "security", Deployment((gid,), (oid,)))
        try:
            router, endpoint = start_router(
                self.config.out_dir,
                launcher=self.config.launcher,
                config=self._security.router_config if self._security is not None else None,
            )
            self._started(router)
            self._start(
                "recorder",
                "record",
                "--out",
                str(self.mcap_path),
                "--scenario",
                str(self.config.scenario_path),
                "--connect",
                endpoint,
            )
            # Everything starts at once once the router listens: the world holds its first tick
            # until the recorder (subscribed before its token appears), both agents and the
            # operator are present, so the recording still holds the whole session.
            view = self._start_view(endpoint) if self.config.view_port is not None else None
            self._start(
                "world",
                "world",
                "--scenario",
                str(self.config.scenario_path),
                "--rate",
                self.config.rate,
                "--wait-for",
                f"{gid},{oid},{OPERATOR_ID},{RECORDER_ID}",
                "--lockstep",
                f"{gid},{oid},{OPERATOR_ID}",
                "--connect",
                endpoint,
            )
            self._start(
                "gesturer",
                "gesturer",
                "--scenario",
                str(self.config.scenario_path),
                "--connect",
                endpoint,
                *self.config.gesturer_args,
            )
            self._start("observer", "observer", "--connect", endpoint, *self.config.observer_args)
            if view is not None:
                self.view_url = self._view_url(view)
                self.say(f"live view: {self.view_url} (Foxglove: Open connection, Foxglove WebSocket)")
            operator_config = self._security.client(OPERATOR_ID) if self._security is not None else None
            with ZenohBus(BusConfig(mode="client", connect=[endpoint], zenoh_config_file=operator_config)) as bus:
                operator = Operator(
                    bus,
                    self.say,
                    self._crashed,
                    (lambda sim_s: bound.deadline(started, sim_s)) if bound else None,
                    self.config.should_stop,
                )
                operator.wait_for_agents([gid, oid, RECORDER_ID], startup_timeout_s)
                first_tick = time.monotonic()
                self.say(
                    f"all processes up (router, recorder, world, {gid}, {oid}); running {len(scenario.tasks)} tasks"
                )
                operator.run_scenario_tasks(scenario, outcomes)
                tasks_done = time.monotonic()
                operator.close()
        except KeyboardInterrupt:
            interrupted = True
            error = "interrupted (Ctrl-C); every process stopped, the recording closed"
            self.say(error)
        except Exception as failure:  # noqa: BLE001 - reported in the summary; processes are stopped below
            hung = isinstance(failure, TimeoutError)  # SessionHung, or no tick / agents not up in time
            error = f"{type(failure).__name__}: {failure}"
            self.say(f"session failed: {error}")
        finally:
            if operator is not None:
                sim_time_s = operator.sim_time_ns / 1e9
            crashed_before_stop = self._crashed()
            stopping = time.monotonic()
            codes = self._stop_all()
            stopped = time.monotonic()
        unclean = {name: code for name, code in codes.items() if code != 0}
        from world_sim.scenario import AGENT_ACTIONS

        success = (
            bool(outcomes)
            and all(o.success and o.picked_correct for o in outcomes)
            and len(outcomes) == sum(t.action in AGENT_ACTIONS for t in scenario.tasks)
            and not crashed_before_stop
            and not unclean
            and error is None
        )
        return {
            "success": success,
            "scenario": str(self.config.scenario_path),
            "wall_time_s": round(time.monotonic() - started, 2),
            "sim_time_s": round(sim_time_s, 3),
            "mcap": str(self.mcap_path),
            "view": self.view_url,
            "tasks": [o.__dict__ for o in outcomes],
            "crashed": crashed_before_stop,
            "hung": hung,
            "interrupted": interrupted,
            "exit_codes": codes,
            "logs": str(self.config.out_dir),
            "error": error,
            "timings_s": {
                "startup": None if first_tick is None else round(first_tick - started, 3),
                "running": None if first_tick is None else round((tasks_done or stopping) - first_tick, 3),
                "stopping": round(stopped - stopping, 3),
            },
            "peak_rss_mb": self.peak_rss_mb,
            "cpu_s": self.cpu_s,
        }


class Operator:
    """The session's operator on the bus: tasks to the observer, shuffles, progress, truth.

    It is a lockstep participant (P-4.3): the world waits for it from tick 0 (which the world
    publishes when it sees the first task, P-4.14), and it acts (sends a task, asks for a
    shuffle) only at a tick it has not yet acknowledged, so every task starts at the same
    simulation time on every run and machine, however late it connected.
    """

    def __init__(
        self,
        bus,
        say: Callable[[str], None],
        crashed: Callable[[], list[str]],
        wall_deadline: Callable[[float], float] | None = None,
        should_stop: Callable[[], bool] | None = None,
        task_prefix: str = "task",
    ) -> None:
        """``wall_deadline(sim_s)``: the monotonic time by which the session must be done,
        given how much simulated time has passed (SessionHung after it); ``should_stop``:
        polled about twice a second, True ends the session (SessionStopped); ``task_prefix``:
        task ids are ``{task_prefix}-1``, ``-2``... (an operator that may meet an observer
        that already ran tasks makes it unique per run: the observer ignores ids it has seen)."""
        from agents.runtime.shell import AgentShell

        self.bus = bus
        self.say = say
        self.crashed = crashed
        self.wall_deadline = wall_deadline
        self.should_stop = should_stop
        self.task_prefix = task_prefix
        self._stop_polled = 0.0
        self._present: set[str] = set()
        self._watched: set[str] = set()
        keys = bus.keys
        self.shell = AgentShell(bus, OPERATOR_ID, "operator", wake_keys={"tasks": keys.task(OPERATOR_ID)})
        self.link = bus.subscribe(keys.link_all(), capacity=10_000)
        self.results = bus.subscribe(keys.tasks_all(), capacity=1000)
        self.truth = bus.subscribe(keys.truth_events(), capacity=1000)
        self.presence = bus.watch_presence(keys.presence_all())
        self.shell.open()

    @property
    def sim_time_ns(self) -> int:
        return self.shell.now_ns

    def close(self) -> None:
        self.shell.close()

    def pump(self) -> None:
        """Progress lines; fail fast when a process has died."""
        self.shell.take("tasks")
        for sample in self.link.drain():
            try:
                message = sample.decode("link")
            except Exception:  # noqa: BLE001 - progress display only; the recorder keeps the bytes
                continue
            self.say(f"[{message.header.stamp_ns / 1e9:8.2f} s] {_describe(message)}")
        dead = self.crashed()
        if dead:
            raise RuntimeError("process died: " + "; ".join(dead))
        self._take_presence()
        self.watch()

    def _take_presence(self) -> None:
        """PeerGone when the world's token (P-3.4) or a watched agent's token (P-3.2) went."""
        for event in self.presence.drain():
            if event.agent_id is None:
                continue
            if event.alive:
                self._present.add(event.agent_id)
            else:
                self._present.discard(event.agent_id)
                if event.agent_id in self._watched:
                    raise PeerGone(f"{event.agent_id} is gone (its liveliness token disappeared, P-3.2)")
        if self.shell.world_lost():
            raise PeerGone("the world is gone (its liveliness token disappeared, P-3.4)")

    def watch(self) -> None:
        """SessionHung past the wall-clock bound; SessionStopped when asked to stop."""
        now = time.monotonic()
        if self.wall_deadline is not None and now > self.wall_deadline(self.sim_time_ns / 1e9):
            raise SessionHung(f"hung: the wall-clock bound passed at {self.sim_time_ns / 1e9:.1f} s simulated")
        if self.should_stop is not None and now - self._stop_polled > 0.5:
            self._stop_polled = now
            if self.should_stop():
                raise SessionStopped

    def next_tick(self, deadline: float, waiting_for: str) -> None:
        """Acknowledge the current tick (if any) and wait for the next Clock."""
        self.watch()
        self.shell.ack()
        while True:
            seen = self.bus.doorbell.rings
            if self.shell.update_clock():
                return
            self.pump()
            if time.monotonic() > deadline:
                raise TimeoutError(f"no clock tick while waiting for {waiting_for}")
            self.bus.wait_for_input(0.1, seen)

    def wait_for_agents(self, agent_ids: list[str], timeout_s: float) -> None:
        """Until every agent's token is present. The world publishes tick 0 only when it sees
        the first task (P-4.14), so the session starts with the first task whenever this
        operator connected; a world started with ``--start now`` may be ticking already."""
        deadline = time.monotonic() + timeout_s
        while not set(agent_ids) <= self._present:
            if time.monotonic() > deadline:
                raise TimeoutError(f"agents not up: {sorted(set(agent_ids) - self._present)}")
            seen = self.bus.doorbell.rings
            self.pump()
            self.bus.wait_for_input(0.1, seen)
        self._watched |= set(agent_ids)
        self.shell.update_clock()

    def run_scenario_tasks(self, scenario, outcomes: list[TaskOutcome] | None = None) -> list[TaskOutcome]:
        """The scenario's tasks in order (pick-ups to its observer, shuffles to the world's
        experimenter), stopping at the first failed pick-up. ``outcomes`` collects them as
        they end, so a caller interrupted midway still has the finished ones."""
        outcomes = [] if outcomes is None else outcomes
        for task in scenario.tasks:
            if task.action == "shuffle":
                self.shuffle(scenario.seed + task.seed_offset)
                continue
            outcome = self.run_task(
                scenario.observer.agent_id,
                f"{self.task_prefix}-{len(outcomes) + 1}",
                task.symbol,
                TASK_WALL_TIMEOUT_S,
                action=task.action,
                at_m=getattr(task, "at_m", None),
            )
            outcomes.append(outcome)
            if not outcome.success:
                break
        self.pump()
        return outcomes

    def shuffle(self, seed: int) -> None:
        """The experimenter moves the objects, answered at this (unacknowledged) tick (P-4.8)."""
        from protocol.messages import ExperimenterResult, ShuffleObjects

        self.pump()
        replies = self.bus.request(
            self.bus.keys.experimenter(), ShuffleObjects(header=self.shell.header(), seed=seed), 60.0
        )
        result = next((r.message for r in replies if isinstance(r.message, ExperimenterResult)), None)
        if result is None or not result.ok:
            raise RuntimeError(f"shuffle failed: {result.reason if result else replies}")
        self.say(f"experimenter shuffled the objects (seed {seed})")

    def run_task(
        self,
        observer_id: str,
        task_id: str,
        symbol: str | None,
        timeout_s: float,
        *,
        action: TaskAction = "pick_up",
        at_m: tuple[float, float] | None = None,
    ) -> TaskOutcome:
        """Send one task and judge it from truth: a pick-up picked ``symbol``; a place put
        ``symbol`` (or what was carried) down within PLACE_TOLERANCE_M of ``at_m``; a bring both."""
        from protocol.messages import TaskRequest, TaskResult, TruthEvent
        from protocol.messages.geometry import Point2D

        self.pump()
        for _ in self.truth.drain():
            pass
        at = None if at_m is None else Point2D(x_m=at_m[0], y_m=at_m[1])
        self.shell.publish(
            self.bus.keys.task(observer_id),
            TaskRequest(header=self.shell.header(), task_id=task_id, action=action, symbol=symbol, at=at),
        )
        where = "" if at_m is None else f" at ({at_m[0]:.2f}, {at_m[1]:.2f})"
        self.say(f"task {task_id}: {observer_id}, {action.replace('_', ' ')} {symbol or 'what it carries'!r}{where}")
        deadline = time.monotonic() + timeout_s
        result = None
        picked: str | None = None
        placed: tuple[str | None, tuple[float, float] | None] | None = None
        while result is None:
            self.next_tick(deadline, f"the result of {task_id}")
            for sample in self.results.drain():
                if sample.key != self.bus.keys.task_result(observer_id):
                    continue
                message = sample.decode("tasks")
                if isinstance(message, TaskResult) and message.task_id == task_id:
                    result = message
        success = result.outcome == "succeeded"
        # The world's truth event and the observer's result travel on different keys from
        # different processes, so the result may overtake the event: wait for it a little,
        # without acknowledging the tick, so no simulation time passes meanwhile.
        truth_deadline = time.monotonic() + (TRUTH_WAIT_S if success else 0.0)
        while True:
            sample = self.truth.get(timeout_s=0.05)
            if sample is not None:
                event = sample.decode("truth")
                if isinstance(event, TruthEvent) and event.event == "pick" and event.agent_id == observer_id:
                    picked = event.symbol
                if isinstance(event, TruthEvent) and event.event == "place" and event.agent_id == observer_id:
                    placed = (event.symbol, None if event.at is None else (event.at.x_m, event.at.y_m))
            elif time.monotonic() > truth_deadline or (picked if action == "pick_up" else placed) is not None:
                break
        correct = _judged(action, symbol, at_m, picked, placed) if success else None
        self.say(
            f"task {task_id}: {result.outcome}, gesture {'used' if result.used_gesture else 'not used'}, "
            f"{result.attempts} attempts, {result.rounds} rounds, {result.sim_time_s:.1f} s sim; "
            f"picked {picked!r} ({'right' if correct else 'WRONG' if correct is False else 'n/a'} object, from truth)"
        )
        return TaskOutcome(
            action=action,
            placed_symbol=None if placed is None else placed[0],
            placed_at_m=None if placed is None else placed[1],
            symbol=symbol or (None if placed is None else placed[0]) or "",
            success=success,
            used_gesture=result.used_gesture,
            attempts=result.attempts,
            rounds=result.rounds,
            sim_time_s=result.sim_time_s,
            picked_correct=correct,
            picked_symbol=picked,
            reason=result.reason,
        )


PLACE_TOLERANCE_M = 0.05  # a place lands within this of the asked point (the world puts it exactly there)


def _judged(
    action: str,
    symbol: str | None,
    at_m: tuple[float, float] | None,
    picked: str | None,
    placed: tuple[str | None, tuple[float, float] | None] | None,
) -> bool:
    """Whether truth says the task did what was asked (P-9.2): the right object picked
    (pick_up, bring), the right one put down at the point (place, bring)."""
    if action == "pick_up":
        return picked == symbol
    if placed is None or (symbol is not None and placed[0] != symbol):
        return False
    if at_m is not None and (placed[1] is None or math.dist(placed[1], at_m) > PLACE_TOLERANCE_M):
        return False
    return action != "bring" or picked == symbol


def write_summary(summary: dict, path: Path | None) -> str:
    text = json.dumps(summary, indent=2)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + "\n", encoding="utf-8")
    return text
