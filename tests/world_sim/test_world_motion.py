"""Paths: arrival at the time the speeds predict, blocking, pre-emption, refusals that change nothing."""

from __future__ import annotations

import math

import pytest

from world_sim.errors import InvalidCommandError, OutsideWorkspaceError, UnknownAgentError
from world_sim.motion import Pose, plan_segments, wrap_angle

NS = 1_000_000_000


def test_segments_turn_then_drive():
    segments = plan_segments(Pose(0, 0, 0), [(1, 0), (1, 1)], math.pi, 0.5, 0.25)
    assert [s.kind for s in segments] == ["drive", "turn", "drive", "turn"]
    assert sum(s.duration_s for s in segments) == pytest.approx(
        1 / 0.5 + (math.pi / 2) / 0.25 + 1 / 0.5 + (math.pi / 2) / 0.25
    )
    assert segments[-1].end.as_tuple() == pytest.approx((1, 1, math.pi))


def test_turns_take_the_short_way():
    (turn,) = plan_segments(Pose(0, 0, 3.0), [], -3.0, 1.0, 1.0)
    assert turn.duration_s == pytest.approx(2 * math.pi - 6.0)
    assert wrap_angle(turn.pose_at(turn.duration_s / 2).yaw_rad - math.pi) == pytest.approx(0.0, abs=1e-12)


def _run_until_terminal(world, agent, max_ticks=2000):
    for _ in range(max_ticks):
        world.step()
        for event in world.drain_events():
            if event.kind == "motion" and event.state.status in ("arrived", "blocked", "preempted", "stopped"):
                return event
    raise AssertionError("no terminal motion state")


def test_path_arrives_in_the_time_the_speeds_predict(world):
    agent = world.observer_id
    start = world.robot_pose(agent)
    goal = (1.5, -0.8)
    heading = math.atan2(goal[1] - start.y_m, goal[0] - start.x_m)
    predicted_s = (
        abs(wrap_angle(heading - start.yaw_rad)) / 0.5
        + math.dist(goal, (start.x_m, start.y_m)) / 0.4
        + abs(wrap_angle(math.pi - heading)) / 0.5
    )
    duration = world.command_path(
        agent, 1, [goal], final_yaw_rad=math.pi, linear_speed_m_s=0.4, angular_speed_rad_s=0.5
    )
    assert duration == pytest.approx(predicted_s)
    (accepted,) = world.drain_events()
    assert accepted.state.status == "moving" and accepted.state.command_id == 1
    event = _run_until_terminal(world, agent)
    assert event.state.status == "arrived"
    assert event.stamp_ns == math.ceil(predicted_s * NS / world.tick_ns) * world.tick_ns
    assert world.robot_pose(agent).as_tuple() == pytest.approx((1.5, -0.8, math.pi))
    assert event.state.driven_m == pytest.approx(0.7)


def test_pose_moves_at_the_commanded_speed(world):
    agent = world.gesturer_id
    start = world.robot_pose(agent)
    world.command_path(agent, 7, [(start.x_m, start.y_m + 1.0)], linear_speed_m_s=0.25, angular_speed_rad_s=1.0)
    turn_s = (math.pi / 2) / 1.0
    world.step(math.ceil(turn_s * NS / world.tick_ns))
    ticks = 40
    before = world.robot_pose(agent)
    world.step(ticks)
    after = world.robot_pose(agent)
    assert after.y_m - before.y_m == pytest.approx(0.25 * ticks * world.tick_ns / NS, abs=1e-9)


def test_blocked_by_an_object(world):
    agent = world.observer_id
    mug = world.object_pose("mug")
    world.command_path(agent, 2, [(mug.x_m, mug.y_m)], linear_speed_m_s=0.5, angular_speed_rad_s=1.0)
    event = _run_until_terminal(world, agent)
    assert event.state.status == "blocked" and event.state.blocked_by == "object"
    pose = world.robot_pose(agent)
    assert math.dist((pose.x_m, pose.y_m), (mug.x_m, mug.y_m)) > 0.3
    assert world.motion_state(agent).status == "blocked"
    assert world._collision(world._robot(agent)) is None  # it stopped before touching
    contact = event.state.contact_xy_m  # the bumper: where the base met the mug
    assert contact is not None and math.dist(contact, (mug.x_m, mug.y_m)) < 0.1


def test_a_blocked_robot_can_back_away(world):
    """In contact with an object ahead every turn sweeps a corner into it; reversing does not."""
    agent = world.observer_id
    mug = world.object_pose("mug")
    world.command_path(agent, 2, [(mug.x_m, mug.y_m)], linear_speed_m_s=0.5, angular_speed_rad_s=1.0)
    assert _run_until_terminal(world, agent).state.status == "blocked"
    stuck = world.robot_pose(agent)
    behind = (stuck.x_m - 0.2 * math.cos(stuck.yaw_rad), stuck.y_m - 0.2 * math.sin(stuck.yaw_rad))
    world.command_path(agent, 3, [behind], linear_speed_m_s=0.3, angular_speed_rad_s=1.0, reverse=True)
    assert _run_until_terminal(world, agent).state.status == "arrived"
    pose = world.robot_pose(agent)
    assert math.dist((pose.x_m, pose.y_m), behind) < 1e-9
    assert abs(wrap_angle(pose.yaw_rad - stuck.yaw_rad)) < 1e-9  # backed straight: no turn


def test_a_base_frame_move_is_relative_to_the_exact_pose(world):
    """Protocol 1.3 (P-6.2): waypoints and final yaw in the robot's own frame. A robot that
    touches the mug backs 0.2 m straight off it, told "(-0.2, 0) behind you", with no turn at
    all (a world-frame waypoint from a noisy positioning pose begins with a turn of that noise);
    then a move of (0.3, 0.2) and a final yaw of +90 deg lands there in the frame it had."""
    agent = world.observer_id
    mug = world.object_pose("mug")
    world.command_path(agent, 2, [(mug.x_m, mug.y_m)], linear_speed_m_s=0.5, angular_speed_rad_s=1.0)
    assert _run_until_terminal(world, agent).state.status == "blocked"
    stuck = world.robot_pose(agent)
    world.command_path(
        agent, 3, [(-0.2, 0.0)], linear_speed_m_s=0.3, angular_speed_rad_s=1.0, reverse=True, in_base_frame=True
    )
    assert _run_until_terminal(world, agent).state.status == "arrived"
    backed = world.robot_pose(agent)
    c, s = math.cos(stuck.yaw_rad), math.sin(stuck.yaw_rad)
    assert (backed.x_m, backed.y_m) == pytest.approx((stuck.x_m - 0.2 * c, stuck.y_m - 0.2 * s), abs=1e-9)
    assert abs(wrap_angle(backed.yaw_rad - stuck.yaw_rad)) < 1e-9
    world.command_path(
        agent,
        4,
        [(0.0, 0.3)],
        final_yaw_rad=math.pi / 2,
        linear_speed_m_s=0.3,
        angular_speed_rad_s=1.0,
        in_base_frame=True,
    )
    assert _run_until_terminal(world, agent).state.status == "arrived"
    pose = world.robot_pose(agent)
    assert (pose.x_m, pose.y_m) == pytest.approx((backed.x_m - 0.3 * s, backed.y_m + 0.3 * c), abs=1e-9)
    assert abs(wrap_angle(pose.yaw_rad - backed.yaw_rad - math.pi / 2)) < 1e-9


def test_a_base_frame_waypoint_outside_the_room_is_refused(world):
    agent = world.observer_id
    before = world.robot_pose(agent)
    with pytest.raises(OutsideWorkspaceError):
        world.command_path(agent, 5, [(10.0, 0.0)], linear_speed_m_s=0.3, angular_speed_rad_s=1.0, in_base_frame=True)
    assert world.robot_pose(agent) == before


def test_reverse_segments_turn_the_rear_towards_the_waypoint():
    segments = plan_segments(Pose(0.0, 0.0, 0.0), [(0.0, 1.0)], None, 0.5, 1.0, reverse=True)
    assert [s.kind for s in segments] == ["turn", "drive"]
    assert segments[0].end.yaw_rad == pytest.approx(-math.pi / 2)
    assert segments[1].end.as_tuple() == pytest.approx((0.0, 1.0, -math.pi / 2))


def test_blocked_by_the_other_robot(world):
    ga = world.robot_pose(world.gesturer_id)
    world.set_robot_pose(world.observer_id, ga.x_m, ga.y_m - 1.2, math.pi / 2)
    world.command_path(world.observer_id, 3, [(ga.x_m, ga.y_m)], linear_speed_m_s=0.5, angular_speed_rad_s=1.0)
    event = _run_until_terminal(world, world.observer_id)
    assert event.state.status == "blocked" and event.state.blocked_by == "robot"


def test_a_new_command_preempts_the_old(world):
    agent = world.observer_id
    world.command_path(agent, 10, [(1.5, -0.5)], linear_speed_m_s=0.3, angular_speed_rad_s=1.0)
    world.step(30)
    world.drain_events()
    world.command_path(agent, 11, [(1.0, -1.5)], final_yaw_rad=0.0, linear_speed_m_s=0.5, angular_speed_rad_s=1.0)
    preempted, accepted = world.drain_events()
    assert (preempted.state.command_id, preempted.state.status) == (10, "preempted")
    assert (accepted.state.command_id, accepted.state.status) == (11, "moving")
    event = _run_until_terminal(world, agent)
    assert (event.state.command_id, event.state.status) == (11, "arrived")
    assert world.robot_pose(agent).as_tuple() == pytest.approx((1.0, -1.5, 0.0))


def test_stop(world):
    agent = world.observer_id
    world.command_path(agent, 4, [(1.5, -0.5)], linear_speed_m_s=0.3, angular_speed_rad_s=1.0)
    world.step(10)
    world.stop(agent)
    here = world.robot_pose(agent)
    world.step(10)
    assert world.robot_pose(agent) == here
    assert world.motion_state(agent).status == "stopped"


@pytest.mark.parametrize(
    "call, error",
    [
        (
            lambda w: w.command_path("nobody", 1, [(0, 0)], linear_speed_m_s=0.3, angular_speed_rad_s=1.0),
            UnknownAgentError,
        ),
        (
            lambda w: w.command_path(w.observer_id, 1, [(math.nan, 0)], linear_speed_m_s=0.3, angular_speed_rad_s=1.0),
            InvalidCommandError,
        ),
        (
            lambda w: w.command_path(
                w.observer_id, 1, [(1.0, -1.0)], linear_speed_m_s=math.inf, angular_speed_rad_s=1.0
            ),
            InvalidCommandError,
        ),
        (
            lambda w: w.command_path(
                w.observer_id, 1, [(1.0, -1.0)], final_yaw_rad=math.nan, linear_speed_m_s=0.3, angular_speed_rad_s=1.0
            ),
            InvalidCommandError,
        ),
        (
            lambda w: w.command_path(w.observer_id, 1, [(1.0, -1.0)], linear_speed_m_s=0.0, angular_speed_rad_s=1.0),
            InvalidCommandError,
        ),
        (
            lambda w: w.command_path(w.observer_id, 1, [(1.0, -1.0)], linear_speed_m_s=3.0, angular_speed_rad_s=1.0),
            InvalidCommandError,
        ),
        (
            lambda w: w.command_path(
                w.observer_id, 1, [(1.0, -1.0), (9.0, 0.0)], linear_speed_m_s=0.3, angular_speed_rad_s=1.0
            ),
            OutsideWorkspaceError,
        ),
        (
            lambda w: w.command_path(w.observer_id, 1, [(1.0, -1.9)], linear_speed_m_s=0.3, angular_speed_rad_s=1.0),
            OutsideWorkspaceError,
        ),
        (lambda w: w.set_robot_pose(w.gesturer_id, 0.0, 5.0, 0.0), OutsideWorkspaceError),
    ],
)
def test_bad_commands_raise_and_change_nothing(world, call, error):
    world.command_path(world.gesturer_id, 99, [(-1.6, 0.5)], linear_speed_m_s=0.2, angular_speed_rad_s=1.0)
    world.step(5)
    world.drain_events()
    before = world.truth()
    with pytest.raises(error):
        call(world)
    assert world.truth() == before
    assert world.drain_events() == []
    assert world.motion_state(world.gesturer_id).command_id == 99


def test_set_robot_pose_refuses_collisions(world):
    car = world.object_pose("car")
    before = world.truth()
    with pytest.raises(Exception, match="collides"):
        world.set_robot_pose(world.observer_id, car.x_m, car.y_m, 0.0)
    assert world.truth() == before
