"""What a run needs around the implementation under test (IUT): a Zenoh router (or an
existing one), the world simulator with the kit's participants in its lockstep, the kit's
bus, and the IUT itself when the kit starts it (``--spawn``), restarted if it dies.

The scenario is the real one (default scenarios/demo.yaml), rewritten only to give the
robot the IUT plays the IUT's agent id and the other robot the kit's.
"""

from __future__ import annotations

import contextlib
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from anchoring.processes import ManagedProcess, anchoring_command, start_router
from conformance.kit import Kit, Participant

ROOT = Path(__file__).resolve().parents[1]
DEMO_SCENARIO = ROOT / "scenarios" / "demo.yaml"
STARTUP_WALL_S = 120.0


@dataclass
class RunOptions:
    role: str
    agent_id: str
    spawn: str | None = None
    connect: str | None = None
    cases: str | None = None
    report_dir: Path = Path("out/conformance")
    scenario: Path = DEMO_SCENARIO
    implementation: str | None = None  # the name in the report (default: the spawn command)
    wall_scale: float = 1.0
    restart: bool = True  # restart a spawned IUT that died, so later cases can run

    @property
    def name(self) -> str:
        if self.implementation:
            return self.implementation
        if self.spawn:
            return " ".join(shlex.split(self.spawn)[:4])
        return f"{self.role} {self.agent_id}"


def kit_ids(role: str, iut_id: str) -> dict[str, str]:
    """The agent ids the kit plays: the other robot, a second peer, the operator."""

    def fresh(name: str) -> str:
        return name if name != iut_id else f"kit-{name}"

    if role == "gesturer":
        return {"peer": fresh("observer"), "peer2": fresh("observer2"), "operator": fresh("operator")}
    return {"peer": fresh("gesturer"), "peer2": fresh("gesturer2"), "operator": fresh("operator")}


@dataclass
class Deployment:
    options: RunOptions
    log_dir: Path
    processes: list[ManagedProcess] = field(default_factory=list)
    iut: ManagedProcess | None = None
    endpoint: str = ""
    kit: Kit | None = None
    scenario_path: Path | None = None
    iut_starts: int = 0
    expected_exit: bool = False  # a case stopped the IUT on purpose
    task_results: list = field(default_factory=list)  # TaskResults (or DecodeErrors) from the IUT's result key
    anchored: set[str] = field(default_factory=set)  # symbols an observer under test has stored this run
    absent_symbol: str | None = None  # a gesturer under test knows it, but it is not on the floor
    iut_minor: int = 0  # the protocol minor version the IUT announced (P-8.4); 0 until asked
    lockstep_seen: list = field(default_factory=list)  # the IUT's lockstep reports (seq checks, P-2.2)
    iut_joints: list = field(default_factory=list)  # JointStates of the IUT's robot (the arm's timing, P-5.5)
    _rest_joints: dict[str, float] | None = None

    def start(self) -> None:
        from protocol.bus_config import BusConfig
        from protocol.zenoh_bus import ZenohBus

        options = self.options
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.ids = kit_ids(options.role, options.agent_id)
        self.scenario_path = self._write_scenario()
        if options.connect:
            self.endpoint = options.connect
        else:
            router, self.endpoint = start_router(self.log_dir)
            self.processes.append(router)
        played = [self.ids["peer"], self.ids["peer2"]] + ([self.ids["operator"]] if options.role == "observer" else [])
        lockstep = ",".join([options.agent_id, *played])
        world = ManagedProcess(
            "world",
            anchoring_command(
                "world",
                "--scenario",
                str(self.scenario_path),
                "--rate",
                "max",
                "--lockstep",
                lockstep,
                "--wait-for",
                lockstep,
                "--start",
                "now",  # the cases need ticks before any task (the default waits for the first one, P-4.14)
                "--mode",
                "client",
                "--connect",
                self.endpoint,
            ),
            self.log_dir / "world.log",
        )
        self.processes.append(world)
        world.wait_for_output("ready", STARTUP_WALL_S)
        bus = ZenohBus(BusConfig(mode="client", connect=[self.endpoint]))
        self.kit = Kit(bus, wall_scale=options.wall_scale)
        peer_role = "observer" if options.role == "gesturer" else "gesturer"
        symbols = tuple(self.scenario["gesturer"].get("known_symbols", [])) if peer_role == "gesturer" else ()
        self.kit.add(self.ids["peer"], peer_role, symbols)
        self.kit.add(self.ids["peer2"], peer_role, symbols)
        self.kit.watch_log(options.agent_id)
        self._watch_iut()
        if options.role == "observer":
            self._play_gesturer_and_operator()
        self.kit.open()
        if options.spawn:
            self.start_iut()
        self.wait_present(STARTUP_WALL_S)
        self.iut_minor = self.ask_minor()

    def ask_minor(self) -> int:
        """The minor version the IUT speaks: AgentInfo.protocol_minor in answer to a 1.1
        InfoRequest (P-8.4); 0 (protocol 1.0) when it refuses the request or gives none."""
        from protocol.messages import AgentInfo, InfoRequest
        from protocol.version import PROTOCOL_MINOR

        assert self.kit is not None
        request = InfoRequest(header=self.peer.header(), protocol_minor=PROTOCOL_MINOR)
        replies = self.kit.bus.request(self.kit.bus.keys.info(self.options.agent_id), request, 10.0)
        infos = [r.message for r in replies if isinstance(r.message, AgentInfo)]
        return (infos[0].protocol_minor or 0) if infos else 0

    def iut_rest_joints(self) -> dict[str, float]:
        """The IUT robot's joints at rest, from the world's description of it (P-6.7); {} when
        the world gives none (a 1.0 world)."""
        if self._rest_joints is None:
            from agents.runtime.world_model import StartupError, fetch_description

            assert self.kit is not None
            try:
                description = fetch_description(self.kit.bus, self.options.agent_id, 10.0)
            except StartupError:
                self._rest_joints = {}
            else:
                self._rest_joints = {j.name: j.rest_rad for arm in description.arms for j in arm.joints}
        return self._rest_joints

    def _watch_iut(self) -> None:
        """The IUT's lockstep reports and task results: not the kit's wake keys, watched."""
        from protocol.codec import DecodeError, decode
        from protocol.messages import JointState, Message, ProtocolError, TaskResult

        assert self.kit is not None
        kit = self.kit
        keys = kit.bus.keys

        def on_joints(sample) -> None:
            with contextlib.suppress(DecodeError):  # the world's; a bad one would be the world's fault
                message = decode(sample.payload, sample.encoding, "state")
                if isinstance(message, JointState):
                    self.iut_joints.append(message)

        def on_lockstep(sample) -> None:
            with contextlib.suppress(DecodeError):  # a bad report stalls the world; the cases notice that
                self.lockstep_seen.append(decode(sample.payload, sample.encoding, "lockstep"))

        def on_result(sample) -> None:
            try:
                message = decode(sample.payload, sample.encoding, "tasks")
            except DecodeError as error:
                kit.record(kit.now_ns, "<-", sample.key, "undecodable", str(error))
                self.task_results.append(error)
                return
            kit.record(
                message.header.stamp_ns if isinstance(message, Message) else kit.now_ns,
                "<-",
                sample.key,
                getattr(message, "kind", "?"),
                message.model_dump_json()[:400],
            )
            if isinstance(message, (TaskResult, ProtocolError)):
                self.task_results.append(message)

        self.kit.watch(keys.lockstep(self.options.agent_id), on_lockstep)
        self.kit.watch(keys.task_result(self.options.agent_id), on_result)
        self.kit.watch(keys.state_joints(self.options.agent_id), on_joints)

    def _play_gesturer_and_operator(self) -> None:
        """For an observer under test: the peer drives the GA's robot, the operator sends tasks
        and the kit collects TaskResults (not a wake key: it watches them)."""
        from agents.runtime.world_model import fetch_description, fetch_prior_map
        from conformance.gesturer_play import PlayedGesturer
        from protocol.codec import DecodeError, decode
        from protocol.kinematics import body_from_description
        from protocol.messages import PositioningPose

        assert self.kit is not None
        keys = self.kit.bus.keys
        self.kit.add(self.ids["operator"], "operator")
        # The kit's gesturer knows its body and the room as any agent does: from the world (P-6.7, P-6.8).
        body = body_from_description(fetch_description(self.kit.bus, self.ids["peer"], STARTUP_WALL_S))
        room = fetch_prior_map(self.kit.bus, STARTUP_WALL_S)
        self.gesturer = PlayedGesturer.from_scenario(self.peer, self.scenario, body, room)

        def on_positioning(sample) -> None:
            try:
                message = decode(sample.payload, sample.encoding, "ips")
            except DecodeError:
                return
            if isinstance(message, PositioningPose):
                self.gesturer.on_positioning(message)

        self.kit.watch(keys.ips(self.ids["peer"]), on_positioning)

    @property
    def operator(self) -> Participant:
        assert self.kit is not None
        return self.kit.participants[self.ids["operator"]]

    def _write_scenario(self) -> Path:
        document = yaml.safe_load(Path(self.options.scenario).read_text(encoding="utf-8"))
        mine, other = ("gesturer", "observer") if self.options.role == "gesturer" else ("observer", "gesturer")
        document.setdefault(mine, {})["agent_id"] = self.options.agent_id
        document.setdefault(other, {})["agent_id"] = self.ids["peer"]
        if self.options.role == "gesturer":
            self._take_one_object_away(document)
        self.scenario = document
        path = self.log_dir / "scenario.yaml"
        path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
        return path

    def _take_one_object_away(self, document: dict) -> None:
        """For a gesturer under test: one symbol it knows is not on the floor, so that a
        ShowRequest for it must end in not_found (P-5.2, P-5.3). The dialogue cases use others."""
        from conformance.gesturer_cases import SYMBOL

        on_floor = [o.get("symbol") for o in document.get("objects", [])]
        known = document.get("gesturer", {}).get("known_symbols", [])
        candidates = [s for s in known if s != SYMBOL and s in on_floor]
        if candidates and len(on_floor) > 1:
            self.absent_symbol = candidates[-1]
            document["objects"] = [o for o in document["objects"] if o.get("symbol") != self.absent_symbol]

    # -- the implementation under test --------------------------------------------------------
    def spawn_argv(self) -> list[str]:
        values = {
            "endpoint": self.endpoint,
            "agent_id": self.options.agent_id,
            "scenario": str(self.scenario_path),
            "python": sys.executable,
            "store": str(self.log_dir / f"store-{self.iut_starts}.json"),
            "peer_id": self.ids["peer"],
            "log_dir": str(self.log_dir),
        }
        argv = [part.format(**values) for part in shlex.split(self.options.spawn or "")]
        if argv and argv[0] == "anchoring":  # this interpreter's package, whatever PATH says
            argv = anchoring_command(*argv[1:])
        return argv

    def start_iut(self) -> None:
        self.iut_starts += 1
        env = {"ANCHORING_ZENOH_MODE": "client", "ANCHORING_ZENOH_CONNECT": self.endpoint, "PYTHONUNBUFFERED": "1"}
        self.iut = ManagedProcess(
            "iut", self.spawn_argv(), self.log_dir / f"iut-{self.iut_starts}.log", env=env, cwd=ROOT
        )

    def iut_alive(self) -> bool:
        return self.iut is None or self.iut.alive()

    def present(self) -> bool:
        from protocol.bus import poll_until

        assert self.kit is not None
        keys = self.kit.bus.keys
        watcher = self.kit.bus.watch_presence(keys.presence(self.options.agent_id))
        try:
            return poll_until(lambda: any(e.alive for e in watcher.drain()), 2.0)
        finally:
            watcher.close()

    def wait_present(self, timeout_s: float) -> None:
        """Until the IUT's liveliness token is there (P-3.1) and the world's first tick came."""
        assert self.kit is not None
        kit = self.kit
        keys = self.kit.bus.keys
        watcher = self.kit.bus.watch_presence(keys.presence(self.options.agent_id))
        deadline = time.monotonic() + timeout_s * self.options.wall_scale
        try:
            while not any(e.alive for e in watcher.drain()):
                if self.iut is not None and not self.iut.alive():
                    raise RuntimeError(
                        f"the implementation exited ({self.iut.popen.returncode}) before it appeared:\n"
                        f"{self.iut.output()[-3000:]}"
                    )
                if time.monotonic() > deadline:
                    raise TimeoutError(
                        f"no liveliness token {keys.presence(self.options.agent_id)} within {timeout_s} s"
                    )
                self.kit.pump()
                self.kit.bus.wait_for_input(0.1)
        finally:
            watcher.close()
        self.kit.wait_for(
            lambda: kit.now_ns >= 0 and all(p.shell.tick >= 0 for p in kit.participants.values()),
            "the world's first tick",
            timeout_s,
        )

    def restart_iut(self) -> None:
        if self.iut is not None:
            self.iut.stop()
        self.start_iut()
        self.wait_present(STARTUP_WALL_S)

    @property
    def peer(self) -> Participant:
        assert self.kit is not None
        return self.kit.participants[self.ids["peer"]]

    @property
    def peer2(self) -> Participant:
        assert self.kit is not None
        return self.kit.participants[self.ids["peer2"]]

    def logs(self) -> str:
        procs = self.processes + ([self.iut] if self.iut else [])
        return "\n".join(f"--- {p.name}\n{p.output()[-2000:]}" for p in procs)

    def stop(self) -> None:
        try:
            if self.kit is not None:
                self.kit.close()
                self.kit.bus.close()
        finally:
            if self.iut is not None:
                self.iut.stop()
            for process in reversed(self.processes):
                process.stop()
