"""After a pick in a pocket the observer backs out the way it came to where it can turn round
(pick.back_out_m). Mixed seed 19: it picked the car between four objects, stood where no turn
was clear, and before it moved the gesturer stopped to point right behind it, on its only way
out; every observation round then failed. Positions and sizes (half
diagonals) as in that session."""

from __future__ import annotations

import math
from dataclasses import replace

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, MotionEnded, Move, PickAnswered, Situation
from agents.observer.activities.pick import PICK_LEG_M, PickUp, back_out_m, spin_clear
from agents.observer.obstacles import ObstacleMemory
from agents.planning.grid import Disc
from protocol.messages import Header, PickResult
from protocol.messages.geometry import PlanarPose
from tests.described import observer_drive
from tests.observer_node.test_activities import _situation as activity_situation

DRIVE = observer_drive()
HEADER = Header(sender="world", seq=0, stamp_ns=0)
CAR = (8.66, -6.78)
POCKET = (
    Disc(8.16, -7.56, 0.10),  # duck, left
    Disc(9.29, -7.26, 0.06),  # ball, right
    Disc(9.35, -7.58, 0.12),  # teddy, right behind
    Disc(8.25, -6.98, 0.085),  # block, left ahead
    Disc(9.33, -6.72, 0.09),  # mug
    Disc(8.62, -6.34, 0.06),  # a look-alike of the car, ahead
    Disc(9.01, -6.37, 0.06),  # the other look-alike
)
PICK_POSE = PlanarPose(x_m=8.60, y_m=-7.40, yaw_rad=math.radians(86.0))
GESTURER = PlanarPose(x_m=8.45, y_m=-6.05, yaw_rad=-1.27)  # where it pointed from, ahead


def _situation(me: PlanarPose, known: tuple[Disc, ...]) -> Situation:
    """test_activities' situation, in the session's room, with the gesturer where it pointed from."""
    room = (3.298, 10.848, -8.698, -4.548)
    situation = activity_situation(me, ObstacleMemory(known=known))
    drive = replace(situation.resources.drive, workspace_m=room)
    return replace(
        situation,
        poses={"observer": me, "gesturer": GESTURER},
        resources=replace(situation.resources, drive=drive),
    )


def _picked(me: PlanarPose, known: tuple[Disc, ...]):
    """The PickUp's step on the world's answer, with the car in the memory until then."""
    picking = PickUp(5, "car", CAR, picking=True)
    acts = Acts(_situation(me, (Disc(*CAR, 0.08), *known)))
    result = PickResult(header=HEADER, command_id=1, success=True, body_handle="body-1")
    return picking.step_in(PickAnswered(result), acts)


def test_in_the_pocket_it_backs_out_the_way_it_came_to_where_it_can_turn_round():
    step = _picked(PICK_POSE, POCKET)
    assert step.answer is None and step.activity is not None and step.activity.awaits_motion
    (move,) = [r for r in step.requests if isinstance(r, Move)]
    assert move.in_base_frame and move.reverse and move.final_yaw_rad is None
    back_m = -move.waypoints_xy_m[0][0]
    assert 0.0 < back_m <= PICK_LEG_M and move.waypoints_xy_m[0][1] == 0.0
    c, s = math.cos(PICK_POSE.yaw_rad), math.sin(PICK_POSE.yaw_rad)
    there = (PICK_POSE.x_m - back_m * c, PICK_POSE.y_m - back_m * s, PICK_POSE.yaw_rad)
    assert spin_clear(there, POCKET, DRIVE)
    assert not spin_clear((there[0] + 0.05 * c, there[1] + 0.05 * s, there[2]), POCKET, DRIVE), "not the nearest"
    # the pick is answered once the base has backed out, blocked or not
    for status in ("arrived", "blocked"):
        after = step.activity.step(
            MotionEnded(status), _situation(PlanarPose(x_m=there[0], y_m=there[1], yaw_rad=there[2]), POCKET)
        )
        assert after.activity is None and after.answer == io.PickDone(5, True, "body-1", "")


def test_with_room_to_turn_round_the_pick_is_answered_at_once():
    step = _picked(PICK_POSE, POCKET[4:])  # only what lies ahead is left
    assert step.activity is None and step.answer == io.PickDone(5, True, "body-1", "")
    assert not [r for r in step.requests if isinstance(r, Move)]


def test_it_does_not_back_into_the_gesturer_or_a_pocket_with_no_way_out():
    behind = PlanarPose(x_m=8.75, y_m=-8.05, yaw_rad=0.55)  # where the GA stood later, behind the base
    acts = Acts(_situation(PICK_POSE, POCKET))
    acts_with_ga_behind = Acts(replace(acts.situation, poses={"observer": PICK_POSE, "gesturer": behind}))
    assert back_out_m(acts_with_ga_behind) == 0.0
    walled = (*POCKET, Disc(8.60, -7.95, 0.10))  # an object where the way out was
    assert back_out_m(Acts(_situation(PICK_POSE, walled))) == 0.0
