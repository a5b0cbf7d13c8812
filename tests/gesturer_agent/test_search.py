"""The gesturer's active search (agents/gesturer/search.py) and how the policy uses it (issue 14):
the circle has no gaps, a target too close is found by backing away, one behind structure by
driving round it, and a symbol not in the room ends with not_found once the room is covered.

The scripted world's detector is a geometric oracle independent of the search's own view
model: the target is seen when its centroid projects into the described camera's image, lies
within 1.8 m of the base and no wall of the map is on the line of sight.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.gesturer.policy_types import (
    CaptureAndLocate,
    Drive,
    PlanComputed,
    PlannedPose,
    PlanPointingPose,
    ShowSearch,
    Sighting,
    TurnInPlace,
)
from agents.gesturer.search import (
    SearchMap,
    SearchParams,
    after_look,
    circle_headings,
    covered_fraction,
    fresh_coverage,
    view_template,
)
from agents.planning.grid import Disc
from protocol.frames import Pinhole
from protocol.messages import ShowRequest
from protocol.messages.geometry import PlanarPose
from tests.gesturer_agent.harness import Harness, config

BOUNDS = (-2.0, 2.0, -2.0, 2.0)


def _body():
    from tests.described import gesturer_body

    return gesturer_body()


@settings(max_examples=200, deadline=None)
@given(hfov_rad=st.floats(0.2, 3.0), start_rad=st.floats(-math.pi, math.pi), overlap=st.floats(0.3, 0.95))
def test_circle_covers_every_bearing_without_gaps(hfov_rad, start_rad, overlap):
    views = np.array((start_rad, *circle_headings(start_rad, hfov_rad, overlap)))
    bearings = np.linspace(-math.pi, math.pi, 721)
    off = np.abs(np.angle(np.exp(1j * (bearings[:, None] - views[None, :]))))
    # every bearing lies inside some view, with room to spare for the next view's overlap
    assert off.min(axis=1).max() <= overlap * hfov_rad / 2 + 1e-9 < hfov_rad / 2
    ordered = np.sort(np.mod(views - start_rad, 2 * math.pi))
    gaps = np.diff(np.append(ordered, 2 * math.pi))
    assert gaps.max() < hfov_rad


def test_view_template_matches_the_described_camera():
    template = view_template(_body(), 2.8)
    bearing = np.arctan2(template.points_xy_m[:, 1], template.points_xy_m[:, 0])
    assert np.abs(bearing).max() <= _body().camera.hfov_rad / 2 + 0.05
    assert 0.5 < template.distance_m.min() < 0.8  # the floor near the feet is not in the image
    assert template.distance_m.max() <= 2.8


def test_a_look_covers_what_it_sees_and_not_behind_a_wall():
    wall = tuple(Disc(0.5, y, 0.1) for y in np.arange(-1.0, 1.01, 0.1))
    room = SearchMap.from_prior_map(BOUNDS, wall, 0.15)
    params = SearchParams()
    template = view_template(_body(), params.reach_m)
    coverage = after_look(fresh_coverage(room), room, template, PlanarPose(x_m=-1.0, y_m=0.0, yaw_rad=0.0), params)
    iy, ix = room.spec.cell_of(-0.2, 0.0)
    assert coverage[iy, ix] < params.covered_miss  # in front, before the wall
    iy, ix = room.spec.cell_of(1.0, 0.0)
    assert coverage[iy, ix] == 1.0  # behind the wall
    assert 0.0 < covered_fraction(coverage, room, params) < 0.3


# -- the policy searching in a scripted world ------------------------------------------------------


def _oracle(target_xy: tuple[float, float], walls: tuple[Disc, ...] = ()):
    body = _body()
    pinhole = Pinhole.from_description(body.camera)

    def locate(intent: CaptureAndLocate, n: int, base: PlanarPose) -> Sighting | None:
        c, s = math.cos(base.yaw_rad), math.sin(base.yaw_rad)
        dx, dy = target_xy[0] - base.x_m, target_xy[1] - base.y_m
        local = np.array([c * dx + s * dy, -s * dx + c * dy, 0.05, 1.0])
        cam = np.linalg.inv(body.cam2base) @ local
        if cam[2] <= 0 or math.hypot(dx, dy) > 1.8:
            return None
        u = pinhole.fx_px * cam[0] / cam[2] + pinhole.cx_px
        v = pinhole.fy_px * cam[1] / cam[2] + pinhole.cy_px
        if not (0 <= u < pinhole.width_px and 0 <= v < pinhole.height_px):
            return None
        for t in np.linspace(0.0, 1.0, 50):
            px, py = base.x_m + t * dx, base.y_m + t * dy
            if any(math.hypot(px - w.x_m, py - w.y_m) <= w.radius_m for w in walls):
                return None
        return Sighting(np.array([[target_xy[0], target_xy[1], 0.05]]), 0)

    return locate


class SearchHarness(Harness):
    """The harness whose detector is the oracle at the GA's current pose, and whose planner
    points from where the GA stands (turning to the target), so the confirm look sees it."""

    def __init__(self, target_xy, start: PlanarPose, walls: tuple[Disc, ...] = (), **changes) -> None:
        room = SearchMap.from_prior_map(BOUNDS, walls, 0.15)
        oracle = _oracle(target_xy, walls) if target_xy is not None else (lambda intent, n, base: None)
        super().__init__(config(search_map=room, **changes), locate=lambda intent, n: oracle(intent, n, self.base))
        self.base = start

        def stay(intent: PlanPointingPose) -> PlanComputed:
            tx, ty = (float(v) for v in intent.sighting.target_xyz_m[:2])
            goal = PlanarPose(
                x_m=intent.base.x_m, y_m=intent.base.y_m, yaw_rad=math.atan2(ty - intent.base.y_m, tx - intent.base.x_m)
            )
            return PlanComputed(intent.request_id, PlannedPose(((goal.x_m, goal.y_m),), goal, 0.8, 5.0))

        self.plan_answer = stay


def test_a_target_too_close_to_see_is_found_by_backing_away():
    h = SearchHarness((0.35, 0.0), PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0))
    h.say(ShowRequest, symbol="car")
    h.advance(400.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    assert h.locates[0].purpose == "find"  # it did not see it at first: 0.35 m is under the camera's view
    drives = h.of_type(Drive)
    assert drives, "it must move away to see the floor at its feet"
    plan = h.plan_calls[-1]
    assert math.dist((plan.base.x_m, plan.base.y_m), (0.35, 0.0)) > 0.6
    assert h.of_type(ShowSearch)


def test_a_target_behind_a_wall_is_found_by_driving_round_it():
    wall = tuple(Disc(0.3, y, 0.1) for y in np.arange(-1.2, 1.21, 0.1))
    h = SearchHarness((1.0, 0.0), PlanarPose(x_m=-1.0, y_m=0.0, yaw_rad=0.0), wall)
    h.say(ShowRequest, symbol="car")
    h.advance(600.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    assert len(h.of_type(TurnInPlace)) >= 6  # the circle first
    plan = h.plan_calls[-1]
    assert plan.base.x_m > 0.3 or abs(plan.base.y_m) > 1.2  # it saw the target from past the wall's end
    for drive in h.of_type(Drive):
        for x, y in drive.waypoints_xy_m:
            assert all(math.hypot(x - w.x_m, y - w.y_m) > w.radius_m + 0.15 for w in wall)


def test_a_symbol_not_in_the_room_ends_not_found_once_the_room_is_covered():
    h = SearchHarness(None, PlanarPose(x_m=-1.5, y_m=-1.5, yaw_rad=0.5))
    h.say(ShowRequest, symbol="car")
    h.advance(850.0)
    assert h.kinds() == ["ShowReply", "ConversationEnd"], h.kinds()
    assert h.sent[0][1].accepted
    end = h.sent[-1][1]
    assert end.outcome == "failed" and end.reason.startswith("not_found"), end.reason
    assert "covered" in end.reason and "places" in end.reason
    assert len(h.of_type(Drive)) >= 2  # it drove to look, not only turned
    assert h.of_type(ShowSearch)[-1].miss.max() <= 1.0


def test_a_ga_inside_a_bumps_grown_disc_can_still_drive_away_to_look():
    """Clutter seed 94: the GA drove into the car in its blind zone, backed 0.2 m and still
    stood inside the contact's disc grown by the clearance. Nothing was reachable, so every
    next view was a turn on the spot, 20 of them, and the car 0.3 m away was never seen. The
    way out of the disc stays open (planning.grid.free_start), and no farther into it. The
    pose and the contact are the session's."""
    from agents.gesturer.search import drivable, next_view
    from agents.planning.lattice import MotionParams, motion_field

    room = SearchMap.from_prior_map(BOUNDS, (), 0.15)
    params = SearchParams()
    template = view_template(_body(), params.reach_m)
    base = PlanarPose(x_m=0.6859, y_m=0.4931, yaw_rad=-2.357)
    bump = Disc(0.4914, 0.3023, 0.1)  # 0.27 m away: inside its disc grown by 0.2 m
    motion = MotionParams(0.4, 0.5)
    coverage = fresh_coverage(room)
    for yaw in (base.yaw_rad, *circle_headings(base.yaw_rad, _body().camera.hfov_rad, params.circle_overlap)):
        coverage = after_look(coverage, room, template, PlanarPose(x_m=base.x_m, y_m=base.y_m, yaw_rad=yaw), params)
    grid = drivable(room, (bump,), base)
    assert motion_field(grid, (base.x_m, base.y_m, base.yaw_rad), motion).reachable().sum() > 100
    iy, ix = room.spec.cell_of(bump.x_m + 0.1, bump.y_m + 0.1)
    assert grid.occupied[iy, ix]  # nearer the bump: still closed
    for _ in range(12):  # the search's loop: look where the move says, until it drives
        move = next_view(coverage, room, template, base, params, motion, (bump,))
        assert move is not None, "the room cannot be covered from where the GA stands"
        if move.waypoints_xy_m:
            break
        base = PlanarPose(x_m=base.x_m, y_m=base.y_m, yaw_rad=move.yaw_rad)
        coverage = after_look(coverage, room, template, base, params)
    assert move.waypoints_xy_m, "it only turned on the spot"
    assert all(math.dist(p, (bump.x_m, bump.y_m)) >= 0.26 for p in move.waypoints_xy_m)
