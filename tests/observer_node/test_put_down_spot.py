"""Where the observer puts down what it carries when no point is given (issue 15, several
tasks in one session): a free spot that leaves it its way out of where it stands."""

from __future__ import annotations

import math

from agents.observer.activities.put_down import (
    PLACED_RADIUS_M,
    WAY_OUT_KEPT,
    free_spot,
    reachable_cells,
    spot_is_free,
)
from agents.observer.approach import DriveParams
from agents.observer.perception.segmentation import PlanarPose
from agents.planning.grid import Disc

ROOM = DriveParams(workspace_m=(-2.0, 2.0, -2.0, 2.0))
MUG, TEDDY = Disc(0.03, -0.16, 0.07), Disc(-0.15, -0.49, 0.1)
GESTURER_XY_M = (-1.35, -0.25)


def test_a_spot_ahead_that_would_close_the_pocket_it_stands_in_is_passed_over():
    """Multi-task seed 61: 0.4 m from the wall, facing out of the corner it had picked the
    block in, the observer put it back 0.48 m ahead, where it had been, and could reach no
    observation pose after. The spot ahead is free by clearance alone."""
    me = PlanarPose(x_m=-1.3, y_m=-1.6, yaw_rad=1.29)
    ahead = (me.x_m + 0.48 * math.cos(me.yaw_rad), me.y_m + 0.48 * math.sin(me.yaw_rad))
    assert spot_is_free(ahead, (MUG, TEDDY), GESTURER_XY_M, ROOM)
    before = reachable_cells(me, (MUG, TEDDY), GESTURER_XY_M, ROOM)
    closed = reachable_cells(me, (MUG, TEDDY, Disc(*ahead, PLACED_RADIUS_M)), GESTURER_XY_M, ROOM)
    assert closed < 0.1 * before  # the spot ahead shuts it in

    spot = free_spot(me, (MUG, TEDDY), GESTURER_XY_M, ROOM)

    assert spot is not None
    xy, _ = spot
    assert math.dist(xy, ahead) > 0.2
    after = reachable_cells(me, (MUG, TEDDY, Disc(*xy, PLACED_RADIUS_M)), GESTURER_XY_M, ROOM)
    assert after >= WAY_OUT_KEPT * before


def test_in_open_floor_the_spot_straight_ahead_is_kept():
    me = PlanarPose(x_m=0.8, y_m=0.8, yaw_rad=0.0)
    spot = free_spot(me, (MUG, TEDDY), GESTURER_XY_M, ROOM)
    assert spot is not None
    (x, y), in_reach = spot
    assert in_reach and abs(y - me.y_m) < 1e-9 and x > me.x_m


def test_off_the_grid_nothing_is_reachable_and_no_exception_is_raised():
    assert reachable_cells(PlanarPose(x_m=5.0, y_m=5.0, yaw_rad=0.0), (), None, ROOM) == 0
