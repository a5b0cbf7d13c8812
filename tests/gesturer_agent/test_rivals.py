"""Look-alikes compared side by side, near (issue 14, the similar-colour family): before it
plans, the GA looks once from a pose whose view holds every rival place of the symbol within
the sure range (agents/gesturer/rivals.py); a search that found rivals turns through the
rest of its circle first; at the pointing pose a re-detection on a known rival is weighed by
the shape evidence of every look, not by that one look."""

from __future__ import annotations

import math

import numpy as np

from agents.gesturer.memory import Detection
from agents.gesturer.policy_types import CaptureAndLocate, Drive, Located, LogLine, Sighting, TurnInPlace
from agents.gesturer.rivals import RivalViewParams, _hidden, rival_view, shows_all
from agents.gesturer.search import SearchMap, circle_headings, view_template
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams
from protocol.messages import ShowRequest
from protocol.messages.geometry import PlanarPose
from tests.described import gesturer_body
from tests.gesturer_agent.harness import Harness, config

BODY = gesturer_body()
HFOV_RAD = BODY.camera.hfov_rad
NEAR_M = float(view_template(BODY, 2.8).distance_m.min())
ROOM = SearchMap.from_prior_map((-2.5, 3.5, -2.0, 2.0), (), BODY.base.footprint_radius_m)
MOTION = MotionParams(0.4, 0.5)
PARAMS = RivalViewParams()
PREFERRED_M = 1.2  # RivalViewParams.preferred_range_m
START = PlanarPose(x_m=-1.8, y_m=0.0, yaw_rad=0.0)


def _arrival(move, base: PlanarPose) -> tuple[tuple[float, float], float]:
    xy = move.waypoints_xy_m[-1] if move.waypoints_xy_m else (base.x_m, base.y_m)
    return xy, move.yaw_rad


def test_the_comparing_view_shows_both_places_within_the_sure_range():
    rivals = [(2.0, 0.6), (2.0, 0.84)]
    assert not shows_all((START.x_m, START.y_m), START.yaw_rad, rivals, HFOV_RAD, NEAR_M, PARAMS)  # 3.8 m away
    move = rival_view(rivals, ROOM, START, HFOV_RAD, NEAR_M, MOTION)
    assert move is not None
    xy, yaw_rad = _arrival(move, START)
    assert shows_all(xy, yaw_rad, rivals, HFOV_RAD, NEAR_M, PARAMS)
    # the soonest reached: on the near side, not round the back of the places
    assert xy[0] < 2.0


def test_any_view_it_returns_shows_every_place_unhidden():
    """Invariant over 12 seeded layouts: rivals up to 1.1 m apart, objects strewn about; a view,
    when returned, shows every rival near, in the field of view, with no object in a line of
    sight. Most layouts have one (the invariant is not checked on nothing)."""
    found = 0
    for seed in range(12):
        rng = np.random.default_rng(seed)
        centre = rng.uniform([-1.0, -1.0], [2.5, 1.2])
        rivals = [tuple(centre + rng.uniform(-0.55, 0.55, 2)) for _ in range(int(rng.integers(2, 4)))]
        objects = [Disc(float(x), float(y), 0.1) for x, y in rng.uniform([-2.0, -1.6], [3.0, 1.6], (4, 2))]
        base = PlanarPose(x_m=-2.0, y_m=float(rng.uniform(-1.5, 1.5)), yaw_rad=float(rng.uniform(-math.pi, math.pi)))
        discs = objects + [Disc(x, y, 0.1) for x, y in rivals]
        move = rival_view(rivals, ROOM, base, HFOV_RAD, NEAR_M, MOTION, discs)
        if move is None:
            continue
        found += 1
        (x_m, y_m), yaw_rad = _arrival(move, base)
        assert shows_all((x_m, y_m), yaw_rad, rivals, HFOV_RAD, NEAR_M, PARAMS), seed
        for rival in rivals:
            hidden = _hidden(
                np.array([x_m]), np.array([y_m]), rival, objects, np.asarray(rivals), PARAMS.sight_half_width_m
            )
            assert not bool(hidden[0]), seed
    assert found >= 6, f"only {found} of 12 layouts gave a view"


def test_places_too_far_apart_for_one_view_give_none():
    """3 m apart: no view within 1.6 m of both holds them in 61 deg."""
    assert rival_view([(0.0, -1.5), (0.0, 1.5)], ROOM, START, HFOV_RAD, NEAR_M, MOTION) is None


def test_an_object_in_the_line_of_sight_moves_the_view_round_it():
    """An object right in front of the places, on the side the GA comes from: the view it
    picks looks past it."""
    rivals = [(1.0, -0.15), (1.0, 0.15)]
    blocker = Disc(0.3, 0.0, 0.12)
    plain = rival_view(rivals, ROOM, START, HFOV_RAD, NEAR_M, MOTION)
    assert plain is not None
    xy, _ = _arrival(plain, START)
    assert (
        _hidden(np.array([xy[0]]), np.array([xy[1]]), rivals[0], [blocker], np.asarray(rivals), 0.12)[0]
        or (_hidden(np.array([xy[0]]), np.array([xy[1]]), rivals[1], [blocker], np.asarray(rivals), 0.12)[0])
    ), "the plain view must be one the blocker hides, or the test shows nothing"
    around = rival_view(rivals, ROOM, START, HFOV_RAD, NEAR_M, MOTION, [blocker])
    assert around is not None
    xy, _ = _arrival(around, START)
    for rival in rivals:
        assert not _hidden(np.array([xy[0]]), np.array([xy[1]]), rival, [blocker], np.asarray(rivals), 0.12)[0]


# -- in the policy -------------------------------------------------------------------------------

TARGET = (2.0, 0.6, 0.05)
LOOK_ALIKE = (2.0, 0.84, 0.05)


def _scripted(looks, policy_config=None) -> Harness:
    """A harness whose n-th look finds ``looks(n, base)`` (1-based); the sighting's target is
    the first 'car' of the list (the class's detection)."""
    h = Harness(policy_config or config(search_map=ROOM))

    def execute(intent):
        if isinstance(intent, CaptureAndLocate):
            h.locates.append(intent)
            found = looks(len(h.locates), h.base)
            xyz = np.array([d.xyz_m for d in found], dtype=np.float64).reshape(-1, 3)
            cars = [i for i, d in enumerate(found) if d.symbol == "car"]
            h._later(0.5, Located(intent.request_id, h.base, Sighting(xyz, cars[0]) if cars else None, found))
            return
        Harness._execute(h, intent)

    h._execute = execute  # type: ignore[method-assign]
    return h


def _near(base: PlanarPose) -> bool:
    places = [TARGET[:2], LOOK_ALIKE[:2]]
    return shows_all((base.x_m, base.y_m), base.yaw_rad, places, HFOV_RAD, NEAR_M, PARAMS)


def test_two_places_seen_from_afar_are_compared_near_and_the_near_look_decides():
    """From 2.1 m the car's place scores a little above the look-alike's; from the comparing
    view the look-alike's place is the class's shape by far: the plan is on it. Without the
    comparing look the GA planned on the far look's choice."""
    far = (Detection("car", TARGET, 0.55), Detection("car", LOOK_ALIKE, 0.5))
    near = (Detection("car", LOOK_ALIKE, 0.9), Detection("car", TARGET, 0.3))
    bases: list[PlanarPose] = []

    def looks(n: int, base: PlanarPose):
        bases.append(base)
        return near if _near(base) else far

    h = _scripted(looks)
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert h.plan_calls, "no plan"
    assert np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], LOOK_ALIKE[:2], atol=0.02)
    assert any(_near(b) for b in bases[:-1]), "no look from a comparing view before the plan"
    moves = [i for _, i in h.intents if isinstance(i, (Drive, TurnInPlace))]
    assert moves, "it never moved to compare"


def test_one_place_of_the_symbol_is_planned_on_at_once():
    h = _scripted(lambda n, base: (Detection("car", TARGET, 0.55), Detection("cup", (2.0, -0.6, 0.05), 0.4)))
    h.say(ShowRequest, symbol="car")
    h.advance(3.0)
    assert len(h.locates) == 1 and len(h.plan_calls) == 1


def _in_view(objects: tuple[Detection, ...], base: PlanarPose) -> tuple[Detection, ...]:
    """What a look from ``base`` finds of ``objects``: those within the field of view and
    2.8 m, the best score first (the class's detection)."""
    seen = [
        d
        for d in objects
        if math.hypot(d.xyz_m[0] - base.x_m, d.xyz_m[1] - base.y_m) <= 2.8
        and abs(math.remainder(math.atan2(d.xyz_m[1] - base.y_m, d.xyz_m[0] - base.x_m) - base.yaw_rad, math.tau))
        <= 0.5 * HFOV_RAD
    ]
    return tuple(sorted(seen, key=lambda d: -(d.shape or 0.0)))


def test_a_search_that_meets_two_places_turns_through_the_rest_of_its_circle_first():
    """The circle meets two places of the kind first (two look-alikes, as on similar-colour
    seed 47); the true one lies in a later view. It turns on through the whole circle before
    it plans (before: it stopped at the first view of the pair), then plans on the true one."""
    true_place = (0.2, 1.0, 0.05)
    objects = (
        Detection("car", (1.0, 0.2, 0.05), 0.2),
        Detection("car", (1.0, 0.45, 0.05), 0.1),
        Detection("car", true_place, 0.6),
    )
    h = _scripted(lambda n, base: _in_view(objects, base))
    h.base = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=math.pi)
    h.say(ShowRequest, symbol="car")
    h.advance(80.0)
    circle = circle_headings(math.pi, HFOV_RAD, h.policy.config.search.circle_overlap)
    turns = [i for _, i in h.intents if isinstance(i, TurnInPlace)]
    assert len(turns) >= len(circle), f"it stopped the circle after {len(turns)} of {len(circle)} turns"
    assert h.plan_calls
    assert np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], true_place[:2], atol=0.05)


def test_a_re_detection_on_a_known_rival_with_the_planned_place_unseen_is_not_chased():
    """Planned on the car (clearly the better shape where both were seen). From the pointing
    pose only the look-alike is detected: the planned place lies too near to see. The
    look-alike is a place seen before with less evidence, so the GA points at the car without
    re-planning (before: 'target moved', re-plans between the two, then it gave up, as on
    similar-colour seed 35)."""
    first = (Detection("car", TARGET, 0.7), Detection("car", LOOK_ALIKE, 0.3))
    confirm = (Detection("car", LOOK_ALIKE, 0.5),)
    h = _scripted(lambda n, base: first if n == 1 else confirm, config())  # no map: no comparing look
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert len(h.plan_calls) == 1
    assert h.kinds() == ["ShowReply", "ReadyToPoint"]
    assert np.allclose(h.state.conversation.sighting.target_xyz_m[:2], TARGET[:2], atol=0.02)  # type: ignore[union-attr]


def test_a_new_round_does_not_plan_on_a_known_rival_because_the_target_is_too_near_to_see():
    """Similar-colour seed 30: the car clearly ahead by shape where both were seen; after a
    Replan the GA's look from where it stands (0.36 m from the car, too near to see it) finds
    only the look-alike. It plans round 2 on the car, not on the look-alike (before: on it,
    and the round pointed at it)."""
    from protocol.messages import ObservationResult, PleasePoint, Replan

    both = (Detection("car", TARGET, 0.7), Detection("car", LOOK_ALIKE, 0.3))
    h = _scripted(lambda n, base: both if n <= 2 else (Detection("car", LOOK_ALIKE, 0.5),), config())
    h.say(ShowRequest, symbol="car")
    h.advance(20.0)
    assert h.kinds()[-1] == "ReadyToPoint"
    for attempt in (1, 2, 3):
        h.say(PleasePoint, round=1, attempt=attempt)
        h.advance(15.0)
        h.say(ObservationResult, round=1, attempt=attempt, success=False, failure_reason="ambiguous")
        h.advance(1.0)
    h.say(Replan, round=2)
    h.advance(20.0)
    assert h.plan_calls[-1].round == 2
    assert np.allclose(h.plan_calls[-1].sighting.target_xyz_m[:2], TARGET[:2], atol=0.02)


def test_a_target_not_confirmed_at_the_pointing_pose_is_re_planned_away_from_that_pose():
    """Multi-task seed 9: from the pointing pose the block hid the mug; each re-plan chose the
    same pose, the look there again showed nothing of the mug, and the GA gave up. A pose from
    which the confirm look missed the target is avoided by the re-plan."""
    h = _scripted(lambda n, base: (Detection("car", TARGET, 0.7),) if n == 1 else (), config())
    h.say(ShowRequest, symbol="car")
    h.advance(12.0)
    assert len(h.plan_calls) >= 2
    confirmed_from = h.plan_calls[1].base
    assert confirmed_from in h.plan_calls[1].avoid


def _within(base: PlanarPose, places, range_m: float) -> bool:
    return all(math.hypot(x - base.x_m, y - base.y_m) <= range_m + 1e-9 for x, y in places)


def test_a_comparing_look_that_cannot_tell_two_places_apart_is_repeated_nearer():
    """Similar-colour seed 48: three places compared from 1.1-1.5 m scored within 0.04 of each
    other, and the GA planned on the look's best, a look-alike. When the comparing look's two
    best lie within the switch margin, the GA looks once more at the two likeliest from within
    the preferred range, and that look decides."""
    assert PARAMS.preferred_range_m == PREFERRED_M
    target, rival, third = (2.0, 0.0, 0.05), (2.0, 0.3, 0.05), (2.9, 0.15, 0.05)
    pair = [target[:2], rival[:2]]
    assert (
        rival_view(
            [p[:2] for p in (target, rival, third)],
            ROOM,
            START,
            HFOV_RAD,
            NEAR_M,
            MOTION,
            params=RivalViewParams(max_range_m=PREFERRED_M),
        )
        is None
    ), "all three fit one near view"
    bases: list[PlanarPose] = []

    def looks(n: int, base: PlanarPose):
        bases.append(base)
        if n == 1:
            return (Detection("car", target, 0.55), Detection("car", rival, 0.5), Detection("car", third, 0.45))
        if n > 2 and _within(base, pair, PREFERRED_M):
            return (Detection("car", target, 0.9), Detection("car", rival, 0.1))
        return (Detection("car", rival, 0.32), Detection("car", target, 0.30), Detection("car", third, 0.0))

    h = _scripted(looks)
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    assert h.plan_calls, "no plan"
    assert any(_within(b, pair, PREFERRED_M) for b in bases[2:]), "no nearer look at the two"
    assert np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], target[:2], atol=0.02)


def test_a_target_found_at_a_new_place_after_its_replans_are_used_up_is_planned_on():
    """Multi-task seed 71: after a shuffle the GA planned on where a task before had seen the
    ball; the looks from two pointing poses showed nothing, and when the third look found the
    ball 1.27 m away the GA gave up (its two re-plans used up). A new place of the target has
    its own re-plans: it plans there and points."""
    old, moved = TARGET, (0.9, -0.6, 0.05)

    def looks(n: int, base: PlanarPose):
        if n == 1:
            return (Detection("car", old, 0.7),)
        if n in (2, 3):
            return ()
        return (Detection("car", moved, 0.7),)

    h = _scripted(looks, config())  # no map: no comparing look
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    assert np.allclose(h.plan_calls[-1].sighting.target_xyz_m[:2], moved[:2], atol=0.02)


def test_a_target_at_a_new_place_at_every_look_ends_the_round_after_three_places():
    """The re-plans stay bounded: each look finds the car somewhere new; after its re-plans on
    three places (MAX_BUDGETED_PLACES) the GA gives up, as before it did after the first."""
    from agents.gesturer.policy import MAX_BUDGETED_PLACES

    def looks(n: int, base: PlanarPose):
        return (Detection("car", (0.5 + 0.5 * n, -1.0 + 0.25 * (n % 2), 0.05), 0.7),)

    h = _scripted(looks, config())
    h.say(ShowRequest, symbol="car")
    h.advance(300.0)
    assert h.kinds() == ["ShowReply", "ConversationEnd"], h.kinds()
    replans = h.policy.config.max_replans_per_round
    assert len(h.plan_calls) <= 1 + MAX_BUDGETED_PLACES * (replans + 1)


def test_a_confirm_that_finds_the_symbol_elsewhere_compares_the_two_near_before_it_re_plans():
    """Similar-colour seed 93: the first look's only 'mug' was a sphere, the confirm look's a
    cylinder 0.59 m away, with the planned place not re-detected; the GA took the target to
    have moved, re-planned on the cylinder and pointed at it, never looking at the mug between
    the two. Objects stand still within a conversation: the two places are look-alikes, so it
    compares them near, and the comparing look's detection (the true car between them) is
    planned on."""
    first_place, second_place, true_place = (2.2, -0.3, 0.05), (2.2, 0.3, 0.05), (2.2, 0.0, 0.05)
    pair = [first_place[:2], second_place[:2]]

    def looks(n: int, base: PlanarPose):
        if n == 1:
            return (Detection("car", first_place, 0.3),)
        if n > 2 and shows_all((base.x_m, base.y_m), base.yaw_rad, pair, HFOV_RAD, NEAR_M, PARAMS):
            return (Detection("car", true_place, 0.8), Detection("car", second_place, 0.2))
        return (Detection("car", second_place, 0.35),)

    h = _scripted(looks)
    h.base = START
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    assert len(h.plan_calls) >= 2, "no plan after the confirm"
    assert np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], first_place[:2], atol=0.02)
    assert np.allclose(h.plan_calls[1].sighting.target_xyz_m[:2], true_place[:2], atol=0.05)
    assert h.kinds()[-1] == "ReadyToPoint"


def test_a_confirm_that_finds_the_symbol_away_from_a_place_of_an_earlier_request_re_plans_there():
    """The planned place was seen by an earlier request (the experimenter may have moved the
    object since): a confirm look finding the symbol only at a new place is the target having
    moved, and the GA re-plans there without a comparing look."""
    from protocol.messages import ConversationEnd

    old_place, new_place = (2.2, -0.3, 0.05), (2.2, 0.3, 0.05)
    conversation = {"n": 1}

    def looks(n: int, base: PlanarPose):
        if conversation["n"] == 1:
            return (Detection("car", old_place, 0.5),)
        return () if n == 3 else (Detection("car", new_place, 0.5),)

    h = _scripted(looks)
    h.base = START
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert h.kinds()[-1] == "ReadyToPoint"
    h.say(ConversationEnd, symbol="car", outcome="anchored")
    h.advance(1.0)
    conversation["n"] = 2
    start = len(h.intents)
    plans_before = len(h.plan_calls)
    h.say(ShowRequest, symbol="car", conversation_id="c2")
    h.advance(30.0)
    texts = [x.text for _, x in h.intents[start:] if isinstance(x, LogLine)]
    assert not [t for t in texts if "comparing them" in t], texts
    assert len(h.plan_calls) == plans_before + 2
    assert np.allclose(h.plan_calls[-1].sighting.target_xyz_m[:2], new_place[:2], atol=0.02)


def test_a_place_only_taken_for_a_look_alike_is_no_find_and_the_circle_goes_on():
    """Similar-colour seed 77: the first place of the kind the circle met was a look-alike,
    which the shape stage took for one, and the GA planned on it at once; the block lay in
    the next view. Now the circle goes on, and the plan is on the place taken for the object."""
    look_alike = (1.0, 0.3, 0.05)
    true_place = (0.3, 1.0, 0.05)
    objects = (Detection("car", look_alike, -1.6, look_alike=True), Detection("car", true_place, 0.4))
    h = _scripted(lambda n, base: _in_view(objects, base))
    h.base = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=-0.6)
    h.say(ShowRequest, symbol="car")
    h.advance(80.0)
    logs = [i.text for _, i in h.intents if isinstance(i, LogLine)]
    assert any("looks like a look-alike" in line for line in logs)
    assert h.plan_calls
    assert np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], true_place[:2], atol=0.05)


def test_a_search_that_ends_with_only_look_alikes_points_at_the_likeliest_not_not_found():
    """The shape stage may be wrong: with nothing but places it took for look-alikes when the
    search ends (here: no prior map, so the circle is all of it), the GA plans on the likeliest
    of them rather than ending the conversation not_found."""
    look_alike = (1.0, 0.3, 0.05)
    objects = (Detection("car", look_alike, -1.6, look_alike=True),)
    h = _scripted(lambda n, base: _in_view(objects, base), config())
    h.base = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    h.say(ShowRequest, symbol="car")
    h.advance(120.0)
    turns = [i for _, i in h.intents if isinstance(i, TurnInPlace)]
    assert len(turns) >= 5, "it did not search on past the look-alike"
    ends = [m for _, m in h.sent if m.kind == "ConversationEnd"]
    assert not any("not_found" in m.reason for m in ends)  # (the scripted plan's pose shows nothing)
    assert h.plan_calls
    assert np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], look_alike[:2], atol=0.05)


def test_with_a_map_the_search_past_a_look_alike_covers_the_room_then_plans_on_it():
    """With the prior map the search goes on past the circle: its coverage grows with each
    look that showed only the look-alike (before, a look that saw the symbol added nothing,
    and the search would have driven back to the same views), and when the reachable room is
    covered the GA plans on the look-alike rather than ending not_found."""
    look_alike = (1.0, 0.3, 0.05)
    objects = (Detection("car", look_alike, -1.6, look_alike=True),)
    h = _scripted(lambda n, base: _in_view(objects, base))
    h.say(ShowRequest, symbol="car")
    h.advance(600.0)
    logs = [i.text for _, i in h.intents if isinstance(i, LogLine)]
    assert any("only look-alikes seen: planning on the likeliest" in line for line in logs), logs[-5:]
    assert any("reachable room is covered" in line for line in logs)
    assert h.plan_calls
    assert np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], look_alike[:2], atol=0.05)
