"""The OA's put-down (P-6.10, protocol 1.2): ok, unreachable, occupied, not carrying."""

from __future__ import annotations

import math

import pytest

from world_sim.errors import InvalidCommandError


def _pick_car(world):
    oa = world.observer_id
    car = world.object_pose("car")
    world.set_robot_pose(oa, car.x_m, car.y_m - 0.5, math.pi / 2)
    assert world.pick(oa).success
    return world.robot_pose(oa)


def _truth(world):
    return {o["symbol"]: o for o in world.truth()["objects"]}


def test_place_puts_the_carried_object_on_the_floor_at_the_point(world):
    oa = world.observer_id
    me = _pick_car(world)
    # a point 0.5 m ahead and 20 deg to the left of the heading, free floor
    heading = me.yaw_rad + math.radians(20.0)
    at = (me.x_m + 0.5 * math.cos(heading), me.y_m + 0.5 * math.sin(heading))
    result = world.place(oa, at)
    assert (result.success, result.reason) == (True, "placed")
    assert result.object_handle == world.object_handle("car")
    car = _truth(world)["car"]
    assert car["carried_by"] is None
    assert math.dist((car["x_m"], car["y_m"]), at) < 1e-9
    assert world.object_pose("car").x_m == pytest.approx(at[0])
    # the gripper is free again: the car can be picked once more, and another place finds nothing
    assert world.place(oa, at).reason == "not_carrying"
    assert world.pick(oa).object_handle == world.object_handle("car")


def test_place_in_front_when_no_point_is_given(world):
    oa = world.observer_id
    me = _pick_car(world)
    result = world.place(oa)
    assert result.success and result.position_m is not None
    distance = math.dist(result.position_m, (me.x_m, me.y_m))
    spec = world.scenario.observer
    assert spec.pick_reach_min_m <= distance <= spec.pick_reach_max_m


@pytest.mark.parametrize(
    ("distance_m", "bearing_deg"),
    [(0.1, 0.0), (1.2, 0.0), (0.5, 60.0), (0.5, 180.0)],
)
def test_a_point_out_of_reach_is_refused_and_nothing_moves(world, distance_m, bearing_deg):
    oa = world.observer_id
    me = _pick_car(world)
    heading = me.yaw_rad + math.radians(bearing_deg)
    at = (me.x_m + distance_m * math.cos(heading), me.y_m + distance_m * math.sin(heading))
    result = world.place(oa, at)
    assert (result.success, result.reason) == (False, "out_of_reach")
    assert _truth(world)["car"]["carried_by"] == oa


def test_a_point_on_another_object_is_refused_as_occupied(world):
    oa = world.observer_id
    _pick_car(world)
    other = next(s for s in world.object_symbols if s != "car")
    target = world.object_pose(other)
    world.set_robot_pose(oa, target.x_m - 0.5, target.y_m, 0.0)
    result = world.place(oa, (target.x_m, target.y_m))
    assert (result.success, result.reason) == (False, "occupied")
    assert _truth(world)["car"]["carried_by"] == oa
    assert world.object_pose(other) == target


def test_place_with_nothing_carried_and_by_the_gesturer(world):
    assert world.place(world.observer_id).reason == "not_carrying"
    with pytest.raises(InvalidCommandError):
        world.place(world.gesturer_id)
    _pick_car(world)
    with pytest.raises(InvalidCommandError):
        world.place(world.observer_id, (math.nan, 0.0))
