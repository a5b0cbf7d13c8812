"""The GA's one object memory (agents/gesturer/memory.py) and the policy's use of it (issue 14):
a new look refines an entry, only looks at its place that miss it drop it, and what it found
survives a collision, a re-plan and a later request of the same session."""

from __future__ import annotations

import numpy as np

from agents.gesturer.memory import Detection, ObjectMemory, hidden_behind, remember
from agents.gesturer.policy_types import Drive, LogLine, MotionFinished, Sighting, TurnInPlace
from protocol.messages import ConversationEnd, Replan, ShowRequest
from protocol.messages.geometry import PlanarPose
from tests.gesturer_agent.harness import OBJECTS_XYZ_M, Harness
from tests.gesturer_agent.test_policy_dialogue import point

HERE = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)


def _never(x_m: float, y_m: float) -> bool:
    return False


def _always(x_m: float, y_m: float) -> bool:
    return True


def test_a_new_look_refines_an_entry():
    memory, _ = remember(ObjectMemory(), [Detection("car", (1.0, 0.0, 0.05))], HERE, 1, _never)
    first = memory.of("car")
    memory, _ = remember(memory, [Detection("car", (1.1, 0.0, 0.05))], HERE, 2, _always)
    refined = memory.of("car")
    assert len(memory.entries) == 1 and refined.looks == 2 and refined.seen_ns == 2
    assert 1.0 < refined.xyz_m[0] < 1.1
    assert refined.covariance_m2[0][0] < first.covariance_m2[0][0]


def test_far_from_its_entry_a_detection_is_a_second_object():
    memory, _ = remember(ObjectMemory(), [Detection("car", (1.0, 0.0, 0.05))], HERE, 1, _never)
    memory, _ = remember(memory, [Detection("car", (-1.0, 1.0, 0.05))], HERE, 2, _never)
    assert len(memory.entries) == 2


def test_each_detection_refines_the_entry_it_lies_nearest_as_a_whole_look():
    """Similar-colour seed 43: the block's entry at (0.90, 0.575); one look finds the class's
    detection on a cylinder 0.16 m from it (listed first) and the block itself 0.07 m from it.
    The block's detection refines the entry; the cylinder becomes an entry of its own. Matched
    one after another, the cylinder took the block's entry."""
    memory, _ = remember(ObjectMemory(), [Detection("block", (0.90, 0.575, 0.07))], HERE, 1, _never)
    look = [Detection("block", (1.05, 0.51, 0.07), 0.42), Detection("block", (0.83, 0.59, 0.07), 0.18)]
    memory, _ = remember(memory, look, HERE, 2, _always)
    assert len(memory.entries) == 2
    refined = next(e for e in memory.entries if e.looks == 2)
    assert refined.xyz_m[0] < 0.90
    assert next(e for e in memory.entries if e.looks == 1).xyz_m[:2] == (1.05, 0.51)


def test_a_pair_far_inside_the_gate_is_not_given_up_for_two_near_its_edge():
    """Entries at y 0 and 0.21 m, detections at 0.02 and -0.17 m (gate 0.2 m): the detection
    0.02 m from the first entry refines it; the other is a third object. Pairing as many as
    possible instead dragged both entries (to 0.11 and -0.08 m) and lost the third object."""
    two = [Detection("car", (1.0, 0.0, 0.05)), Detection("car", (1.0, 0.21, 0.05))]
    memory, _ = remember(ObjectMemory(), two, HERE, 1, _never)
    memory, _ = remember(
        memory, [Detection("car", (1.0, 0.02, 0.05)), Detection("car", (1.0, -0.17, 0.05))], HERE, 2, _never
    )
    assert sorted(round(e.xyz_m[1], 2) for e in memory.entries) == [-0.17, 0.01, 0.21]


def test_an_entry_only_ever_taken_for_a_look_alike_comes_after_one_taken_for_the_object():
    """The shape stage judges each detection: a place no look took for the object is the
    symbol's likeliest only when no other place was taken for it, whatever its shape evidence."""
    look = [Detection("mug", (1.0, 0.0, 0.05), 0.9, look_alike=True), Detection("mug", (1.0, 0.5, 0.05), 0.1)]
    memory, _ = remember(ObjectMemory(), look, HERE, 1, _never)
    likeliest = memory.of("mug")
    assert likeliest is not None and likeliest.xyz_m[:2] == (1.0, 0.5) and likeliest.credible
    alone, _ = remember(ObjectMemory(), look[:1], HERE, 1, _never)
    doubted = alone.of("mug")
    assert doubted is not None and not doubted.credible
    # a later look that takes it for the object makes it credible
    again, _ = remember(alone, [Detection("mug", (1.0, 0.02, 0.05), 0.5)], HERE, 2, _always)
    assert again.of("mug").credible and again.of("mug").object_looks == 1


def test_an_entry_is_dropped_only_by_looks_at_its_place_that_miss_it():
    memory, _ = remember(ObjectMemory(), [Detection("car", (1.0, 0.0, 0.05))], HERE, 1, _never)
    for t in range(2, 6):
        memory, dropped = remember(memory, [], HERE, t, _never)  # looking elsewhere
        assert memory.of("car") is not None and not dropped
    memory, dropped = remember(memory, [], HERE, 6, _always)
    assert memory.of("car") is not None  # one miss may be the detector's
    memory, dropped = remember(memory, [], HERE, 7, _always)
    assert memory.of("car") is None and dropped[0].symbol == "car"


def test_an_entry_missed_at_its_place_claims_nothing_seen_there_since():
    """Multi-task seed 5: the duck was seen four times at A and the teddy at B; after a shuffle
    one look from the GA's pose sees the duck at B and the teddy beside A (0.18 m), so that A
    is hidden behind it and the teddy's old entry is missed. That entry no longer claims the
    duck seen at B: both places are the duck's hypotheses, for the GA to compare. Before, A
    was the only one, and the GA pointed at it, at the teddy."""
    ga = PlanarPose(x_m=-0.45, y_m=1.35, yaw_rad=-1.61)
    a, b = (0.11, -1.22, 0.06), (-0.48, 0.50, 0.1)
    memory = ObjectMemory()
    for t in range(1, 5):
        memory, _ = remember(memory, [Detection("duck", a, 0.8), Detection("teddy", b, 0.8)], ga, t, _always)
    shuffled = [Detection("duck", (-0.49, 0.51, 0.06), 0.8), Detection("teddy", (0.18, -1.05, 0.1), 0.8)]
    memory, dropped = remember(memory, shuffled, ga, 5, _always)
    assert not dropped and [e.symbol for e in memory.entries if e.misses] == ["teddy"]
    places = {e.xyz_m[:2] for e in memory.hypotheses("duck")}
    assert places == {a[:2], (-0.49, 0.51)}
    # an entry not missed still claims what the detector took for another kind on it
    claimed, _ = remember(memory, [Detection("teddy", (0.18, -1.05, 0.1), 0.8)], ga, 6, _never)
    fired, _ = remember(claimed, [Detection("duck", (0.25, -0.98, 0.06), 0.8)], ga, 7, _never)
    assert (0.25, -0.98) in {e.xyz_m[:2] for e in fired.entries}
    assert (0.25, -0.98) not in {e.xyz_m[:2] for e in fired.hypotheses("duck")}


def test_a_look_whose_view_of_the_place_another_object_blocks_is_no_miss():
    """Similar-colour seed 39: from the look further back the block stood in front of the ball;
    that look and the next counted as misses, and the GA forgot the ball."""
    ball, alike, block = (2.0, 0.1, 0.06), (1.8, -0.9, 0.06), (1.5, 0.05, 0.07)
    memory, _ = remember(ObjectMemory(), [Detection("ball", ball), Detection("ball", alike)], HERE, 1, _never)
    for t in (2, 3, 4):
        memory, dropped = remember(memory, [Detection("block", block), Detection("ball", alike)], HERE, t, _always)
        assert len(memory.hypotheses("ball")) == 2 and not dropped
    aside = (1.5, 0.6, 0.07)  # off the line of sight: the place was shown, and the ball is gone
    memory, _ = remember(memory, [Detection("block", aside), Detection("ball", alike)], HERE, 5, _always)
    memory, dropped = remember(memory, [Detection("block", aside), Detection("ball", alike)], HERE, 6, _always)
    assert [e.xyz_m[:2] for e in memory.hypotheses("ball")] == [alike[:2]] and dropped[0].symbol == "ball"


def test_with_no_rival_a_hidden_place_still_counts_as_missed():
    """Multi-task seeds 37 and 39: after a shuffle the one entry of the symbol lay behind
    another object from the pointing pose; kept, it was re-planned on until the GA gave up.
    Forgotten, the GA searches."""
    memory, _ = remember(ObjectMemory(), [Detection("ball", (2.0, 0.1, 0.06))], HERE, 1, _never)
    for t in (2, 3):
        memory, dropped = remember(memory, [Detection("block", (1.5, 0.05, 0.07))], HERE, t, _always)
    assert memory.of("ball") is None and dropped[0].symbol == "ball"


def test_only_what_stands_in_front_of_a_place_hides_it():
    place = (2.0, 0.0, 0.06)
    assert hidden_behind(place, [Detection("", (1.0, 0.1, 0.05))], HERE)
    assert not hidden_behind(place, [Detection("", (1.0, 0.3, 0.05))], HERE)  # beside the line of sight
    assert not hidden_behind(place, [Detection("", (2.5, 0.0, 0.05))], HERE)  # behind it
    assert not hidden_behind(place, [Detection("", (1.95, 0.02, 0.05))], HERE)  # at the place itself
    assert not hidden_behind(place, [Detection("", (-1.0, 0.0, 0.05))], HERE)  # behind the camera


def test_a_sighting_survives_a_collision_and_a_replan():
    """Blocked on the way to the pointing pose, the GA looks again and does not see the target
    from where it stopped: it plans from memory, without a search; the same in round 2."""
    h = Harness(locate=lambda intent, n: Sighting(OBJECTS_XYZ_M, 0) if n == 1 or intent.purpose == "confirm" else None)
    original_execute = h._execute
    blocked = {"done": False}

    def execute(intent):
        if isinstance(intent, Drive) and not blocked["done"]:
            blocked["done"] = True  # after the bump it faces away from everything
            h._later(2.0, MotionFinished(intent.command_id, "blocked", "collision with an object", (0.5, 0.1)))
            return
        original_execute(intent)

    h._execute = execute
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    assert not h.of_type(TurnInPlace), "it searched although it remembered the target"
    assert [c.purpose for c in h.locates][:2] == ["find", "search"]  # a look where it stopped
    replanned = h.plan_calls[1]
    assert np.allclose(replanned.sighting.target_xyz_m, OBJECTS_XYZ_M[0])
    assert replanned.obstacles and replanned.obstacles[0].x_m == 0.5  # the bump is an obstacle now
    for attempt in (1, 2, 3):
        point(h, 1, attempt, False)
    h.say(Replan, round=2)
    h.advance(30.0)
    assert h.kinds()[-1] == "ReadyToPoint" and h.last("ReadyToPoint").round == 2
    assert np.allclose(h.plan_calls[-1].sighting.target_xyz_m, OBJECTS_XYZ_M[0])


def test_a_later_request_of_the_session_is_served_from_memory():
    seen = {"now": True}
    h = Harness(locate=lambda intent, n: Sighting(OBJECTS_XYZ_M, 0) if seen["now"] else None)
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    h.say(ConversationEnd, symbol="car", outcome="anchored")
    h.advance(1.0)
    seen["now"] = False
    plans_before = len(h.plan_calls)
    h.say(ShowRequest, symbol="car", conversation_id="c2")
    h.advance(30.0)
    replies = [m for _, m in h.sent if m.kind == "ShowReply"]
    assert len(replies) == 2 and replies[1].accepted
    assert len(h.plan_calls) > plans_before  # planned on the remembered place
    # No search turn until that place, not confirmed from the pointing poses, was given up.
    texts = [(i, x.text) for i, (_, x) in enumerate(h.intents) if isinstance(x, LogLine)]
    given_up = min((i for i, t in texts if "forgotten there; searching" in t), default=len(h.intents))
    assert not [x for i, (_, x) in enumerate(h.intents) if isinstance(x, TurnInPlace) and i < given_up]


def test_after_a_bump_it_backs_straight_away_and_plans_round_the_contact():
    h = Harness()
    original_execute = h._execute
    blocked = {"done": False}

    def execute(intent):
        if isinstance(intent, Drive) and not blocked["done"]:
            blocked["done"] = True
            h._later(1.0, MotionFinished(intent.command_id, "blocked", "collision with an object", (0.15, 0.0)))
            return
        original_execute(intent)

    h._execute = execute
    h.say(ShowRequest, symbol="car")
    h.advance(40.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    back = [d for d in h.of_type(Drive) if d.reverse]
    assert len(back) == 1 and back[0].waypoints_xy_m == ((-0.2, 0.0),) and back[0].final_yaw_rad == 0.0
    assert h.plan_calls[-1].obstacles[0].x_m == 0.15


def test_standing_nearer_the_target_than_the_camera_sees_it_backs_away_before_planning():
    """A target remembered 0.35 m ahead (the camera sees no floor within 0.65 m): the planner
    could keep the GA there, where the confirm look cannot see it, so it backs up first."""
    near = np.array([[0.35, 0.0, 0.05], [2.0, -0.6, 0.05]])
    h = Harness(locate=lambda intent, n: Sighting(near, 0))
    h.say(ShowRequest, symbol="car")
    h.advance(40.0)
    back = [d for d in h.of_type(Drive) if d.reverse]
    assert back and back[0].final_yaw_rad == 0.0
    ((x, y),) = back[0].waypoints_xy_m
    assert x < 0.35 - 0.65 and abs(y) < 1e-9
    assert h.plan_calls and h.plan_calls[0].base.x_m == x  # planned from where it backed to


def test_with_no_room_straight_behind_it_retreats_on_another_bearing_round_the_target():
    """A target 0.35 m ahead and the room's wall 0.5 m behind: backing straight away would
    leave the room, so it moves to the nearest bearing round the target that is inside the
    room and clear of the other object, a little beyond what the camera sees, facing the
    target (before, it stayed where the confirm look could not see the target)."""
    from agents.gesturer.search import SearchMap
    from tests.described import gesturer_body
    from tests.gesturer_agent.harness import config

    body = gesturer_body()
    room = SearchMap.from_prior_map((-0.5, 3.0, -2.0, 2.0), (), body.base.footprint_radius_m)
    near = np.array([[0.35, 0.0, 0.05], [2.0, -0.6, 0.05]])
    h = Harness(config(search_map=room), locate=lambda intent, n: Sighting(near, 0))
    h.say(ShowRequest, symbol="car")
    h.advance(40.0)
    moves = [d for d in h.of_type(Drive) if h.plan_calls and d.command_id < h.plan_calls[0].request_id]
    assert moves, "no retreat before planning"
    ((x, y),) = moves[0].waypoints_xy_m
    iy, ix, inside = room.spec.cells_of(np.asarray(x), np.asarray(y))
    assert bool(inside) and not room.blocked[int(iy), int(ix)]
    assert np.hypot(x - 0.35, y) > 0.65 and abs(y) > 0.1
    assert abs(moves[0].final_yaw_rad - np.arctan2(-y, 0.35 - x)) < 1e-9
    assert h.plan_calls[0].base.x_m == x and h.plan_calls[0].base.y_m == y


def test_the_retreat_keeps_clear_of_the_other_robot():
    """Straight away from a target 0.35 m ahead stands the observer (multi-task seed 11: the GA
    backed to 0.40 m of it and every plan from there hit it): it retreats on another bearing,
    clear of the robot by its disc and the GA's footprint."""
    from agents.gesturer.policy import ROBOT_RADIUS_M
    from agents.gesturer.search import SearchMap
    from tests.described import gesturer_body
    from tests.gesturer_agent.harness import config

    body = gesturer_body()
    room = SearchMap.from_prior_map((-3.0, 3.0, -2.0, 2.0), (), body.base.footprint_radius_m)
    near = np.array([[0.35, 0.0, 0.05], [2.0, -0.6, 0.05]])
    h = Harness(config(search_map=room), locate=lambda intent, n: Sighting(near, 0))
    h.robots_xy_m = ((-0.45, 0.0),)
    h.say(ShowRequest, symbol="car")
    h.advance(40.0)
    moves = [d for d in h.of_type(Drive) if h.plan_calls and d.command_id < h.plan_calls[0].request_id]
    assert moves, "no retreat before planning"
    ((x, y),) = moves[0].waypoints_xy_m
    assert np.hypot(x + 0.45, y) >= ROBOT_RADIUS_M + body.base.footprint_radius_m + 0.1
    assert np.hypot(x - 0.35, y) > 0.65
