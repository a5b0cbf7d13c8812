"""`anchoring router`, `anchoring world` and `anchoring gesturer` as processes; the test plays the
observer over Zenoh (a lockstep participant, agents/runtime/scripted_peer.py).

The checks of the gesture are made FROM TRUTH by the test (world/truth/state), never by the
agent: the GA stands at the pose its published plan chose, and the arm direction executed in
the world (truth joint positions + the described arm's forward kinematics) passes within the
planner's assumed accuracy (1 / sqrt(kappa), the vMF spread) of the target's true centroid.
The processes are started once for the module (the world takes seconds to come up) and every
one is stopped by the fixture; the last test stops the gesturer itself with SIGTERM.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from agents.gesturer.ik import angle_to_target_rad
from agents.runtime.scripted_peer import ScriptedPeer, scripted_observer
from anchoring.processes import ManagedProcess, anchoring_command, start_router
from protocol.bus_config import BusConfig
from protocol.messages import (
    AgentInfo,
    ConversationEnd,
    InfoRequest,
    ObservationResult,
    PleasePoint,
    ProtocolError,
    ShowRequest,
    TruthState,
)
from protocol.messages.geometry import PlanarPose
from tests.described import gesturer_body

pytestmark = pytest.mark.process

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo.yaml"
KAPPA = 65.0  # the gesturer's default; the planner's pointing model
STARTUP_S = 60.0


class Deployment:
    def __init__(self, log_dir: Path) -> None:
        from protocol.zenoh_bus import ZenohBus

        self.processes: list[ManagedProcess] = []
        self.router, endpoint = start_router(log_dir)
        self.processes.append(self.router)
        client = ("--mode", "client", "--connect", endpoint)
        self.world = self._start(
            "world",
            log_dir,
            "world",
            "--scenario",
            str(DEMO),
            "--rate",
            "max",
            "--wait-for",
            "gesturer,observer",
            *client,
        )
        self.gesturer = self._start("gesturer", log_dir, "gesturer", "--scenario", str(DEMO), *client)
        self.world.wait_for_output("ready", STARTUP_S)
        self.gesturer.wait_for_output("ready", STARTUP_S)
        self.bus = ZenohBus(BusConfig(mode="client", connect=[endpoint]))
        self.observer = scripted_observer(self.bus).open()

    def _start(self, name: str, log_dir: Path, *argv: str) -> ManagedProcess:
        process = ManagedProcess(name, anchoring_command(*argv), log_dir / f"{name}.log")
        self.processes.append(process)
        return process

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.output()[-3000:]}" for p in self.processes)

    def close(self) -> None:
        try:
            self.observer.close()
            self.bus.close()
        finally:
            for process in reversed(self.processes):
                process.stop()


@pytest.fixture(scope="module")
def deployment(tmp_path_factory):
    started = None
    try:
        started = Deployment(tmp_path_factory.mktemp("gesturer_process"))
        yield started
    finally:
        if started is not None:
            started.close()


def _info(deployment: Deployment) -> AgentInfo:
    bus = deployment.bus
    replies = bus.request(bus.keys.info("gesturer"), InfoRequest(header=deployment.observer.shell.header()), 20.0)
    assert len(replies) == 1 and isinstance(replies[0].message, AgentInfo), (replies, deployment.logs())
    return replies[0].message


def _errors(observer: ScriptedPeer) -> list[ProtocolError]:
    return [m for m in observer.inbox if isinstance(m, ProtocolError)]


def test_info_answers_role_and_symbols(deployment):
    info = _info(deployment)
    assert info.role == "gesturer" and info.protocol_version == 1
    assert set(info.symbols) == {"car", "duck", "mug", "teddy", "ball", "block"}
    assert info.busy is False


def test_unknown_symbol_is_refused(deployment):
    observer = deployment.observer
    observer.send(ShowRequest, "observer-unknown", symbol="unicorn")
    reply = observer.wait_message("ShowReply", 30.0)
    assert reply.header.conversation_id == "observer-unknown"
    assert reply.accepted is False and reply.reason == "unknown_symbol"
    assert _info(deployment).busy is False


def test_malformed_link_payload_gets_protocol_error_and_process_survives(deployment):
    observer = deployment.observer
    header = observer.shell.header("observer-bad").model_dump()
    bad = {"header": header, "kind": "ShowRequest", "symbol": 42}  # symbol must be a string
    observer.send_raw(json.dumps(bad).encode(), "application/json;anchoring.ShowRequest")
    error = observer.wait_message("ProtocolError", 30.0)
    assert error.code == "invalid" and "symbol" in error.field_path
    assert deployment.gesturer.alive(), deployment.logs()
    assert _info(deployment).busy is False  # still serving


def test_show_car_moves_to_planned_pose_and_points_at_the_car(deployment):
    observer, cid = deployment.observer, "observer-car"
    observer.send(ShowRequest, cid, symbol="car")
    reply = observer.wait_message("ShowReply", 60.0)
    assert reply.accepted, (reply, deployment.logs())
    ready = observer.wait_message("ReadyToPoint", 120.0)
    assert ready.round == 1 and ready.symbol == "car" and ready.header.conversation_id == cid
    assert _info(deployment).busy is True

    # The GA stands where its last published plan of round 1 put it (truth at ReadyToPoint).
    plans = [p for p in observer.collected["plans"] if p.symbol == "car" and p.header.stamp_ns <= ready.header.stamp_ns]
    assert plans, deployment.logs()
    goal = plans[-1].goal
    ga, car = _bodies(_truth_at(observer.collected["truth"], ready.header.stamp_ns))
    assert math.hypot(ga.x_m - goal.x_m, ga.y_m - goal.y_m) < 0.03
    assert abs(math.remainder(ga.yaw_rad - goal.yaw_rad, math.tau)) < math.radians(2.0)
    assert plans[-1].predicted_success > 0.5

    observer.send(PleasePoint, cid, round=1, attempt=1)
    start = observer.wait_message("GestureStart", 60.0)
    assert (start.round, start.attempt, start.arm) == (1, 1, ready.arm)
    done = observer.wait_message("PointingDone", 60.0)
    assert done.symbol == "car" and done.header.stamp_ns - start.header.stamp_ns >= int(start.hold_s * 1e9)

    # The executed gesture, from truth: the last state before PointingDone is the held pose.
    truth = _truth_at(observer.collected["truth"], done.header.stamp_ns)
    ga, car = _bodies(truth)
    joints = dict(zip(truth.joint_names, truth.joint_positions_rad))
    arm = gesturer_body().arm(start.arm)
    positions = tuple(joints[name] for name in arm.joint_names)
    assert positions != tuple(arm.rest_joints_rad)
    error_rad = angle_to_target_rad(
        arm, PlanarPose(x_m=ga.x_m, y_m=ga.y_m, yaw_rad=ga.yaw_rad), positions, np.array([car.x_m, car.y_m, car.z_m])
    )
    assert error_rad < 1.0 / math.sqrt(KAPPA), f"pointing error {math.degrees(error_rad):.2f} deg"

    observer.send(ObservationResult, cid, round=1, attempt=1, success=True)
    observer.send(ConversationEnd, cid, symbol="car", outcome="anchored")
    observer.wait_for(lambda: _info(deployment).busy is False, 30.0, "the gesturer idle again")
    assert not _errors(observer), _errors(observer)


def test_sigterm_closes_cleanly(deployment):
    assert deployment.gesturer.stop() == 0, deployment.logs()
    assert "stopped at" in deployment.gesturer.output()


def _truth_at(states: list[TruthState], stamp_ns: int) -> TruthState:
    before = [t for t in states if t.header.stamp_ns <= stamp_ns]
    assert before, "no truth state received before the message"
    return before[-1]


def _bodies(truth: TruthState):
    ga = next(b for b in truth.bodies if b.body_kind == "gesturer")
    car = next(b for b in truth.bodies if b.symbol == "car")
    return ga, car
