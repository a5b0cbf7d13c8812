"""A scripted gesturer for the observer's tests (a reacting ScriptedPeer): it accepts every
ShowRequest, drives to a fixed pointing pose, and on PleasePoint sends GestureStart, moves its
arm at the target through the world's cmd/joints key, holds, sends PointingDone and retracts
(P-5.5). The test gives it the target's position: it plays the GA, which knows where its
objects are; the observer under test never sees it.
"""

from __future__ import annotations

import math

import numpy as np

from agents.runtime.scripted_peer import ScriptedPeer
from protocol.bus import Bus
from protocol.messages import (
    FollowPath,
    GestureStart,
    MotionState,
    MoveJoints,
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


class ScriptedGesturer(ScriptedPeer):
    def __init__(
        self,
        bus: Bus,
        pointing_pose: tuple[float, float, float],
        target_xyz_m: tuple[float, float, float],
        agent_id: str = "gesturer",
        hold_s: float = 2.0,
        raise_s: float = 1.0,
    ) -> None:
        super().__init__(
            bus, agent_id, "gesturer", peer_id="", symbols=lambda: ["car", "duck", "mug", "teddy", "ball", "block"]
        )
        self.pointing_pose, self.target_xyz_m = pointing_pose, target_xyz_m
        self.hold_s, self.raise_s = hold_s, raise_s
        self.received: list = []
        self.conversation_id, self.symbol = "", ""
        self.round, self.attempt = 1, 1
        self.drive_id: int | None = None
        self.done_at_ns: int | None = None
        self.start_at_ns: int | None = None
        self.rest_at_ns = 0
        self.command_id = 0

    @property
    def busy(self) -> bool:
        return bool(self.conversation_id)

    def _tell(self, cls, **fields) -> None:
        self.send(cls, self.conversation_id, **fields)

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

    def on_link(self, message) -> None:
        self.received.append(message)
        if isinstance(message, ShowRequest):
            self.conversation_id, self.peer_id, self.symbol = (
                message.header.conversation_id,
                message.header.sender,
                message.symbol,
            )
            self._tell(ShowReply, symbol=message.symbol, accepted=True)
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
            self._tell(ReadyToPoint, symbol=self.symbol, arm="right", round=self.round)

    def on_state(self, message) -> None:
        if isinstance(message, MotionState) and message.command_id == self.drive_id and message.status == "arrived":
            self.drive_id = None
            self._tell(ReadyToPoint, symbol=self.symbol, arm="right", round=self.round)

    def on_tick(self) -> None:
        if self.start_at_ns is not None and self.shell.now_ns >= self.start_at_ns:
            self.start_at_ns = None
            self._tell(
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
            self._tell(PointingDone, symbol=self.symbol, round=self.round, attempt=self.attempt)
            self._joints(0.0, REST_PITCH_RAD, self.raise_s)
            self.rest_at_ns = self.shell.now_ns + int((self.raise_s + 0.2) * 1e9)

    def idle_until_ns(self) -> int | None:
        return self.start_at_ns if self.start_at_ns is not None else self.done_at_ns
