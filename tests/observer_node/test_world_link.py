"""The observer's world link sends short moves in its base frame (protocol 1.3, P-6.2) and,
to a world of 1.2 that refuses the field, the same move again in the world frame (P-8.7)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pytest

from agents.observer.world_link import WorldLink
from protocol.keys import Keys
from protocol.messages import FollowPath, Header, ProtocolError
from protocol.messages.geometry import PlanarPose


@dataclass
class _Bus:
    keys: Keys = field(default_factory=Keys)


@dataclass
class _Shell:
    """What WorldLink uses of AgentShell: the bus's keys, headers and publish."""

    agent_id: str = "observer"
    bus: _Bus = field(default_factory=_Bus)
    sent: list[FollowPath] = field(default_factory=list)
    seq: int = 0

    def header(self) -> Header:
        self.seq += 1
        return Header(sender=self.agent_id, seq=self.seq, stamp_ns=0)

    def publish(self, key: str, message: FollowPath) -> None:
        assert key == self.bus.keys.cmd_path(self.agent_id)
        self.sent.append(message)


def _link(pose: PlanarPose) -> tuple[WorldLink, _Shell]:
    shell = _Shell()
    link = WorldLink(shell, ("observer",))  # type: ignore[arg-type]
    link._ips = {}  # no subscriptions: the pose is set by hand
    link.poses["observer"] = pose
    return link, shell


def _refusal(seq: int, field_path: str = "frame") -> ProtocolError:
    return ProtocolError(
        header=Header(sender="world", seq=9, stamp_ns=0),
        code="invalid",
        detail="Extra inputs are not permitted",
        field_path=field_path,
        in_reply_to_seq=seq,
    )


def test_a_base_frame_move_goes_out_as_such():
    link, shell = _link(PlanarPose(x_m=1.0, y_m=1.0, yaw_rad=0.5))
    command_id = link.follow_path([(-0.25, 0.0)], None, 0.5, 1.0, reverse=True, in_base_frame=True)
    (sent,) = shell.sent
    assert sent.frame == "base" and sent.command_id == command_id and sent.reverse
    assert (sent.waypoints[0].x_m, sent.waypoints[0].y_m) == (-0.25, 0.0)
    world = link.follow_path([(2.0, 1.0)], 0.0, 0.5, 1.0)
    assert shell.sent[-1].frame is None and shell.sent[-1].command_id == world


def test_refused_by_a_1_2_world_the_move_goes_again_in_the_world_frame_and_so_do_later_ones():
    pose = PlanarPose(x_m=1.0, y_m=-0.5, yaw_rad=math.pi / 2)
    link, shell = _link(pose)
    command_id = link.follow_path([(-0.25, 0.0)], 0.3, 0.5, 1.0, reverse=True, in_base_frame=True)
    first = shell.sent[0]
    assert not link.refused_base_frame(_refusal(first.header.seq, "waypoints"))  # another field: not this
    assert not link.refused_base_frame(_refusal(first.header.seq + 5))  # another message: not this
    assert link.refused_base_frame(_refusal(first.header.seq))
    again = shell.sent[-1]
    assert again.frame is None and again.command_id == command_id and again.reverse
    assert (again.waypoints[0].x_m, again.waypoints[0].y_m) == pytest.approx((1.0, -0.75))  # 0.25 m behind it
    assert again.final_yaw_rad == pytest.approx(math.pi / 2 + 0.3)
    link.follow_path([(0.2, 0.0)], None, 0.5, 1.0, in_base_frame=True)
    later = shell.sent[-1]
    assert later.frame is None and (later.waypoints[0].x_m, later.waypoints[0].y_m) == pytest.approx((1.0, -0.3))
    assert not link.refused_base_frame(_refusal(later.header.seq))  # nothing base-frame is pending
