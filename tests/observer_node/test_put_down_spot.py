"""Where the observer puts down what it carries when no point is given (issue 15, several
tasks in one session): a free spot that leaves it its way out of where it stands."""

from __future__ import annotations

import math

import numpy as np

from agents.observer.activities.put_down import (
    WAY_OUT_KEPT,
    cut_off_cells,
    free_spot,
    reachable_region,
    spot_is_free,
)
from agents.observer.approach import DriveParams
from agents.observer.perception.segmentation import PlanarPose
from agents.planning.grid import Disc

ROOM = DriveParams(workspace_m=(-2.0, 2.0, -2.0, 2.0))
MUG, TEDDY = Disc(0.03, -0.16, 0.07), Disc(-0.15, -0.49, 0.1)
KNOWN = (MUG, TEDDY)
GESTURER_XY_M = (-1.35, -0.25)


def test_a_spot_ahead_that_would_close_the_pocket_it_stands_in_is_passed_over():
    """Multi-task seed 61: 0.4 m from the wall, facing out of the corner it had picked the
    block in, the observer put it back 0.48 m ahead, where it had been, and could reach no
    observation pose after. The spot ahead is free by clearance alone."""
    me = PlanarPose(x_m=-1.3, y_m=-1.6, yaw_rad=1.29)
    ahead = (me.x_m + 0.48 * math.cos(me.yaw_rad), me.y_m + 0.48 * math.sin(me.yaw_rad))
    assert spot_is_free(ahead, KNOWN, GESTURER_XY_M, ROOM)
    before = reachable_region(me, KNOWN, GESTURER_XY_M, ROOM)
    reached = int(np.count_nonzero(before))
    assert (
        cut_off_cells(me, ahead, KNOWN, GESTURER_XY_M, ROOM, before) > 0.8 * reached
    )  # it shuts it in: the rest is what the object covers

    spot = free_spot(me, KNOWN, GESTURER_XY_M, ROOM)

    assert spot is not None
    xy, _ = spot
    assert math.dist(xy, ahead) > 0.2
    assert cut_off_cells(me, xy, KNOWN, GESTURER_XY_M, ROOM, before) <= (1.0 - WAY_OUT_KEPT) * reached


def test_in_open_floor_the_spot_straight_ahead_is_kept_and_cuts_nothing_off():
    me = PlanarPose(x_m=0.8, y_m=0.8, yaw_rad=0.0)
    spot = free_spot(me, KNOWN, GESTURER_XY_M, ROOM)
    assert spot is not None
    (x, y), in_reach = spot
    assert in_reach and abs(y - me.y_m) < 1e-9 and x > me.x_m
    assert cut_off_cells(me, (x, y), KNOWN, GESTURER_XY_M, ROOM, reachable_region(me, KNOWN, GESTURER_XY_M, ROOM)) == 0


def test_off_the_grid_nothing_is_reachable_the_check_is_skipped_and_no_exception_is_raised():
    away = PlanarPose(x_m=5.0, y_m=5.0, yaw_rad=0.0)
    assert not reachable_region(away, (), None, ROOM).any()
    no_room = DriveParams()  # no prior map read yet: no workspace, no grid
    spot = free_spot(PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0), KNOWN, None, no_room)
    assert spot is not None and spot[1]
