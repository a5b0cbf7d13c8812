"""A live session for the fault tests: a router, the world and both real agents as OS processes,
every bus connection with a short lease, and the operator in the test's own process
(anchoring/session.py's Operator), so a test can inject a fault between two tasks and then
check that the next task ends with a typed result within a bound.

The lease (``LEASE_MS``) is what a stopped or paused process is detected by: the router
drops a client silent for its lease, a client drops a router silent for the router's. With
1 s instead of Zenoh's 10 s, a stop "past the lease" takes seconds.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from anchoring.processes import ManagedProcess, anchoring_command, start_router
from anchoring.session import Operator, PeerGone, TaskOutcome
from protocol.bus_config import BusConfig
from protocol.zenoh_bus import ZenohBus

from ..compose_config import REPO

LEASE_MS = 1000
SCENARIO = REPO / "scenarios" / "demo.yaml"
AGENTS = ("gesturer", "observer")
UP_S = 120.0  # start-up of the world and the agents on a loaded 2-core machine
TASK_WALL_S = 180.0  # one pick-up with a dialogue at --rate max, loaded machine (about 10-30 s measured)


def lease_config(directory: Path, lease_ms: int = LEASE_MS) -> Path:
    """A native Zenoh configuration that only shortens the lease (keep-alives 4 per lease)."""
    path = directory / f"lease-{lease_ms}.json5"
    path.write_text(f"{{transport: {{link: {{tx: {{lease: {lease_ms}, keep_alive: 4}}}}}}}}", encoding="utf-8")
    return path


@dataclass
class LiveSession:
    """Router, world, gesturer and observer; ``operator()`` gives an Operator on the test's bus.

    ``connect``: the endpoint the agents connect to (the router's by default; a relay's in the
    network-fault tests); ``wrap``: a prefix for the agents' command lines (``ip netns exec NS``)."""

    directory: Path
    connect: str | None = None
    port: int = 0
    wrap: Sequence[str] = ()
    lease_ms: int | None = LEASE_MS
    """None: Zenoh's own lease (10 s), for links that lose packets (a 1 s lease would drop them)."""
    processes: dict[str, ManagedProcess] = field(default_factory=dict)
    lease: Path | None = None
    endpoint: str = ""
    bus: ZenohBus | None = None
    _operator: Operator | None = None

    def start(self) -> LiveSession:
        self.lease = None if self.lease_ms is None else lease_config(self.directory, self.lease_ms)
        lease_args = () if self.lease is None else ("--zenoh-config", str(self.lease))
        self.start_router()
        common = ("--connect", self.connect or self.endpoint, *lease_args)
        world_common = ("--connect", self.endpoint, *lease_args)
        participants = ",".join((*AGENTS, "operator"))
        self._spawn(
            "world",
            anchoring_command(
                "world",
                "--scenario",
                str(SCENARIO),
                "--rate",
                "max",
                "--wait-for",
                participants,
                "--lockstep",
                participants,
                *world_common,
            ),
        )
        self._spawn("gesturer", [*self.wrap, *anchoring_command("gesturer", "--scenario", str(SCENARIO), *common)])
        self._spawn(
            "observer",
            [*self.wrap, *anchoring_command("observer", "--store", str(self.store), *common)],
        )
        self.bus = ZenohBus(BusConfig(connect=[self.endpoint], zenoh_config_file=self.lease))
        self.operator().wait_for_agents(list(AGENTS), UP_S)
        return self

    @property
    def store(self) -> Path:
        return self.directory / "anchors.json"

    def start_router(self) -> None:
        """The router, on the same port when started again (a restart, not a new deployment)."""
        router, self.endpoint = start_router(self.directory, port=self.port or None, config=self.lease)
        self.port = int(self.endpoint.rsplit(":", 1)[1])
        self.processes["router"] = router

    def restart_router(self) -> None:
        """SIGKILL the router and start a new one on its port (no SIGTERM: nothing closes cleanly)."""
        old = self.processes.pop("router")  # not a dead process of the session from here on
        old.kill(signal.SIGKILL)
        old.stop()
        self.start_router()

    def _spawn(self, name: str, argv: list[str]) -> ManagedProcess:
        count = sum(1 for p in self.directory.glob(f"{name}*.log"))
        process = ManagedProcess(name, argv, self.directory / f"{name}-{count}.log", cwd=REPO)
        self.processes[name] = process
        return process

    def dead(self) -> list[str]:
        # A snapshot: the fault's timer thread swaps the router in this dict meanwhile.
        running = list(self.processes.items())
        return [f"{n} exited with {p.popen.returncode}" for n, p in running if not p.alive()]

    def operator(self) -> Operator:
        """The session's operator; a new one (with a new token) after the old one saw a loss."""
        if self._operator is None:
            assert self.bus is not None, "start the session first"
            self._operator = Operator(self.bus, lambda _text: None, self.dead)
        return self._operator

    def drop_operator(self) -> None:
        if self._operator is not None:
            self._operator.close()
            self._operator = None

    def run_task(self, task_id: str, symbol: str, bound_s: float = TASK_WALL_S) -> tuple[TaskOutcome | str, float]:
        """The task's outcome, or the operator's reason when it ended without one (PeerGone),
        and the wall seconds it took; fails when nothing ended it within ``bound_s``."""
        started = time.monotonic()
        try:
            outcome: TaskOutcome | str = self.operator().run_task("observer", task_id, symbol, bound_s)
        except PeerGone as gone:
            self.drop_operator()
            outcome = str(gone)
        return outcome, time.monotonic() - started

    def wait_until_present(self, agents: Sequence[str], bound_s: float, steady_s: float = 0.0) -> float:
        """Seconds until a fresh operator saw every agent's and the world's token (after a fault)
        and each agent answered; with ``steady_s``, until the tokens then stayed for that long
        (a router resumed after a pause still drops, within its lease, the sessions it held
        through the pause: a token seen before that may be one about to go)."""
        started = time.monotonic()
        deadline = started + bound_s
        while True:
            self.drop_operator()
            try:
                self.operator().wait_for_agents(list(agents), max(0.0, deadline - time.monotonic()))
                self._wait_answering(agents, deadline)
                self._steady(steady_s)
                break
            except PeerGone:
                # this process's own session was dropped by the fault too: a fresh operator made
                # before it is back sees the world's token go, and the next one does not
                if time.monotonic() > deadline:
                    raise
        return time.monotonic() - started

    def _steady(self, steady_s: float) -> None:
        """PeerGone if a token the operator watches goes within ``steady_s``."""
        until = time.monotonic() + steady_s
        while time.monotonic() < until:
            assert self.bus is not None, "start the session first"
            seen = self.bus.doorbell.rings
            self.operator().pump()
            self.bus.wait_for_input(min(0.1, max(0.0, until - time.monotonic())), seen)

    def _wait_answering(self, agents: Sequence[str], deadline: float) -> None:
        """Until each agent answers its info queryable (P-8.4): a token seen again says its session
        is back, an answer that its declarations reached the new router too (a router restart:
        a link message sent before the peer's subscriber is there again is lost)."""
        from protocol.messages import AgentInfo, InfoRequest
        from protocol.version import PROTOCOL_MINOR

        assert self.bus is not None, "start the session first"
        for agent in agents:
            while True:
                request = InfoRequest(header=self.operator().shell.header(), protocol_minor=PROTOCOL_MINOR)
                replies = self.bus.request(self.bus.keys.info(agent), request, 1.0)
                if any(isinstance(r.message, AgentInfo) for r in replies):
                    break
                if time.monotonic() > deadline:
                    raise TimeoutError(f"{agent} did not answer its info queryable after the fault")

    def presence_changes(self) -> Callable[[], list[tuple[str, bool]]]:
        """From now on, every (agent, alive) change of the agents' tokens; call the result to
        read them (in order)."""
        assert self.bus is not None, "start the session first"
        watcher = self.bus.watch_presence(self.bus.keys.presence_all())
        for _ in watcher.drain():  # the history: who is there now
            pass
        changes: list[tuple[str, bool]] = []

        def read() -> list[tuple[str, bool]]:
            changes.extend((e.agent_id, e.alive) for e in watcher.drain() if e.agent_id)
            return list(changes)

        return read

    def stop(self) -> None:
        self.drop_operator()
        if self.bus is not None:
            self.bus.close()
        for process in reversed(list(self.processes.values())):
            process.kill(signal.SIGCONT)
            process.stop()


def poll(condition: Callable[[], bool], bound_s: float, what: str) -> float:
    """Seconds until ``condition`` held; fails past ``bound_s``."""
    started = time.monotonic()
    while not condition():
        assert time.monotonic() - started < bound_s, f"no {what} within {bound_s} s"
        time.sleep(0.02)
    return time.monotonic() - started
