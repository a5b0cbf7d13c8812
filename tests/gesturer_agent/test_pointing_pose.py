"""From a sighting to a pointing pose with the Planning core, and the policy run on real plans.

The sightings here are built from the demo scenario's layout: the test plays a perfect
detector. The agent's code gets only the sighting, never the scenario's objects.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.gesturer.ik import angle_to_target_rad, target_side
from agents.gesturer.pointing_pose import SceneParams, plan_pointing_pose, planning_grid
from agents.gesturer.policy_types import PlanPointingPose, PolicyConfig, Sighting
from agents.gesturer.settings import GesturerSettings
from agents.gesturer.unknown_obstacles import UnknownObjectParams, unknown_objects
from agents.planning.grid import Disc
from agents.planning.pointing import success_probability
from protocol.messages import ObservationResult, PleasePoint, ShowRequest
from protocol.messages.geometry import PlanarPose
from tests.described import demo_scenario, gesturer_body, gesturer_scene
from tests.gesturer_agent.harness import Harness

DEMO = demo_scenario()
PARAMS = gesturer_scene(GesturerSettings())
START = PlanarPose(x_m=DEMO.gesturer.start.x_m, y_m=DEMO.gesturer.start.y_m, yaw_rad=DEMO.gesturer.start.yaw_rad)
SYMBOLS = [o.symbol for o in DEMO.objects]
OBJECTS = np.array([[o.pose.x_m, o.pose.y_m, o.height_m / 2.0] for o in DEMO.objects])


def request(target: int, avoid=(), base=START) -> PlanPointingPose:
    return PlanPointingPose(1, SYMBOLS[target], 1, base, Sighting(OBJECTS, target), tuple(avoid))


@pytest.mark.parametrize("target", range(len(SYMBOLS)))
def test_every_demo_object_gets_a_free_pose_better_than_staying(target):
    event, plan = plan_pointing_pose(request(target), PARAMS)
    assert event.plan is not None and plan is not None, event.reason
    goal = event.plan.goal
    grid = planning_grid(PARAMS, OBJECTS)
    assert not grid.occupied[grid.spec.cell_of(goal.x_m, goal.y_m)]
    assert event.plan.waypoints_xy_m[-1] == pytest.approx((goal.x_m, goal.y_m))
    # it faces the target and its success is eq 3 from that pose at shoulder height
    target_xy = OBJECTS[target, :2]
    assert math.cos(goal.yaw_rad - math.atan2(target_xy[1] - goal.y_m, target_xy[0] - goal.x_m)) > 0.999
    origin = np.array([goal.x_m, goal.y_m, PARAMS.pointing.shoulder_height_m])
    p_goal = float(success_probability(origin, OBJECTS, target, PARAMS.pointing.kappa))
    assert event.plan.predicted_success == pytest.approx(p_goal)
    assert event.plan.t_total_s <= plan.stay.t_total_s + 1e-9


def test_avoided_pose_and_observer_are_kept_clear():
    first, _ = plan_pointing_pose(request(0), PARAMS)
    goal = first.plan.goal
    again, _ = plan_pointing_pose(request(0, avoid=[goal]), PARAMS)
    assert math.hypot(again.plan.goal.x_m - goal.x_m, again.plan.goal.y_m - goal.y_m) > PARAMS.avoid_radius_m
    near_observer, _ = plan_pointing_pose(request(0), PARAMS, observer_xy_m=(goal.x_m, goal.y_m))
    assert math.hypot(near_observer.plan.goal.x_m - goal.x_m, near_observer.plan.goal.y_m - goal.y_m) > 0.5


@pytest.mark.parametrize("target", range(len(SYMBOLS)))
def test_a_new_round_leaves_the_failed_pose_it_stands_at(target):
    """Standing where the last round failed, the GA points from elsewhere: the failed pose is
    not to point from, and it does not wall the GA in (occluders seed 1 pointed from one pose
    in all three rounds)."""
    first, _ = plan_pointing_pose(request(target), PARAMS)
    failed = first.plan.goal
    again, plan = plan_pointing_pose(request(target, avoid=[failed], base=failed), PARAMS)
    assert again.plan is not None and plan is not None, again.reason
    goal = again.plan.goal
    assert math.hypot(goal.x_m - failed.x_m, goal.y_m - failed.y_m) > PARAMS.avoid_radius_m
    assert len(again.plan.waypoints_xy_m) >= 1 and again.plan.predicted_success > 0.0


def test_the_failed_pose_again_when_nothing_else_is_free():
    """A map with room for nothing but the failed pose: pointing from it again beats no plan."""
    room = SceneParams(-0.45, 0.45, -0.45, 0.45, resolution_m=0.1, avoid_radius_m=1.0)
    here = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    objects = np.array([[0.3, 0.3, 0.05]])
    event, _ = plan_pointing_pose(PlanPointingPose(1, "car", 2, here, Sighting(objects, 0), (here,)), room)
    assert event.plan is not None, event.reason


def test_a_far_target_is_pointed_at_from_where_the_camera_can_confirm_it():
    """Seen 3.6 m away with nothing near it, the GA would point from where it stands (P 1, no
    motion); its camera does not confirm a target that far, so it drives within
    max_pointing_range_m first."""
    room = SceneParams(-2.0, 2.0, -2.0, 2.0, resolution_m=0.1)
    here = PlanarPose(x_m=-1.8, y_m=-1.8, yaw_rad=0.0)
    objects = np.array([[0.75, 0.75, 0.05]])
    event, plan = plan_pointing_pose(PlanPointingPose(1, "car", 1, here, Sighting(objects, 0), ()), room)
    assert event.plan is not None and plan is not None, event.reason
    assert plan.stay.success > 0.99  # staying would have looked best to eq 3 alone
    goal = event.plan.goal
    assert math.hypot(goal.x_m - 0.75, goal.y_m - 0.75) <= room.max_pointing_range_m + 1e-9
    near = SceneParams(-2.0, 2.0, -2.0, 2.0, resolution_m=0.1, max_pointing_range_m=10.0)
    stays, _ = plan_pointing_pose(PlanPointingPose(1, "car", 1, here, Sighting(objects, 0), ()), near)
    assert stays.plan is not None and stays.plan.waypoints_xy_m == ()  # points from its cell


def test_a_near_target_is_pointed_at_from_where_the_camera_can_confirm_it():
    """Multi-task seed 47: 0.31 m from the block, the GA planned to point from where it stood,
    then from 0.35 and 0.39 m; the confirm look never saw the block under the camera's near
    limit, and it gave up. The nearest pose kept is min_pointing_range_m, from the camera."""
    assert 0.6 < PARAMS.min_pointing_range_m < 1.0  # the described camera's floor limit + 0.1 m
    here = PlanarPose(x_m=0.75, y_m=0.35, yaw_rad=math.pi / 2)
    objects = np.array([[0.77, 0.66, 0.05]])
    intent = PlanPointingPose(1, "block", 1, here, Sighting(objects, 0), ())
    event, _ = plan_pointing_pose(intent, PARAMS)
    assert event.plan is not None, event.reason
    goal = event.plan.goal
    assert math.hypot(goal.x_m - 0.77, goal.y_m - 0.66) >= PARAMS.min_pointing_range_m - 1e-9
    anywhere = dataclasses.replace(PARAMS, min_pointing_range_m=0.0)
    stays, _ = plan_pointing_pose(intent, anywhere)
    assert stays.plan is not None
    assert math.hypot(stays.plan.goal.x_m - 0.77, stays.plan.goal.y_m - 0.66) < PARAMS.min_pointing_range_m


def test_no_reachable_pose_is_a_reason_not_a_crash():
    small_map = SceneParams(-0.3, 0.3, -0.3, 0.3, resolution_m=0.1)
    event, plan = plan_pointing_pose(
        request(0, base=PlanarPose(x_m=5.0, y_m=5.0, yaw_rad=0.0)), small_map
    )  # GA off its map
    assert event.plan is None and plan is None and "outside" in event.reason


def test_policy_with_real_plans_points_at_each_demo_object():
    for target, symbol in enumerate(SYMBOLS):

        def plan_with_core(intent):
            return plan_pointing_pose(intent, PARAMS)[0]

        h = Harness(
            PolicyConfig(agent_id="gesturer", known_symbols=frozenset(SYMBOLS), body=gesturer_body()),
            locate=lambda intent, n, t=target: Sighting(OBJECTS, t),
        )
        h.base = START
        h.plan_answer = plan_with_core
        h.say(ShowRequest, symbol=symbol)
        h.advance(200.0)
        assert h.kinds() == ["ShowReply", "ReadyToPoint"], (symbol, h.kinds())
        h.say(PleasePoint, round=1, attempt=1)
        h.advance(15.0)
        h.say(ObservationResult, round=1, attempt=1, success=True)
        solution = h.state.conversation.solution
        arm = h.policy.config.body.arm(solution.arm)
        assert angle_to_target_rad(arm, h.base, solution.positions_rad, OBJECTS[target]) < 1e-9
        side = target_side(h.base, OBJECTS[target], h.policy.config.arm_side_tie_m)
        assert solution.arm == (side or h.policy.config.preferred_arm)


def test_the_grid_keeps_the_footprint_inside_the_map():
    """Multi-task seed 72, round 2: the teddy 0.45 m from the wall with its neighbours along
    the wall; the plan put the GA's centre 0.05 m from the wall, and the world refused the
    path three times (it checks the footprint against the map's bounds, P-6.8). Every cell
    whose centre is nearer a bound than the footprint is closed to the GA."""
    grid = planning_grid(PARAMS, OBJECTS)
    x_m, y_m = grid.spec.cell_centers_m()
    r = PARAMS.footprint_radius_m
    inside = (
        (x_m - r >= PARAMS.x_min_m)
        & (x_m + r <= PARAMS.x_max_m)
        & (y_m - r >= PARAMS.y_min_m)
        & (y_m + r <= PARAMS.y_max_m)
    )
    assert not (~inside).all() and grid.occupied[~inside].all()
    assert not grid.occupied[inside].all()


def _discs_along(x0_m: float, y0_m: float, x1_m: float, y1_m: float, n: int) -> tuple[Disc, ...]:
    """Bottom-point discs as the floor scan leaves them, 0.08 m apart, on a segment."""
    return tuple(
        Disc(x0_m + (x1_m - x0_m) * k / max(n - 1, 1), y0_m + (y1_m - y0_m) * k / max(n - 1, 1), 0.08) for k in range(n)
    )


def test_object_sized_unknown_things_away_from_known_objects_are_objects():
    """A pair of discs (one thing seen) away from every detection is one object at its centre,
    at the known objects' height, and so is a lone disc; a 1 m run of discs (a wall) is not;
    nor is a group with a disc at a detected object (that object, counted already)."""
    known = np.array([[0.0, 0.0, 0.06], [1.0, 0.0, 0.10]])
    params = UnknownObjectParams()
    thing = _discs_along(0.0, 0.5, 0.08, 0.5, 2)
    wall = _discs_along(-1.0, -1.0, 0.0, -1.0, 13)
    at_known = _discs_along(1.0, 0.04, 1.08, 0.04, 2)
    found = unknown_objects(thing + wall + at_known, known, params)
    assert found.shape == (1, 3)
    assert np.allclose(found[0], [0.04, 0.5, 0.08])
    assert unknown_objects((), known, params).shape == (0, 3)
    assert unknown_objects(wall, known, UnknownObjectParams(max_extent_m=2.0)).shape == (1, 3)
    lone = unknown_objects((Disc(0.0, -0.6, 0.08),), known, params)  # one disc: a thing seen far off
    assert np.allclose(lone, [[0.0, -0.6, 0.08]])
    # The near face of a detected object localized 0.1 m off: its discs' mean lies 0.16 m
    # from the detection, its nearest disc within known_clear_m; it is that object.
    face = _discs_along(0.9, -0.08, 0.9, -0.16, 2)
    assert unknown_objects(face, known, params).shape == (0, 3)


def test_an_unknown_thing_on_the_ray_is_a_distractor_the_planner_points_round():
    """Similar-colour seed 54: an undetected cylinder 0.12 m off the ray from the pointing pose
    to the teddy, and the observer found all 9 gestures ambiguous. With the thing the GA's
    camera saw counted as an object, eq 3 at the poses behind it falls, and the chosen pose
    has it off the ray."""
    room = SceneParams(-2.0, 2.0, -2.0, 2.0, resolution_m=0.1)
    here = PlanarPose(x_m=0.0, y_m=1.6, yaw_rad=-math.pi / 2)
    target = np.array([[0.0, -0.5, 0.06]])
    thing = _discs_along(-0.04, 0.1, 0.04, 0.1, 2)  # between the GA and the target
    blind, _ = plan_pointing_pose(PlanPointingPose(1, "teddy", 1, here, Sighting(target, 0), ()), room)
    seen, plan = plan_pointing_pose(PlanPointingPose(1, "teddy", 1, here, Sighting(target, 0), (), thing, thing), room)
    bumped, _ = plan_pointing_pose(PlanPointingPose(1, "teddy", 1, here, Sighting(target, 0), (), thing), room)
    assert blind.plan is not None and seen.plan is not None and plan is not None
    assert plan.success[plan.spec.cell_of(0.0, 1.0)] < 0.8
    pair = np.vstack([target, [[0.0, 0.1, 0.06]]])

    def truly(goal: PlanarPose) -> float:
        origin = np.array([[[goal.x_m, goal.y_m, room.pointing.shoulder_height_m]]])
        return float(success_probability(origin, pair, 0, room.pointing.kappa)[0, 0])

    assert truly(blind.plan.goal) < 0.8  # without it, the GA points across the thing
    assert truly(seen.plan.goal) > 0.9
    assert bumped.plan is not None and truly(bumped.plan.goal) < 0.8  # a bump is an obstacle only
