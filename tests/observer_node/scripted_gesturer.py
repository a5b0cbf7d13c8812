"""A scripted gesturer for the observer's tests: a lockstep participant (through AgentShell)
that accepts every ShowRequest, drives to a fixed pointing pose, and on PleasePoint sends
GestureStart, moves its arm at the target through the world's cmd/joints key, holds, sends
PointingDone and retracts (P-5.5). The test gives it the target's position: it plays the GA,
which knows where its objects are; the observer under test never sees it.
"""

from __future__ import annotations

import contextlib
import math
import threading
from dataclasses import dataclass, field

import numpy as np

from agents.runtime.shell import AgentShell
from protocol.bus import Bus
from protocol.codec import DecodeError
from protocol.messages import (
    ConversationEnd,
    FollowPath,
    GestureStart,
    Header,
    MotionState,
    MoveJoints,
    ObservationResult,
    PleasePoint,
    PointingDone,
    ReadyToPoint,
    Replan,
    ShowReply,
    ShowRequest,
)
from protocol.messages.geometry import Point2D
from world_sim.kinematics import arm_joints_for_direction

SHOULDER_RIGHT_BASE_M = np.array([0.0, -0.098, 0.455])
REST_PITCH_RAD = math.pi / 2


@dataclass
class ScriptedGesturer:
    bus: Bus
    pointing_pose: tuple[float, float, float]
    target_xyz_m: tuple[float, float, float]
    agent_id: str = "gesturer"
    hold_s: float = 2.0
    raise_s: float = 1.0
    received: list = field(default_factory=list)
    conversation_id: str = ""
    peer: str = ""
    symbol: str = ""
    round: int = 1
    attempt: int = 1
    drive_id: int | None = None
    done_at_ns: int | None = None
    start_at_ns: int | None = None
    rest_at_ns: int = 0
    command_id: int = 0

    def __post_init__(self) -> None:
        keys = self.bus.keys
        self.shell = AgentShell(
            self.bus,
            self.agent_id,
            "gesturer",
            wake_keys={"link": keys.link(self.agent_id), "state": keys.state_all(self.agent_id)},
            symbols=lambda: ["car", "duck", "mug", "teddy", "ball", "block"],
        )

    def _send(self, cls, **fields) -> None:
        header = Header(
            sender=self.agent_id, conversation_id=self.conversation_id, seq=self.shell.seq, stamp_ns=self.shell.now_ns
        )
        self.shell.seq += 1
        self.shell.publish(self.bus.keys.link(self.peer), cls(header=header, **fields))

    def _joints(self, yaw: float, pitch: float, duration_s: float) -> None:
        self.command_id += 1
        self.shell.publish(
            self.bus.keys.cmd_joints(self.agent_id),
            MoveJoints(
                header=self.shell.header(),
                command_id=self.command_id,
                joint_names=["right_shoulder_yaw", "right_shoulder_pitch"],
                positions_rad=[yaw, pitch],
                duration_s=duration_s,
            ),
        )

    def _aim(self) -> tuple[float, float]:
        x, y, yaw = self.pointing_pose
        c, s = math.cos(yaw), math.sin(yaw)
        shoulder = np.array(
            [
                x + c * SHOULDER_RIGHT_BASE_M[0] - s * SHOULDER_RIGHT_BASE_M[1],
                y + s * SHOULDER_RIGHT_BASE_M[0] + c * SHOULDER_RIGHT_BASE_M[1],
                SHOULDER_RIGHT_BASE_M[2],
            ]
        )
        d = np.asarray(self.target_xyz_m) - shoulder
        base = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
        return arm_joints_for_direction(base / np.linalg.norm(base))

    def _on_link(self, message) -> None:
        self.received.append(message)
        if isinstance(message, ShowRequest):
            self.conversation_id, self.peer, self.symbol = (
                message.header.conversation_id,
                message.header.sender,
                message.symbol,
            )
            self._send(ShowReply, symbol=message.symbol, accepted=True)
            self.command_id += 1
            self.drive_id = self.command_id
            x, y, yaw = self.pointing_pose
            self.shell.publish(
                self.bus.keys.cmd_path(self.agent_id),
                FollowPath(
                    header=self.shell.header(),
                    command_id=self.drive_id,
                    waypoints=[Point2D(x_m=x, y_m=y)],
                    final_yaw_rad=yaw,
                    linear_speed_m_s=0.4,
                    angular_speed_rad_s=1.0,
                ),
            )
        elif isinstance(message, PleasePoint):  # waits for the retract, as the real gesturer does
            self.round, self.attempt = message.round, message.attempt
            self.start_at_ns = max(self.shell.now_ns, self.rest_at_ns)
        elif isinstance(message, Replan):
            self.round = message.round
            self._send(ReadyToPoint, symbol=self.symbol, arm="right", round=self.round)
        elif isinstance(message, (ObservationResult, ConversationEnd)):
            pass

    def poll(self) -> None:
        clocked = self.shell.update_clock()
        links, states = self.shell.take("link"), self.shell.take("state")
        for sample in links:
            with contextlib.suppress(DecodeError):
                self._on_link(sample.decode("link"))
        for sample in states:
            try:
                message = sample.decode("state")
            except DecodeError:
                continue
            if isinstance(message, MotionState) and message.command_id == self.drive_id and message.status == "arrived":
                self.drive_id = None
                self._send(ReadyToPoint, symbol=self.symbol, arm="right", round=self.round)
        if self.start_at_ns is not None and self.shell.now_ns >= self.start_at_ns:
            self.start_at_ns = None
            self._send(
                GestureStart,
                symbol=self.symbol,
                arm="right",
                round=self.round,
                attempt=self.attempt,
                hold_s=self.hold_s,
            )
            self._joints(*self._aim(), self.raise_s)
            self.done_at_ns = self.shell.now_ns + int((self.raise_s + self.hold_s) * 1e9)
        if self.done_at_ns is not None and self.shell.now_ns >= self.done_at_ns:
            self.done_at_ns = None
            self._send(PointingDone, symbol=self.symbol, round=self.round, attempt=self.attempt)
            self._joints(0.0, REST_PITCH_RAD, self.raise_s)
            self.rest_at_ns = self.shell.now_ns + int((self.raise_s + 0.2) * 1e9)
        self.shell.serve_info(busy=bool(self.conversation_id))
        if clocked or links or states:
            self.shell.idle_until(self.start_at_ns if self.start_at_ns is not None else self.done_at_ns)

    def run(self, stop: threading.Event) -> None:
        self.shell.open()
        try:
            while not stop.is_set():
                seen = self.bus.doorbell.rings
                self.poll()
                self.bus.wait_for_input(0.05, seen)
        finally:
            self.shell.close()
