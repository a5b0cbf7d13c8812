"""Picking only what was seen (issue 15, item 5): the world picks the nearest object in the
gripper's cone, and the camera cannot see that cone from the pick pose (the near blind zone).
Measured: clutter seed 7 picked a car the observer never saw, 0.46 m in front of its pick
pose, inside the cone and nearer than the target. So the observer keeps where it has seen the
floor free (floor_seen.py), prefers pick poses whose cone it has seen, and otherwise looks at
the cone from farther away first (approach.survey_approach, PickUp). Frames are ray-cast from
the observer's real camera mount (tests/observer_perception's renderer)."""

from __future__ import annotations

import math

import numpy as np

from agents.observer import policy_io as io
from agents.observer.activities import activity_for
from agents.observer.activities.base import (
    ActivityParams,
    Acts,
    Begin,
    Capture,
    Captured,
    MotionEnded,
    Move,
    Pick,
    PickAnswered,
    Place,
    PlaceAnswered,
    Resources,
    Say,
    Situation,
)
from agents.observer.approach import (
    CONE_SPARE_RAD,
    REACH_SPARE_M,
    Approach,
    NoApproach,
    box_clear,
    occupancy,
    pick_approach,
    survey_approach,
)
from agents.observer.floor_seen import FloorSeen, pick_region_points, unseen_places
from agents.observer.obstacles import ObstacleMemory
from agents.observer.perception.frames import PinholeIntrinsics
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.pipeline import ObjectSearch
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams
from protocol.kinematics import base_to_world, frame_matrix
from protocol.messages import CameraFrame, Header
from protocol.messages.geometry import PlanarPose
from tests.described import observer_description, observer_drive
from tests.observer_perception.synthetic import axis_box, render
from world_sim.gripper import picked_index

DESCRIPTION = observer_description()
DRIVE = observer_drive()
MOTION = MotionParams(linear_speed_m_s=0.5, angular_speed_rad_s=1.0)
INTRINSICS = PinholeIntrinsics.from_hfov(
    DESCRIPTION.camera.width_px, DESCRIPTION.camera.height_px, DESCRIPTION.camera.hfov_rad
)


def _frame(pose, boxes=()):
    cam2world = base_to_world(*pose) @ frame_matrix(DESCRIPTION.camera.mount)
    return render(list(boxes), cam2world, INTRINSICS, np.random.default_rng(1))


def _seen(pose, boxes=()) -> FloorSeen:
    return FloorSeen().with_view(_frame(pose, boxes), DESCRIPTION.camera.max_range_m)


def _cone(goal, d_target):
    return pick_region_points(
        goal, d_target, DRIVE.pick_reach_m[0], DRIVE.pick_half_angle_rad, REACH_SPARE_M, CONE_SPARE_RAD
    )


def test_the_floor_is_seen_in_view_not_in_the_blind_zone_nor_behind_an_object():
    floor = _seen((0.0, 0.0, 0.0))
    x = np.array([0.5, 1.2, 2.0, 1.2, -1.0])
    y = np.array([0.0, 0.0, 0.0, 1.5, 0.0])
    # the near blind zone (0.5 m ahead), in view (1.2, 2 m ahead), beside the view, behind
    assert floor.seen(x, y).tolist() == [False, True, True, False, False]
    box = axis_box([1.2, 0.0, 0.1], [0.2, 0.2, 0.2], [200, 40, 40])
    behind = _seen((0.0, 0.0, 0.0), [box]).seen(np.array([1.45, 1.2]), np.array([0.0, 0.6]))
    assert behind.tolist() == [False, True]  # the floor right behind the box is hidden


def test_a_view_from_the_pick_pose_leaves_its_cone_unseen_one_from_farther_away_does_not():
    """From the pick pose the cone lies in the near blind zone: an object there would not be
    seen (clutter seed 7). Backed off 0.8 m, the same cone is in view."""
    target = Disc(0.6, 0.0, 0.06)
    goal = (0.0, 0.0, 0.0)
    cone = _cone(goal, 0.6)
    assert unseen_places(cone, _seen(goal), [target]).shape[0] > len(cone) // 2
    assert unseen_places(cone, _seen((-0.8, 0.0, 0.0)), [target]).shape[0] == 0


def test_a_pick_pose_whose_cone_was_seen_is_preferred_within_the_budget():
    """The robot comes from -x; the quickest pose picks from the -x side, but only the +x
    side's cone was seen: that is taken while it costs at most ``unseen_cost_s`` more."""
    target = (0.0, 0.0)
    grid = occupancy([], None, DRIVE, [Disc(*target, DRIVE.pick_distance_m[0] - 0.1)], DRIVE.approach_radius_m)
    start = (-1.5, 0.0, 0.0)

    def seen_from_the_east(goals, d_targets):
        return goals[:, 0] > 0.3

    quickest = pick_approach(grid, start, target, DRIVE, MOTION)
    assert isinstance(quickest, Approach) and quickest.goal[0] < 0.0 and quickest.region_seen
    seen = pick_approach(grid, start, target, DRIVE, MOTION, region_clear=seen_from_the_east, unseen_cost_s=30.0)
    assert isinstance(seen, Approach) and seen.goal[0] > 0.3 and seen.region_seen
    hurried = pick_approach(grid, start, target, DRIVE, MOTION, region_clear=seen_from_the_east, unseen_cost_s=0.5)
    assert isinstance(hurried, Approach) and hurried.goal[0] < 0.0 and not hurried.region_seen


def test_a_survey_pose_sees_the_unseen_places_past_the_blind_zone_round_an_occluder():
    places = _cone((0.0, 0.0, 0.0), 0.6)
    occluder = Disc(-1.2, 0.0, 0.15)  # straight behind the pick pose, where the look would come from
    grid = occupancy([occluder], None, DRIVE, [Disc(0.6, 0.0, 0.32)], DRIVE.approach_radius_m)
    survey = survey_approach(grid, (-1.6, 1.0, 0.0), places, DRIVE, MOTION, [occluder])
    assert isinstance(survey, Approach)
    vx, vy, yaw = survey.goal
    camera = (vx + DRIVE.view.forward_m * math.cos(yaw), vy + DRIVE.view.forward_m * math.sin(yaw))
    distances = np.hypot(places[:, 0] - vx, places[:, 1] - vy)
    assert distances.min() >= DRIVE.blind_radius_m
    bearings = np.arctan2(places[:, 1] - camera[1], places[:, 0] - camera[0]) - yaw
    assert np.all(np.abs(np.remainder(bearings + math.pi, 2 * math.pi) - math.pi) <= DRIVE.view.half_hfov_rad)
    # the sight line to the cone's centre passes the occluder
    centre = places.mean(axis=0)
    t = np.linspace(0.0, 1.0, 50)
    line = np.column_stack([camera[0] + t * (centre[0] - camera[0]), camera[1] + t * (centre[1] - camera[1])])
    assert np.min(np.hypot(line[:, 0] - occluder.x_m, line[:, 1] - occluder.y_m)) > occluder.radius_m


def test_no_survey_pose_is_a_typed_answer():
    grid = occupancy([], None, DRIVE)
    assert isinstance(survey_approach(grid, (0.0, 0.0, 0.0), np.zeros((0, 2)), DRIVE, MOTION), NoApproach)
    far_away = np.array([[50.0, 50.0]])
    assert survey_approach(grid, (0.0, 0.0, 0.0), far_away, DRIVE, MOTION).constraint == "route"


def _situation(me, obstacles: ObstacleMemory, surveys: int = 2) -> Situation:
    resources = Resources(
        PerceptionParams(),
        detection_model=None,
        fov_table=None,
        drive=DRIVE,
        params=ActivityParams(max_pick_surveys=surveys),
    )
    return Situation(
        now_ns=1_000_000_000,
        agent_id="observer",
        tracked_ids=("observer",),
        poses={"observer": PlanarPose(x_m=me[0], y_m=me[1], yaw_rad=me[2])},
        obstacles=obstacles,
        resources=resources,
        linear_speed_m_s=0.5,
        angular_speed_rad_s=1.0,
        rng=lambda purpose: np.random.default_rng(0),
        models_of=lambda symbol: [],
        wall_s=lambda: 0.0,
    )


def _run(pick, me, memory, boxes=(), surveys=2, max_steps=40):
    """Step the activity as the node would: a Move ends where it goes, a Capture is answered
    with the frame from there; until it asks the world to pick. Returns the log lines, the
    poses frames were taken at and the pose it picks from."""
    step = pick.step(Begin(), _situation(me, memory, surveys))
    said, captured_at = [], []
    for _ in range(max_steps):
        said += [r.text for r in step.requests if isinstance(r, Say)]
        if any(isinstance(r, Pick) for r in step.requests):
            return said, captured_at, me
        assert step.activity is not None, said
        event = None
        for request in step.requests:
            if isinstance(request, Move):
                if request.waypoints_xy_m:
                    x, y = request.waypoints_xy_m[-1]
                    yaw = me[2] if len(request.waypoints_xy_m) == 0 else math.atan2(y - me[1], x - me[0])
                    me = (x, y, yaw)
                if request.final_yaw_rad is not None:
                    me = (me[0], me[1], request.final_yaw_rad)
                event = MotionEnded("arrived")
            elif isinstance(request, Capture):
                captured_at.append(me)
                event = Captured(_frame(me, boxes), CameraFrame.model_construct())
        assert event is not None, step.requests
        step = step.activity.step(event, _situation(me, step.obstacles, surveys))
    raise AssertionError(f"no pick within {max_steps} steps: {said}")


def test_a_pick_up_looks_at_an_unseen_cone_first_then_picks_from_what_it_saw():
    """0.8 m from the target, nothing of the floor seen, an unseen box 0.35 m in front of the
    robot (below the camera's view): picking from the quickest pose, the world would take the
    box (clutter seed 7's failure). With the look first, it sees the box and picks the target
    from a pose whose cone holds nothing else."""
    target, box_xy = (0.5, 0.5), (0.15, 0.45)
    box = axis_box([*box_xy, 0.06], [0.12, 0.12, 0.12], [40, 200, 40])
    memory = ObstacleMemory(known=(Disc(*target, 0.06),))
    start = (-0.3, 0.5, 0.0)
    objects = [target, box_xy]

    said, _, at = _run(activity_for(io.PickUp(4, "car", target)), start, memory, [box], surveys=0)
    assert any("part of the gripper's cone unseen" in line for line in said), said
    assert picked_index(at, objects, DRIVE.pick_reach_m, DRIVE.pick_half_angle_rad) == 1  # the box

    said, captured_at, at = _run(activity_for(io.PickUp(4, "car", target)), start, memory, [box])
    assert any("looking at the gripper's cone first" in line for line in said), said
    assert any(math.dist(pose[:2], target) >= DRIVE.blind_radius_m for pose in captured_at)
    assert picked_index(at, objects, DRIVE.pick_reach_m, DRIVE.pick_half_angle_rad) == 0


def test_seen_floor_survives_contacts_picks_and_places():
    floor = _seen((0.0, 0.0, 0.0))
    memory = ObstacleMemory(floor=floor)
    me = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    touched, _ = memory.touched(me, None, DRIVE)
    assert touched.floor == floor
    assert memory.picked((1.0, 0.0)).floor == floor and memory.placed((1.0, 0.0), 0.06).floor == floor
    acts = Acts(_situation((0.0, 0.0, 0.0), memory))
    acts.remember(ObjectSearch(False, None, None, (), ()), _frame((0.0, 0.0, math.pi)))  # a view of nothing
    assert acts.obstacles.floor.cells > floor.cells


def test_a_new_task_forgets_the_floor_seen_not_the_obstacles():
    """The experimenter may move objects between tasks: floor seen free before may hold one."""
    memory = ObstacleMemory(known=(Disc(1.0, 0.0, 0.06),), floor=_seen((0.0, 0.0, 0.0)))
    fresh = memory.new_task()
    assert fresh.floor == FloorSeen() and fresh.known == memory.known


def test_the_cone_region_includes_where_the_base_stands_and_turns():
    """Demo-like seed 7: the final turn at a pick pose swept a rear corner into a car nobody
    had seen. The places that must have been seen include the base's half diagonal round the
    pose, not only the gripper's cone."""
    goal = (0.0, 0.0, 0.0)
    reach_min, half = DRIVE.pick_reach_m[0], DRIVE.pick_half_angle_rad
    cone = pick_region_points(goal, 0.6, reach_min, half, REACH_SPARE_M, CONE_SPARE_RAD)
    around = pick_region_points(goal, 0.6, reach_min, half, REACH_SPARE_M, CONE_SPARE_RAD, footprint_m=0.4)
    assert cone[:, 0].min() >= 0.0 and around[:, 0].min() < -0.3  # behind the base too


def test_objects_not_in_the_newest_view_still_count_as_picked_instead():
    """Clutter seed 35: no pose over everything remembered, so it planned again with the base
    kept off the newest view's objects only (older memories may have been moved away); that
    view was empty, and the second plan, knowing of no neighbour, picked the block in front of
    the car. Now the remembered neighbours still count: the pick fails, saying which rule."""
    target = (0.5, 0.5)
    ring = tuple(
        Disc(target[0] + 0.2 * math.cos(a), target[1] + 0.2 * math.sin(a), 0.03)
        for a in np.linspace(0.0, math.tau, 8, endpoint=False)
    )
    memory = ObstacleMemory(known=(Disc(*target, 0.06), *ring), latest_view=())
    step = activity_for(io.PickUp(4, "car", target)).step(Begin(), _situation((-0.5, 0.5, 0.0), memory, surveys=0))
    assert step.activity is None and isinstance(step.answer, io.PickDone) and not step.answer.success
    assert "no pick pose (neighbour)" in step.answer.reason


HEADER = Header(sender="world", seq=0, stamp_ns=0)


def test_a_neighbour_in_the_way_from_every_side_is_put_aside_then_the_target_picked():
    """Clutter seeds 31, 35 and 41: from every free pick position another object would be
    picked first. The observer picks the neighbour whose absence leaves a pose, puts it down
    at a free spot outside the target's pick ring, and then picks the target: at each pick the
    world's own rule (world_sim/gripper.py) takes the object meant."""
    from protocol.messages import PickResult, PlaceResult
    from protocol.messages.geometry import Point2D

    target = (0.5, 0.5)
    ring = [(target[0] + 0.3 * math.cos(a), target[1] + 0.3 * math.sin(a)) for a in np.linspace(0, math.tau, 6, False)]
    memory = ObstacleMemory(known=(Disc(*target, 0.06), *(Disc(x, y, 0.04) for x, y in ring)))
    me, objects = (-0.5, 0.5, 0.0), [target, *ring]
    step = activity_for(io.PickUp(4, "car", target)).step(Begin(), _situation(me, memory, surveys=0))
    said, picked, placed_at = [], [], None
    for _ in range(60):
        said += [r.text for r in step.requests if isinstance(r, Say)]
        if step.activity is None:
            break
        event = None
        for request in step.requests:
            if isinstance(request, Move):
                if request.waypoints_xy_m:
                    x, y = request.waypoints_xy_m[-1]
                    me = (x, y, math.atan2(y - me[1], x - me[0]) + (math.pi if request.reverse else 0.0))
                if request.final_yaw_rad is not None:
                    me = (me[0], me[1], request.final_yaw_rad)
                event = MotionEnded("arrived")
            elif isinstance(request, Capture):
                event = Captured(_frame(me), CameraFrame.model_construct())
            elif isinstance(request, Pick):
                index = picked_index(me, objects, DRIVE.pick_reach_m, DRIVE.pick_half_angle_rad)
                picked.append(objects[index])
                event = PickAnswered(PickResult(header=HEADER, command_id=1, success=True, body_handle="b"))
            elif isinstance(request, Place):
                placed_at = request.at_xy_m
                objects[objects.index(picked[-1])] = placed_at
                at = Point2D(x_m=placed_at[0], y_m=placed_at[1])
                event = PlaceAnswered(PlaceResult(header=HEADER, command_id=1, success=True, reason="placed", at=at))
        assert event is not None, (said, step.requests)
        step = step.activity.step(event, _situation(me, step.obstacles, surveys=0))
    assert isinstance(step.answer, io.PickDone) and step.answer.success, said
    assert any("putting the one at" in line for line in said), said
    assert len(picked) == 2 and picked[0] in ring and picked[1] == target, picked
    assert placed_at is not None and math.dist(placed_at, target) > DRIVE.pick_distance_m[1] + DRIVE.footprint_radius_m


def test_the_memory_keeps_what_this_task_saw_touched_and_put_down():
    """``this_task``: obstacles from this task's views, contacts and put-downs; a new task
    starts it empty, a pick takes the picked object out of it, a view showing the floor free
    where one was takes it out too."""
    me = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    older = Disc(-1.0, 1.5, 0.06)
    memory = ObstacleMemory(known=(older,)).new_task()
    assert memory.this_task == ()
    memory, _ = memory.touched(me, None, DRIVE)
    memory = memory.placed((0.0, -1.0), 0.06)
    assert older not in memory.this_task and len(memory.this_task) == 4  # three contact discs, one put down
    assert memory.picked((0.0, -1.0)).this_task == memory.this_task[:3]
    assert memory.new_task().this_task == () and older in memory.new_task().known
    # a view of the floor where the put-down object was (it was taken away): gone from both
    view = _frame((-1.6, -1.0, 0.0))
    seen = memory.seen(
        [], [], view, DRIVE.min_object_radius_m, (DESCRIPTION.camera.min_range_m, 3.0), DRIVE.obstacle_cell_m
    )
    assert Disc(0.0, -1.0, 0.06) not in seen.known and Disc(0.0, -1.0, 0.06) not in seen.this_task


def test_with_no_way_over_everything_the_pick_still_keeps_off_this_tasks_objects():
    """Multi-task seed 43: with no pose over everything remembered, the fallback kept only the
    newest view's objects and planned the pick pose onto a duck seen earlier in the same task
    (then blocked on it). Older memories are left out first; this task's are kept."""
    from agents.observer.activities.pick import plan_pick

    target = (0.5, 0.5)
    ring = tuple(
        Disc(target[0] + 1.1 * math.cos(a), target[1] + 1.1 * math.sin(a), 0.06)
        for a in np.linspace(0.0, math.tau, 24, endpoint=False)
    )
    duck = Disc(-0.05, 0.5, 0.07)  # on the way in from the start, where the quickest pose stands
    memory = ObstacleMemory(known=ring, latest_view=()).new_task()
    memory = ObstacleMemory(known=(*memory.known, duck), latest_view=(), this_task=(duck,))
    acts = Acts(_situation((-1.2, 0.5, 0.0), memory, surveys=0))
    plan = plan_pick(acts, memory, target)
    assert isinstance(plan.approach, Approach), plan.approach
    assert plan.left_out == len(ring) and duck in plan.others
    gx, gy, gyaw = plan.approach.goal
    assert box_clear(np.array([gx]), np.array([gy]), np.array([gyaw]), [duck], DRIVE)[0]
    # over the newest view only the same pose would stand on the duck: the rule bites
    bare = ObstacleMemory(known=(*ring, duck), latest_view=())
    blind = plan_pick(Acts(_situation((-1.2, 0.5, 0.0), bare, surveys=0)), bare, target)
    assert isinstance(blind.approach, Approach) and duck not in blind.others
    bx, by, byaw = blind.approach.goal
    assert not box_clear(np.array([bx]), np.array([by]), np.array([byaw]), [duck], DRIVE)[0]
