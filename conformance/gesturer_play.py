"""The kit playing the gesturer (GA) for an observer under test: it drives its robot and
moves its arm in the real world simulator through the world's command keys (P-6.2, P-6.3),
so an observer that watches the arm sees a real gesture.

The kit knows where its objects are from the scenario it wrote (as a GA knows what it has
localized); the observer under test never sees that. Its body and the room's bounds come from
the world, as any gesturer's (RobotDescription and PriorMap, P-6.7 and P-6.8; the arm's
kinematics from protocol/kinematics.py). Its own pose is the one it drove to (motion arrives
exactly, P-6.2), or the positioning system's when a drive was blocked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from conformance.common import of_kind
from conformance.kit import Participant
from conformance.pointing_pose import Workspace, choose_pointing_pose
from protocol.kinematics import RobotBody, arm_joints_for_direction, base_to_world
from protocol.messages import FollowPath, GestureStart, MoveJoints, PointingDone, PositioningPose, PriorMap
from protocol.messages.geometry import Point2D

ARM = "right"
HOLD_S = 2.0  # GestureStart.hold_s
RAISE_S = 1.0  # the arm's move to and from the pointing pose
DRIVE_WALL_S = 120.0
LINEAR_SPEED_M_S, ANGULAR_SPEED_RAD_S = 0.4, 1.0


@dataclass(frozen=True)
class SceneObject:
    symbol: str
    xyz_m: tuple[float, float, float]  # centroid on the floor: (x, y, half the height)


@dataclass
class PlayedGesturer:
    """The GA's body as the kit drives it: pose, arm, command ids."""

    peer: Participant
    objects: dict[str, SceneObject]
    workspace: Workspace
    pose: tuple[float, float, float]  # x_m, y_m, yaw_rad
    body: RobotBody
    positioning: list[PositioningPose] = field(default_factory=list)
    command_id: int = 0
    arm_raised: bool = False
    goals: dict[int, tuple[float, float, float]] = field(default_factory=dict)  # command id -> (x_m, y_m, yaw_rad)

    @classmethod
    def from_scenario(cls, peer: Participant, scenario: dict, body: RobotBody, room: PriorMap) -> PlayedGesturer:
        """The objects (what a GA localized) from the scenario; body and room from the world."""
        objects = {}
        for entry in scenario.get("objects", []):
            pose, size = entry["pose"], entry["size_m"]
            objects[entry["symbol"]] = SceneObject(
                entry["symbol"], (float(pose["x_m"]), float(pose["y_m"]), float(size[2]) / 2.0)
            )
        start = scenario["gesturer"]["start"]
        area = room.bounds
        return cls(
            peer,
            objects,
            Workspace(area.x_min_m, area.x_max_m, area.y_min_m, area.y_max_m),
            (float(start["x_m"]), float(start["y_m"]), float(start.get("yaw_rad", 0.0))),
            body,
        )

    def on_positioning(self, message: PositioningPose) -> None:
        if message.agent_id == self.peer.agent_id:
            self.positioning.append(message)
            del self.positioning[:-20]

    def _next_id(self) -> int:
        self.command_id += 1
        return self.command_id

    # -- driving ------------------------------------------------------------------------------------
    def start_drive(self, ctx, symbol: str) -> int:
        """FollowPath to a pose from which the pointing ray singles out ``symbol`` (P-6.2);
        its command id."""
        target = self.objects[symbol]
        others = [o.xyz_m[:2] for name, o in self.objects.items() if name != symbol]
        goal = choose_pointing_pose(target.xyz_m[:2], others, self.pose[:2], self.workspace, distance_m=0.7)
        command_id = self._next_id()
        self.goals[command_id] = goal
        self.peer.publish(
            ctx.kit.bus.keys.cmd_path(self.peer.agent_id),
            FollowPath(
                header=self.peer.header(),
                command_id=command_id,
                waypoints=[Point2D(x_m=goal[0], y_m=goal[1])],
                final_yaw_rad=goal[2],
                linear_speed_m_s=LINEAR_SPEED_M_S,
                angular_speed_rad_s=ANGULAR_SPEED_RAD_S,
            ),
        )
        return command_id

    def await_drive(self, ctx, command_id: int) -> None:
        goal = self.goals[command_id]
        terminal = ("arrived", "blocked", "preempted", "rejected")
        state = self._await_state(
            ctx,
            "MotionState",
            command_id,
            lambda m: m.status in terminal,
            DRIVE_WALL_S,
            f"the kit's drive to ({goal[0]:.2f}, {goal[1]:.2f})",
        )
        if state.status == "arrived":
            self.pose = goal
        elif self.positioning:
            last = self.positioning[-1].pose
            self.pose = (last.x_m, last.y_m, last.yaw_rad)
            ctx.kit.note(f"the kit's drive ended {state.status} ({state.reason}); it points from where it stopped")

    # -- the arm ------------------------------------------------------------------------------------
    def aim_joints(self, symbol: str) -> tuple[float, float]:
        """(yaw_rad, pitch_rad) of the arm pointing from the shoulder at the object's centroid."""
        arm = self.body.arm(ARM)
        base2world = base_to_world(*self.pose)
        shoulder_world = (base2world @ np.array([*arm.shoulder_xyz_m, 1.0]))[:3]
        direction_world = np.asarray(self.objects[symbol].xyz_m) - shoulder_world
        direction_base = base2world[:3, :3].T @ direction_world
        yaw_rad, pitch_rad = arm_joints_for_direction(arm, direction_base.tolist())
        if not all(joint.within(value) for joint, value in zip(arm.joints, (yaw_rad, pitch_rad))):
            raise ValueError(
                f"the kit cannot point at {symbol} from {self.pose}: joints {yaw_rad:.2f}, {pitch_rad:.2f} rad"
            )
        return yaw_rad, pitch_rad

    def command_arm(self, ctx, joints_rad: tuple[float, float]) -> int:
        """MoveJoints over RAISE_S (P-6.3); its command id."""
        arm = self.body.arm(ARM)
        command_id = self._next_id()
        self.peer.publish(
            ctx.kit.bus.keys.cmd_joints(self.peer.agent_id),
            MoveJoints(
                header=self.peer.header(),
                command_id=command_id,
                joint_names=list(arm.joint_names),
                positions_rad=[float(v) for v in joints_rad],
                duration_s=RAISE_S,
            ),
        )
        return command_id

    def await_arm(self, ctx, command_id: int, what: str) -> None:
        state = self._await_state(ctx, "JointState", command_id, lambda m: m.status in ("done", "rejected"), 60.0, what)
        if state.status != "done":
            raise RuntimeError(f"the world rejected the kit's arm move ({what}): {state.reason}")

    def move_arm(self, ctx, joints_rad: tuple[float, float], what: str) -> None:
        self.await_arm(ctx, self.command_arm(ctx, joints_rad), what)

    def rest_joints(self) -> tuple[float, float]:
        yaw_rad, pitch_rad = self.body.arm(ARM).rest_joints_rad  # the yaw-pitch shoulder
        return yaw_rad, pitch_rad

    def rest(self, ctx) -> None:
        if self.arm_raised:
            self.move_arm(ctx, self.rest_joints(), "the kit's arm back at rest")
            self.arm_raised = False

    def gesture(
        self,
        ctx,
        conversation_id: str,
        symbol: str,
        round_: int,
        attempt: int,
        aim: bool = True,
        send_done: bool = True,
    ) -> tuple[GestureStart, PointingDone | None]:
        """GestureStart, arm raised at ``symbol`` (or left at rest when not ``aim``), held for
        HOLD_S, PointingDone, arm back at rest (P-5.5)."""
        with ctx.kit.batch():
            start = self.peer.send(
                ctx.iut_id,
                GestureStart,
                conversation_id,
                symbol=symbol,
                arm=ARM,
                round=round_,
                attempt=attempt,
                hold_s=HOLD_S,
            )
            command_id = self.command_arm(ctx, self.aim_joints(symbol)) if aim else None
        if command_id is not None:
            self.arm_raised = True
            self.await_arm(ctx, command_id, f"the kit's arm at {symbol}")
        else:
            ctx.kit.run_for(RAISE_S)
        ctx.kit.run_for(HOLD_S)
        if not send_done:
            return start, None
        with ctx.kit.batch():
            done = self.peer.send(
                ctx.iut_id, PointingDone, conversation_id, symbol=symbol, round=round_, attempt=attempt
            )
            command_id = self.command_arm(ctx, self.rest_joints()) if self.arm_raised else None
        if command_id is not None:
            self.await_arm(ctx, command_id, "the kit's arm back at rest")
            self.arm_raised = False
        return start, done

    def _await_state(self, ctx, kind: str, command_id: int, final, wall_s: float, what: str):
        match = of_kind(kind, where=lambda m: getattr(m, "command_id", None) == command_id and final(m))
        found: list = []

        def arrived() -> bool:
            entry = self.peer.find(match)
            if entry is not None:
                self.peer.consumed.add(entry.index)
                found.append(entry.message)
            return entry is not None

        ctx.kit.wait_for(arrived, what, wall_s)
        return found[0]
