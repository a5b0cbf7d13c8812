"""The observer's activities stepped by hand (no bus, no world): what each asks the node to do
and how it ends. Perception is not reached here (the tests of a whole session cover it)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities import activity_for
from agents.observer.activities.base import Acts, Begin, Capture, MotionEnded, Move, Resources, Say, Situation
from agents.observer.activities.drive import Arrived, Drive, DriveFailed, Leg, NoRoute, Route
from agents.observer.obstacles import ObstacleMemory
from agents.observer.perception.params import PerceptionParams
from agents.planning.grid import Disc
from protocol.messages.geometry import PlanarPose, Point2D
from tests.described import observer_drive

# nothing here plans eq 13; the body and the room are the demo's, as the world describes them
RESOURCES = Resources(PerceptionParams(), detection_model=None, fov_table=None, drive=observer_drive())


def _situation(me: PlanarPose | None, obstacles: ObstacleMemory | None = None, models=()) -> Situation:
    poses = {} if me is None else {"observer": me}
    return Situation(
        now_ns=1_000_000_000,
        agent_id="observer",
        tracked_ids=("observer", "gesturer"),
        poses=poses,
        obstacles=obstacles or ObstacleMemory(),
        resources=RESOURCES,
        linear_speed_m_s=0.5,
        angular_speed_rad_s=1.0,
        rng=lambda purpose: np.random.default_rng(0),
        models_of=lambda symbol: list(models),
        wall_s=lambda: 0.0,
    )


def _fixed(route):
    return lambda acts, obstacles, announce: route


def test_a_first_leg_straight_ahead_is_driven_at_once():
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)))
    drive = Drive(_fixed(Route(((1.0, 0.0),), 0.5))).begin(acts)
    assert acts.requests == [Move(((1.0, 0.0),), 0.5)]
    assert drive.leg is Leg.DRIVING and drive.route_start == (0.0, 0.0, 0.0) and drive.awaits_motion
    assert drive.step(MotionEnded("arrived"), Acts(_situation(PlanarPose(x_m=1.0, y_m=0.0, yaw_rad=0.5)))) == Arrived()


def test_it_turns_to_look_along_a_first_leg_off_its_heading_then_looks():
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=math.pi / 2)))
    drive = Drive(_fixed(Route(((1.0, 0.0),), None))).begin(acts)
    assert acts.requests == [Move((), 0.0)] and drive.leg is Leg.TURNING_TO_LOOK and drive.looks == 1
    after = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)))
    looking = drive.step(MotionEnded("arrived"), after)
    assert after.requests == [Capture()] and looking.leg is Leg.LOOKING and not looking.awaits_motion


def test_no_route_ends_the_drive_with_its_reason():
    assert Drive(_fixed(NoRoute("no way"))).begin(Acts(_situation(PlanarPose(x_m=0, y_m=0, yaw_rad=0)))) == DriveFailed(
        "no way"
    )


def test_a_blocked_drive_remembers_the_contact_backs_up_and_looks_again():
    driving = Drive(
        _fixed(Route(((1.0, 0.0),), None)), Leg.DRIVING, route_start=(0.0, 0.0, 0.0), route_points=((1.0, 0.0),)
    )
    acts = Acts(_situation(PlanarPose(x_m=0.4, y_m=0.0, yaw_rad=0.0)))
    backing = driving.step(MotionEnded("blocked", "bumped", Point2D(x_m=0.7, y_m=0.0)), acts)
    assert len(acts.obstacles.contacts) == 1 and acts.obstacles.known == acts.obstacles.contacts
    assert acts.obstacles.contacts[0].x_m > 0.7  # just beyond the contact point
    moves = [r for r in acts.requests if isinstance(r, Move)]
    assert moves == [Move(((-0.25, 0.0),), None, reverse=True, in_base_frame=True)]  # straight back, the way it came
    assert [r.level for r in acts.requests if isinstance(r, Say)] == [3, 3]
    assert backing.leg is Leg.BACKING_UP and backing.recoveries == 1
    again = Acts(_situation(PlanarPose(x_m=0.15, y_m=0.0, yaw_rad=0.0), acts.obstacles))
    looking = backing.step(MotionEnded("arrived"), again)
    assert again.requests == [Capture()] and looking.leg is Leg.LOOKING and looking.looks == 0


def test_a_blocked_turn_to_look_is_turned_back_then_backed_up_from():
    """A turn towards the first leg that sweeps a corner into an unseen object (the camera's
    blind zone) is undone like a blocked route, instead of ending the drive at once: before,
    the next plan turned into the same object again and again (baseline multi-task-8)."""
    drive = Drive(_fixed(Route(((0.0, 1.0),), None)))
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)))
    turning = drive.begin(acts)
    assert turning.leg is Leg.TURNING_TO_LOOK and turning.route_start == (0.0, 0.0, 0.0)
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.6)))
    back = turning.step(MotionEnded("blocked", "collision with an object"), acts)
    assert back.leg is Leg.TURNING_BACK and back.recoveries == 1
    assert [r for r in acts.requests if isinstance(r, Move)] == [Move((), 0.0)]
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0), acts.obstacles))
    backing = back.step(MotionEnded("arrived"), acts)
    assert backing.leg is Leg.BACKING_UP
    assert [r for r in acts.requests if isinstance(r, Move)] == [Move(((-0.25, 0.0),), None, True, in_base_frame=True)]


def test_it_gives_up_after_its_recoveries():
    driving = Drive(_fixed(Route(((1.0, 0.0),), None)), Leg.DRIVING, recoveries=2, route_points=((1.0, 0.0),))
    ended = driving.step(MotionEnded("blocked", "bumped"), Acts(_situation(PlanarPose(x_m=0.4, y_m=0.0, yaw_rad=0.0))))
    assert ended == DriveFailed("drive blocked: bumped")


def test_a_pick_up_without_a_pose_answers_with_pick_done():
    """Before, a PickUp that had to detect first answered DetectionDone here, which the policy
    (waiting for PickDone) ignored until the pick deadline."""
    for where in (None, (1.0, 0.0)):
        pick = activity_for(io.PickUp(7, "car", where))
        step = pick.step(Begin(), _situation(None))
        assert step.activity is None and step.requests == ()
        assert step.answer == io.PickDone(7, False, None, "no positioning pose of the observer")


def test_a_detection_without_a_stored_model_looks_at_nothing():
    step = activity_for(io.DetectByModel(3, "car")).step(Begin(), _situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)))
    assert step.requests == () and step.activity is None
    assert step.answer == io.DetectionDone(3, False, detail="no stored model of 'car'")


def test_an_observation_pose_needs_both_positioning_poses():
    intent = io.PlanObservation(4, "gesturer", "car", "right", 1)
    step = activity_for(intent).step(Begin(), _situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)))
    assert step.answer == io.ObservationPoseReached(4, False, "no positioning pose of gesturer") and not step.requests


def test_a_blocked_turn_only_route_is_turned_back_and_left_forwards_from_a_contact_behind():
    """A route that is only a turn (the pose it plans is where it stands) swept a rear corner
    into an object nobody saw (open-room seed 3: three rounds ended so, each at once). It is
    undone like any route: turned back, then, as the contact is behind the base centre, it
    moves forwards away from it (backing up would push into it)."""
    turning = Drive(_fixed(Route((), -0.8)), Leg.DRIVING, route_start=(0.0, 0.0, -1.2), route_points=())
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=-1.23)))
    back = turning.step(MotionEnded("blocked", "collision with an object", Point2D(x_m=-0.3, y_m=0.2)), acts)
    assert back.leg is Leg.TURNING_BACK and back.recoveries == 1
    assert [r for r in acts.requests if isinstance(r, Move)] == [Move((), -1.2)]
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=-1.2), acts.obstacles))
    away = back.step(MotionEnded("arrived"), acts)
    assert away.leg is Leg.BACKING_UP
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    assert not move.reverse and move.in_base_frame and move.waypoints_xy_m[0][0] > 0.2  # forwards, away from it


def test_a_drive_blocked_ahead_still_backs_up():
    driving = Drive(
        _fixed(Route(((1.0, 0.0),), None)), Leg.DRIVING, route_start=(0.0, 0.0, 0.0), route_points=((1.0, 0.0),)
    )
    acts = Acts(_situation(PlanarPose(x_m=0.4, y_m=0.0, yaw_rad=0.0)))
    driving.step(MotionEnded("blocked", "bumped", Point2D(x_m=0.7, y_m=0.1)), acts)
    assert [r for r in acts.requests if isinstance(r, Move)] == [Move(((-0.25, 0.0),), None, True, in_base_frame=True)]


def test_moving_away_from_a_contact_keeps_off_what_it_knows():
    """Multi-task seed 11: moving forwards away from a contact behind, it drove into the car it
    had just put down. The move keeps the box off every known object but the one touched: with
    no room that way it plans from where it stands."""
    put_down = Disc(0.42, 0.0, 0.06)  # the front edge plus the margin reaches it at once
    memory = ObstacleMemory(known=(put_down,))
    turning = Drive(_fixed(Route((), 0.5)), Leg.DRIVING, route_start=(0.0, 0.0, 0.0), route_points=())
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0), memory))
    back = turning.step(MotionEnded("blocked", "collision with an object", Point2D(x_m=-0.3, y_m=0.15)), acts)
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0), acts.obstacles))
    after = back.step(MotionEnded("arrived"), acts)
    assert after.leg is Leg.LOOKING and acts.requests == [Capture()]  # no move into the car, nor into the contact


def test_before_a_turn_that_would_sweep_into_a_known_object_it_drives_straight_to_room():
    """Demo-like seed 24: standing beside the teddy it had bumped, every plan began with a turn
    in place that swept the base's rear corner into it again (five contacts at one spot). Now
    it first drives straight away from it (forwards: the teddy is behind the base centre) to
    where that turn is clear, then plans again."""
    teddy = Disc(-0.25, 0.3, 0.05)  # beside the rear corner: clear now, swept by a 90 deg turn
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0), ObstacleMemory(known=(teddy,))))
    drive = Drive(_fixed(Route(((0.0, 1.0),), None))).begin(acts)
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    assert (
        not move.reverse and move.in_base_frame and move.waypoints_xy_m[0][0] > 0.0 and move.waypoints_xy_m[0][1] == 0.0
    )
    assert drive.leg is Leg.BACKING_UP and drive.recoveries == 1
    after = Acts(_situation(PlanarPose(x_m=move.waypoints_xy_m[0][0], y_m=0.0, yaw_rad=0.0), acts.obstacles))
    assert drive.step(MotionEnded("arrived"), after).leg is Leg.LOOKING  # a look, then the plan from there
    clear = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0), ObstacleMemory(known=(Disc(-0.25, 0.9, 0.05),))))
    assert Drive(_fixed(Route(((0.0, 1.0),), None))).begin(clear).leg is Leg.TURNING_TO_LOOK  # nothing in the way


def test_a_blocked_move_away_from_an_obstacle_is_remembered_and_planned_from_while_recoveries_remain():
    """Occluders seed 46: beside a long low wall, the straight move away from one contact met
    the wall again. Before, the drive failed at once, and every round tried the same move from
    the same spot. Now the new contact is remembered and it plans again from here; with its
    recoveries used up the drive fails."""
    backing = Drive(_fixed(Route(((1.0, 0.0),), None)), Leg.BACKING_UP, recoveries=1)
    acts = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)))
    contact = Point2D(x_m=-0.3, y_m=-0.2)
    after = backing.step(MotionEnded("blocked", "collision with an object", contact), acts)
    assert isinstance(after, Drive) and after.leg is Leg.LOOKING
    assert [r for r in acts.requests if not isinstance(r, Say)] == [Capture()]
    assert any(math.dist((d.x_m, d.y_m), (-0.3, -0.2)) < 0.15 for d in acts.obstacles.known)
    spent = replace(backing, recoveries=acts.params.max_recoveries)
    here = Acts(_situation(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)))
    ended = spent.step(MotionEnded("blocked", "collision with an object", contact), here)
    assert ended == DriveFailed("backing away from an obstacle: blocked collision with an object")


def test_a_move_away_blocked_at_the_base_side_turns_that_side_away_from_it():
    """Clutter seed 87: the base's left side hugged a duck whose outline reached past the
    side's line; backing up and driving on were both blocked at once, fourteen times. A
    contact beside the base, ahead of its centre on the left, is left by turning right."""
    me = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    backing = Drive(_fixed(Route(((1.0, 0.0),), None)), Leg.BACKING_UP, recoveries=1)
    acts = Acts(_situation(me))
    turned = backing.step(MotionEnded("blocked", "collision with an object", Point2D(x_m=0.15, y_m=0.19)), acts)
    moves = [r for r in acts.requests if isinstance(r, Move)]
    assert len(moves) == 1 and moves[0].waypoints_xy_m == () and moves[0].final_yaw_rad is not None
    assert -0.5 < moves[0].final_yaw_rad < -0.2  # right: the left side's front stretch moves outwards
    assert turned.leg is Leg.BACKING_UP and turned.recoveries == 2
    behind = Acts(_situation(me))
    backing.step(MotionEnded("blocked", "collision with an object", Point2D(x_m=-0.15, y_m=0.19)), behind)
    turn_left = next(r for r in behind.requests if isinstance(r, Move)).final_yaw_rad
    assert turn_left is not None and 0.2 < turn_left < 0.5  # behind the centre: left
    ahead = Acts(_situation(me))
    looking = backing.step(MotionEnded("blocked", "collision with an object", Point2D(x_m=0.3, y_m=0.0)), ahead)
    assert looking.leg is Leg.LOOKING and ahead.requests[-1] == Capture()  # the front face: plan again, as before
    crowded = Acts(_situation(me, ObstacleMemory(known=(Disc(0.25, -0.33, 0.05),))))  # the turn right sweeps into it
    backing.step(MotionEnded("blocked", "collision with an object", Point2D(x_m=0.15, y_m=0.19)), crowded)
    assert not [r for r in crowded.requests if isinstance(r, Move)]


def test_wedged_after_a_pick_it_backs_as_far_as_the_turn_needs_beyond_the_base_s_length():
    """Mixed seed 4: after picking the ball among six objects, facing 32 deg, the turn to -85
    deg swept the rear corner into a filler behind-left; it was clear 0.45-0.5 m back, but the
    straight moves tried went 0.4 m only, so the base turned into it, three rounds in a row.
    Now it backs straight far enough (positions and sizes as in that session)."""
    me = PlanarPose(x_m=4.48, y_m=4.38, yaw_rad=0.55)
    known = (
        Disc(4.17, 4.60, 0.08),  # the filler behind-left
        Disc(4.50, 4.78, 0.09),  # block
        Disc(4.94, 4.21, 0.09),  # duck
        Disc(4.88, 4.62, 0.12),  # the ball, just put down ahead
    )
    situation = _situation(me, ObstacleMemory(known=known))
    room = replace(situation.resources.drive, workspace_m=(2.5, 7.4, 1.2, 6.5))
    acts = Acts(replace(situation, resources=replace(situation.resources, drive=room)))
    heading = math.radians(-85.0)
    drive = Drive(_fixed(Route(((me.x_m + math.cos(heading), me.y_m + math.sin(heading)),), None))).begin(acts)
    (move,) = [r for r in acts.requests if isinstance(r, Move)]
    assert move.waypoints_xy_m, f"it turned at once instead of making room: {move}"
    back_m = -move.waypoints_xy_m[0][0]
    assert drive.leg is Leg.BACKING_UP and move.in_base_frame and 0.4 < back_m <= 0.6, move
