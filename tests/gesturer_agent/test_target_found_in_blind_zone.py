"""Issue 14: a target that may lie under the camera's near limit is looked for from further back
(similar-colour seed 22: the car 0.53 m from the GA's start, never in view; a red cylinder
0.89 m away, the only "car" the circle saw, was pointed at).

A scripted world with a geometric detector (the object's centroid projects into the described
camera's image, 0.3 to 1.8 m from the base): the car stands 0.45 m to the GA's left, a
look-alike of less shape 0.9 m to its right; the detector's class detection is the visible
one with the most shape (HOG) score, as ``locate.shape_choice`` picks it.
"""

from __future__ import annotations

import math

import numpy as np

from agents.gesturer.memory import Detection
from agents.gesturer.policy_types import (
    CaptureAndLocate,
    Drive,
    Located,
    PlanComputed,
    PlannedPose,
    PlanPointingPose,
    Sighting,
)
from agents.gesturer.search import SearchMap, SearchParams, after_look, fresh_coverage, uncovered_near, view_template
from protocol.frames import Pinhole
from protocol.messages import ShowRequest
from protocol.messages.geometry import PlanarPose
from tests.described import gesturer_body
from tests.gesturer_agent.harness import Harness, config

BOUNDS = (-2.0, 2.0, -2.0, 2.0)
CAR = (0.0, 0.45, 0.05)
LOOK_ALIKE = (0.2, -0.88, 0.05)
SHAPE = {CAR: 0.4, LOOK_ALIKE: 0.1}
"""HOG scores: the car's shape scores higher than the look-alike's, wherever both are seen."""


def _visible(xyz: tuple[float, float, float], base: PlanarPose) -> bool:
    body = gesturer_body()
    pinhole = Pinhole.from_description(body.camera)
    c, s = math.cos(base.yaw_rad), math.sin(base.yaw_rad)
    dx, dy = xyz[0] - base.x_m, xyz[1] - base.y_m
    cam = np.linalg.inv(body.cam2base) @ np.array([c * dx + s * dy, -s * dx + c * dy, xyz[2], 1.0])
    if cam[2] <= 0 or math.hypot(dx, dy) > 1.8:
        return False
    u = pinhole.fx_px * cam[0] / cam[2] + pinhole.cx_px
    v = pinhole.fy_px * cam[1] / cam[2] + pinhole.cy_px
    return 0 <= u < pinhole.width_px and 0 <= v < pinhole.height_px


def _harness(car=CAR, look_alike=LOOK_ALIKE, bounds=BOUNDS) -> Harness:
    h = Harness(config(search_map=SearchMap.from_prior_map(bounds, (), 0.15)))
    h.base = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=math.pi)
    shape = {car: SHAPE[CAR], look_alike: SHAPE[LOOK_ALIKE]}

    def execute(intent):
        if isinstance(intent, CaptureAndLocate):
            h.locates.append(intent)
            seen = [xyz for xyz in (car, look_alike) if _visible(xyz, h.base)]
            seen.sort(key=lambda xyz: -shape[xyz])
            found = tuple(Detection("car", xyz, shape[xyz]) for xyz in seen)
            sighting = Sighting(np.array(seen, dtype=np.float64).reshape(-1, 3), 0) if seen else None
            h._later(0.5, Located(intent.request_id, h.base, sighting, found))
            return
        Harness._execute(h, intent)

    def stay(intent: PlanPointingPose) -> PlanComputed:
        tx, ty = (float(v) for v in intent.sighting.target_xyz_m[:2])
        goal = PlanarPose(
            x_m=intent.base.x_m, y_m=intent.base.y_m, yaw_rad=math.atan2(ty - intent.base.y_m, tx - intent.base.x_m)
        )
        return PlanComputed(intent.request_id, PlannedPose(((goal.x_m, goal.y_m),), goal, 0.8, 5.0))

    h._execute = execute  # type: ignore[method-assign]
    h.plan_answer = stay
    return h


def test_the_ring_under_the_near_limit_is_uncovered_after_turning_on_the_spot():
    room = SearchMap.from_prior_map(BOUNDS, (), 0.15)
    params = SearchParams()
    template = view_template(gesturer_body(), params.reach_m)
    near_m = float(template.distance_m.min())
    coverage = fresh_coverage(room)
    for k in range(8):
        coverage = after_look(coverage, room, template, PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=k * math.pi / 4), params)
    assert uncovered_near(coverage, room, (0.0, 0.0), 0.2, near_m, params)
    assert not uncovered_near(coverage, room, (0.0, 0.0), near_m + 0.1, near_m + 0.6, params)


def test_a_look_alike_found_while_the_floor_at_its_feet_is_unseen_is_checked_from_further_back():
    """Facing away from both, the circle finds only the look-alike (the car is under the
    camera's near limit). Before: the GA planned on the look-alike at once. Now it backs away
    from it, looks again, sees both and plans on the car (more shape evidence)."""
    h = _harness()
    h.say(ShowRequest, symbol="car")
    h.advance(200.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    assert h.of_type(Drive), "it must move back to see the floor it stood beside"
    assert len(h.plan_calls) == 1
    target = h.plan_calls[0].sighting.target_xyz_m
    assert np.allclose(target[:2], CAR[:2], atol=1e-6), target


def test_with_less_room_behind_it_backs_away_as_far_as_the_floor_allows():
    """The full back-off (1.28 m) would leave the room (its wall 0.9 m behind the GA); at
    0.76 m it still sees the car, 0.51 m from its start on the look-alike's side (as on
    similar-colour seed 22, where the wall was 1.16 m behind it). Before: no look back, the
    GA planned on the look-alike."""
    car, look_alike = (-0.1, -0.5, 0.05), (-0.5, -0.7, 0.05)
    h = _harness(car, look_alike, (-2.0, 2.0, -2.0, 0.9))
    h.say(ShowRequest, symbol="car")
    h.advance(200.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    back = h.of_type(Drive)[0].waypoints_xy_m[-1]
    assert 0.65 <= math.hypot(*back) < 1.28 and back[1] <= 0.9 - 0.2
    target = h.plan_calls[0].sighting.target_xyz_m
    assert np.allclose(target[:2], car[:2], atol=1e-6), target
