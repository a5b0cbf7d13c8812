"""The observer's side of the world's services: camera, motion, pick and positioning.

A thin shell over the bus: it turns wire messages into the perception's and planner's types
(RgbdFrame; poses stay the wire's PlanarPose) and back, and nothing else. Requests block the node's thread; that is
what lockstep wants (P-4.8): the tick is not acknowledged while a reply is awaited, so
simulation time stands still meanwhile. Never reads truth (P-1.6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame
from agents.runtime.shell import AgentShell
from protocol.codec import DecodeError
from protocol.frames import FrameError, decode_camera_frame
from protocol.messages import (
    CameraFrame,
    CameraRequest,
    FollowPath,
    PickRequest,
    PickResult,
    PlaceRequest,
    PlaceResult,
    PositioningPose,
    ProtocolError,
)
from protocol.messages.geometry import PlanarPose, Point2D


class WorldLinkError(RuntimeError):
    """A world service did not answer as the protocol says; the message says which and why."""


def frame_from_message(message: CameraFrame, stamp_ns: int) -> RgbdFrame:
    """A CameraFrame (RGB PNG, 16-bit depth PNG in ``depth_unit_m``) as an RgbdFrame, decoded by
    the protocol's one decoder (protocol/frames.py: the frame's own K, P-2.6)."""
    try:
        decoded = decode_camera_frame(message, require_depth=True)
    except FrameError as error:
        raise WorldLinkError(f"camera frame: {error}") from None
    assert decoded.depth_m is not None  # require_depth=True: a frame without depth raised above
    k = decoded.intrinsics
    intrinsics = PinholeIntrinsics(k.width_px, k.height_px, k.fx_px, k.fy_px, k.cx_px, k.cy_px)
    return RgbdFrame.from_arrays(decoded.rgb, decoded.depth_m, intrinsics, decoded.cam2world, stamp_ns)


@dataclass
class WorldLink:
    """Camera, motion and pick of robot ``shell.agent_id``, and the positioning poses of the
    robots it cares about (latest-wins inboxes: only the newest pose matters)."""

    shell: AgentShell
    tracked_ids: tuple[str, ...]
    request_timeout_s: float = 30.0
    poses: dict[str, PlanarPose] = field(default_factory=dict)
    command_id: int = 0
    last_frame_message: CameraFrame | None = None  # the newest frame as it came, for PerceptionInput
    base_frame: bool = True
    """Whether moves relative to the base go out as such (FollowPath.frame, protocol 1.3);
    False once a world refused one (a 1.2 world: an unknown field, P-7.2)."""
    _base_frame_sent: tuple[int, FollowPath] | None = None  # (header.seq, the message) of the last one

    def open(self) -> None:
        bus = self.shell.bus
        self._ips = {agent: bus.subscribe(bus.keys.ips(agent), capacity=1) for agent in self.tracked_ids}

    def close(self) -> None:
        for subscription in self._ips.values():
            subscription.close()

    def update_poses(self) -> None:
        for agent, subscription in self._ips.items():
            for sample in subscription.drain():
                try:
                    message = sample.decode("ips")
                except DecodeError:
                    self.shell.counters["bad_input.ips"] += 1
                    continue
                if isinstance(message, PositioningPose) and message.agent_id == agent:
                    self.poses[agent] = message.pose

    def pose_of(self, agent_id: str) -> PlanarPose | None:
        """The latest positioning pose of ``agent_id`` (None before the first one)."""
        self.update_poses()
        return self.poses.get(agent_id)

    def capture(self) -> RgbdFrame:
        """One RGB-D frame of the own camera, rendered at the current tick (P-4.8)."""
        keys = self.shell.bus.keys
        replies = self.shell.bus.request(
            keys.camera(self.shell.agent_id),
            CameraRequest(header=self.shell.header(), include_depth=True),
            self.request_timeout_s,
        )
        frames = [r.message for r in replies if isinstance(r.message, CameraFrame)]
        if not frames:
            problems = "; ".join(str(r.error or r.message) for r in replies) or "no reply"
            raise WorldLinkError(f"camera request failed: {problems}")
        self.shell.counters["camera_frames"] += 1
        self.last_frame_message = frames[0]
        return frame_from_message(frames[0], self.shell.now_ns)

    def follow_path(
        self,
        waypoints_xy_m: list[tuple[float, float]],
        final_yaw_rad: float | None,
        linear_speed_m_s: float,
        angular_speed_rad_s: float,
        reverse: bool = False,
        in_base_frame: bool = False,
    ) -> int:
        """Send a FollowPath (pre-empting any running one); returns its command id.
        ``in_base_frame``: the waypoints and final yaw are relative to the base (P-6.2, 1.3);
        to a world that refused that, placed in the world frame from the latest positioning
        pose instead."""
        self.command_id += 1
        message = FollowPath(
            header=self.shell.header(),
            command_id=self.command_id,
            waypoints=[Point2D(x_m=float(x), y_m=float(y)) for x, y in waypoints_xy_m],
            final_yaw_rad=None if final_yaw_rad is None else float(final_yaw_rad),
            linear_speed_m_s=linear_speed_m_s,
            angular_speed_rad_s=angular_speed_rad_s,
            reverse=reverse,
            frame="base" if in_base_frame else None,
        )
        if in_base_frame and not self.base_frame:
            message = self._in_world_frame(message)
        self.shell.publish(self.shell.bus.keys.cmd_path(self.shell.agent_id), message)
        self._base_frame_sent = (message.header.seq, message) if message.frame == "base" else None
        return self.command_id

    def refused_base_frame(self, error: ProtocolError) -> bool:
        """Whether ``error`` is the world refusing the last base-frame FollowPath (its field
        ``frame``: a world of protocol 1.2); then that command goes again, same id, in the world
        frame, and so do all later ones."""
        sent = self._base_frame_sent
        if sent is None or error.field_path != "frame" or error.in_reply_to_seq != sent[0]:
            return False
        self.base_frame = False
        self._base_frame_sent = None
        again = self._in_world_frame(sent[1])
        self.shell.publish(self.shell.bus.keys.cmd_path(self.shell.agent_id), again)
        return True

    def _in_world_frame(self, message: FollowPath) -> FollowPath:
        """A base-frame FollowPath as one in the world frame, from the latest positioning pose
        (its noise included: what a 1.2 world allows)."""
        me = self.pose_of(self.shell.agent_id)
        if me is None:
            raise WorldLinkError("a move relative to the base needs the own positioning pose in a 1.2 world")
        x0, y0, yaw0 = me.x_m, me.y_m, me.yaw_rad
        c, s = math.cos(yaw0), math.sin(yaw0)
        return message.model_copy(
            update={
                "header": self.shell.header(),
                "waypoints": [
                    Point2D(x_m=x0 + c * p.x_m - s * p.y_m, y_m=y0 + s * p.x_m + c * p.y_m) for p in message.waypoints
                ],
                "final_yaw_rad": None if message.final_yaw_rad is None else yaw0 + message.final_yaw_rad,
                "frame": None,
            }
        )

    def stop(self, linear_speed_m_s: float, angular_speed_rad_s: float) -> int:
        """Pre-empt the running path with an empty one: the robot stays where it is."""
        return self.follow_path([], None, linear_speed_m_s, angular_speed_rad_s)

    def pick(self) -> PickResult:
        """Ask the world to pick the object in reach; a ProtocolError reply becomes a failed result."""
        self.command_id += 1
        request = PickRequest(header=self.shell.header(), command_id=self.command_id)
        replies = self.shell.bus.request(self.shell.bus.keys.pick(self.shell.agent_id), request, self.request_timeout_s)
        for reply in replies:
            if isinstance(reply.message, PickResult):
                return reply.message
        problems = "; ".join(str(r.error or r.message) for r in replies) or "no reply"
        return PickResult(
            header=request.header,
            command_id=self.command_id,
            success=False,
            reason=f"pick request failed: {problems}"[:500],
        )

    def place(self, at_xy_m: tuple[float, float] | None) -> PlaceResult:
        """Ask the world to put the carried object down at ``at_xy_m`` (None: in front, P-6.10);
        a ProtocolError reply (a 1.1 world has no place key: no reply) becomes a failed result."""
        self.command_id += 1
        at = None if at_xy_m is None else Point2D(x_m=float(at_xy_m[0]), y_m=float(at_xy_m[1]))
        request = PlaceRequest(header=self.shell.header(), command_id=self.command_id, at=at)
        replies = self.shell.bus.request(
            self.shell.bus.keys.place(self.shell.agent_id), request, self.request_timeout_s
        )
        for reply in replies:
            if isinstance(reply.message, PlaceResult):
                return reply.message
        problems = "; ".join(str(r.error or r.message) for r in replies) or "no reply"
        return PlaceResult(
            header=request.header,
            command_id=self.command_id,
            success=False,
            reason="request_failed",
            detail=f"place request failed: {problems}"[:500],
        )
