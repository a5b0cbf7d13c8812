"""Look-alikes (issue 14, the similar-colour family): objects coloured like the target clear
its class's detector too. The GA picks each class's detection by shape (HOG score) among the
proposals above threshold, keeps each look-alike apart in its memory by place with its shape
evidence, plans on the likeliest, and at the pointing pose does not chase a re-detection
that jumped to a look-alike it had seen before."""

from __future__ import annotations

import numpy as np

from agents.gesturer.locate import shape_choice
from agents.gesturer.memory import Detection, ObjectMemory, remember
from agents.gesturer.perception.detector import Detection as Proposal
from agents.gesturer.policy_types import CaptureAndLocate, Located, Sighting
from protocol.messages import ShowRequest
from protocol.messages.geometry import PlanarPose
from tests.gesturer_agent.harness import Harness

HERE = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
TARGET = (2.0, 0.6, 0.05)
LOOK_ALIKE = (2.0, 0.84, 0.05)  # 0.24 m from the target: the family's nearest spacing is 0.22 m
OTHER = (2.0, -0.6, 0.05)


def _never(x_m: float, y_m: float) -> bool:
    return False


def _proposal(score: float, dpm: float, above: bool = True) -> Proposal:
    return Proposal("mug", score, (0.0, 0.0, 10.0, 10.0), 0, 0, above, dpm_score=dpm)


def test_the_class_detection_is_the_proposal_above_threshold_with_the_best_shape():
    """The colour stage ranks a look-alike first (score 5 against 3); the HOG score ranks the
    mug's shape first (0.7 against 0.5); a proposal under the threshold never counts."""
    look_alike, mug, weak = _proposal(5.0, 0.5), _proposal(3.0, 0.7), _proposal(-1.0, 0.9, above=False)
    assert shape_choice([look_alike, mug, weak]) is mug


def test_a_look_alike_beside_the_target_is_its_own_entry():
    """0.24 m apart: two objects, not one entry averaged between them (the gate was 0.4 m)."""
    memory, _ = remember(ObjectMemory(), [Detection("mug", TARGET, 0.7)], HERE, 1, _never)
    memory, _ = remember(memory, [Detection("mug", LOOK_ALIKE, 0.5)], HERE, 2, _never)
    places = sorted(h.xyz_m for h in memory.hypotheses("mug"))
    assert np.allclose(places, sorted([TARGET, LOOK_ALIKE]))


def test_the_likeliest_hypothesis_is_the_one_with_the_most_shape_evidence_not_the_most_looks():
    """The look-alike was the class's detection in more looks, but in every look that found
    both the target's HOG score was the higher: the target is the likeliest."""
    memory = ObjectMemory()
    for t in range(1, 4):  # the look-alike alone: no comparison, no evidence
        memory, _ = remember(memory, [Detection("mug", LOOK_ALIKE, 0.6)], HERE, t, _never)
    for t in range(4, 6):
        memory, _ = remember(
            memory, [Detection("mug", LOOK_ALIKE, 0.5), Detection("mug", TARGET, 0.7)], HERE, t, _never
        )
    best = memory.of("mug")
    assert best is not None and np.allclose(best.xyz_m, TARGET, atol=1e-9)
    assert best.looks < max(e.looks for e in memory.entries)
    assert best.shape_evidence > 0.0


def test_an_entry_at_the_place_of_an_object_of_another_kind_is_that_object():
    memory = ObjectMemory()
    for t in range(1, 3):
        memory, _ = remember(memory, [Detection("block", OTHER, 0.2)], HERE, t, _never)
    memory, _ = remember(memory, [Detection("mug", OTHER, 0.9), Detection("mug", TARGET, 0.1)], HERE, 3, _never)
    assert [np.allclose(h.xyz_m, TARGET) for h in memory.hypotheses("mug")] == [True]


def _harness(looks: list[tuple[Detection, ...]]) -> Harness:
    """A harness whose n-th look (1-based; the last one repeats) finds ``looks[n - 1]``: the
    sighting's target is the first detection of 'car' that is not a look-alike (the first)."""
    h = Harness()

    def execute(intent):
        if isinstance(intent, CaptureAndLocate):
            h.locates.append(intent)
            found = looks[min(len(h.locates), len(looks)) - 1]
            xyz = np.array([d.xyz_m for d in found], dtype=np.float64).reshape(-1, 3)
            cars = [i for i, d in enumerate(found) if d.symbol == "car"]
            sighting = Sighting(xyz, cars[0]) if cars else None
            h._later(0.5, Located(intent.request_id, h.base, sighting, found))
            return
        Harness._execute(h, intent)

    h._execute = execute  # type: ignore[method-assign]
    return h


def _second_request_target(looks: list[tuple[Detection, ...]]) -> np.ndarray:
    """Serve a request for the car (pointed at, anchored), then a second one of the session:
    the target (world, m) its first plan is made on."""
    from protocol.messages import ConversationEnd

    h = _harness(looks)
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    h.say(ConversationEnd, symbol="car", outcome="anchored", reason="")
    h.say(ShowRequest, symbol="car", conversation_id="c2")
    h.advance(1.0)
    assert len(h.plan_calls) == 2
    return np.asarray(h.plan_calls[1].sighting.target_xyz_m)


def test_a_re_detection_jumping_to_a_known_look_alike_is_not_chased():
    """First look: the car alone (the look-alike under the threshold). At the pointing pose
    the class's detection is the look-alike (0.72 against the car's 0.70 there), the car
    found too: the look-alike has not clearly more shape evidence, so the GA points at the
    car without re-planning (before: a re-plan towards the look-alike, then back, until it
    gave up after 2 re-plans, as on similar-colour seed 0)."""
    first = (Detection("car", TARGET, 0.7), Detection("mug", OTHER, 0.3))
    confirm = (Detection("car", LOOK_ALIKE, 0.72), Detection("car", TARGET, 0.70), Detection("mug", OTHER, 0.3))
    h = _harness([first, confirm])
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert len(h.plan_calls) == 1
    assert h.kinds() == ["ShowReply", "ReadyToPoint"]
    assert np.allclose(h.state.conversation.sighting.target_xyz_m[:2], TARGET[:2], atol=0.02)  # type: ignore[union-attr]


def test_a_look_alike_with_clearly_more_shape_evidence_is_re_planned_to():
    """First look: two places, the planned one ahead by shape only a little. At the pointing
    pose the other one's HOG score is far higher: it becomes the likeliest by more than the
    margin, and the GA re-plans towards it once, then points there."""
    first = (Detection("car", TARGET, 0.55), Detection("car", LOOK_ALIKE, 0.5))
    confirm = (Detection("car", LOOK_ALIKE, 0.9), Detection("car", TARGET, 0.4))
    h = _harness([first, confirm])
    h.say(ShowRequest, symbol="car")
    h.advance(40.0)
    assert len(h.plan_calls) == 2
    assert np.allclose(h.plan_calls[1].sighting.target_xyz_m[:2], LOOK_ALIKE[:2], atol=0.02)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"]


def test_a_near_look_weighs_more_than_a_far_one():
    """From 2 m the look-alike's HOG score led by 0.24; from 1 m (the pointing pose) the
    target's by 0.2: the near look resolves the shape in more pixels and decides."""
    far = PlanarPose(x_m=0.0, y_m=0.7, yaw_rad=0.0)
    near = PlanarPose(x_m=1.0, y_m=0.7, yaw_rad=0.0)
    memory, _ = remember(
        ObjectMemory(), [Detection("mug", LOOK_ALIKE, 0.62), Detection("mug", TARGET, 0.38)], far, 1, _never
    )
    memory, _ = remember(memory, [Detection("mug", TARGET, 0.6), Detection("mug", LOOK_ALIKE, 0.4)], near, 2, _never)
    best = memory.of("mug")
    assert best is not None and np.allclose(best.xyz_m[:2], TARGET[:2], atol=0.05)


def test_with_the_re_plans_used_up_between_look_alikes_it_points_at_the_likeliest_instead_of_giving_up():
    """The class's detection alternates between the car and a look-alike from pose to pose,
    each time clearly ahead: it re-plans twice, then points at the one with the most shape
    evidence over all looks (the car: the first look and the last two comparisons favour
    it) rather than ending the conversation failed."""
    first = (Detection("car", TARGET, 0.7), Detection("car", LOOK_ALIKE, 0.5))
    to_look_alike = (Detection("car", LOOK_ALIKE, 0.8), Detection("car", TARGET, 0.6))
    to_target = (Detection("car", TARGET, 0.9), Detection("car", LOOK_ALIKE, 0.5))
    h = _harness([first, to_look_alike, to_target, to_look_alike])
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    assert len(h.plan_calls) == 1 + h.policy.config.max_replans_per_round
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    assert np.allclose(h.state.conversation.sighting.target_xyz_m[:2], TARGET[:2], atol=0.02)  # type: ignore[union-attr]


def test_a_later_request_plans_on_what_this_look_sees_not_on_an_older_place():
    """The car was pointed at from A (seen twice); for the next request of the session the
    first look finds it at B (moved between tasks, as a shuffle does): the plan's target is
    B, not A, which the memory still holds and had seen more often."""
    moved = (-1.0, 1.2, 0.05)
    looks = [(Detection("car", TARGET, 0.7),), (Detection("car", TARGET, 0.7),), (Detection("car", moved, 0.7),)]
    assert np.allclose(_second_request_target(looks)[:2], moved[:2])


def test_a_planned_place_forgotten_at_the_pointing_pose_re_plans_on_the_place_still_remembered():
    """Planned on A; from the pointing pose nothing of the car is seen, twice, with A in view:
    A is forgotten, and the next plan is on B (remembered out of view), not on A again (before:
    two re-plans on the forgotten A, then it gave up)."""
    from agents.gesturer.search import SearchMap
    from tests.described import gesturer_body
    from tests.gesturer_agent.harness import config

    behind = (-1.5, 0.0, 0.05)
    room = SearchMap.from_prior_map((-2.0, 3.5, -2.0, 2.0), (), gesturer_body().base.footprint_radius_m)
    h = _harness([(Detection("car", TARGET, 0.7), Detection("car", behind, 0.5)), (Detection("mug", OTHER, 0.3),)])
    h.policy = type(h.policy)(config(search_map=room))
    h.state = h.policy.initial_state()
    h.say(ShowRequest, symbol="car")
    h.advance(40.0)
    targets = [tuple(np.round(p.sighting.target_xyz_m[:2], 2)) for p in h.plan_calls]
    assert targets[0] == TARGET[:2]
    assert targets[-1] == behind[:2], targets


def test_a_detection_on_an_object_of_another_kind_is_not_planned_on():
    """Every class fires on one look-alike (the ball, block and car models alike, as on
    similar-colour seed 19): the ball seen there twice claims the place, so the car's plan
    is on its other hypothesis, not on this look's detection."""
    claimed = (Detection("ball", OTHER, 0.1), Detection("car", OTHER, 0.3), Detection("car", TARGET, 0.25))
    h = _harness([(Detection("ball", OTHER, 0.1),), claimed])
    h.say(ShowRequest, symbol="car")  # the first look sees the ball alone: the search turns
    h.advance(3.0)
    assert h.plan_calls and np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], TARGET[:2])


def test_a_later_request_for_an_anchored_symbol_points_at_the_same_object_while_it_is_there():
    """Anchored on the car at TARGET; the next request's first look scores a look-alike first
    (similar-colour seed 9: +0.02 better; the GA pointed at it, and the observer picked the
    look-alike) with the anchored car seen again in place: the plan's target stays the car
    the peer knows by the name."""
    far_look_alike = (0.5, -1.4, 0.05)  # well apart, so the memory holds two hypotheses
    looks = [
        (Detection("car", TARGET, 0.7),),
        (Detection("car", TARGET, 0.7),),
        (Detection("car", far_look_alike, 0.9), Detection("car", TARGET, 0.6)),
    ]
    assert np.allclose(_second_request_target(looks)[:2], TARGET[:2], atol=0.02)


def test_a_near_look_that_judges_the_place_a_look_alike_outweighs_a_far_one_that_took_it_for_the_object():
    """credible weighs each look's judgement by 1 m over its range: taken for the object from
    3.5 m, for a look-alike from 2.5 m, the place is doubted; taken for the object again from
    near, it is credible again."""
    place = (3.5, 0.3, 0.05)
    memory, _ = remember(ObjectMemory(), [Detection("car", place, 0.6)], HERE, 1, _never)
    assert memory.of("car").credible  # type: ignore[union-attr]
    nearer = PlanarPose(x_m=1.0, y_m=0.3, yaw_rad=0.0)
    memory, _ = remember(memory, [Detection("car", place, 0.6, look_alike=True)], nearer, 2, _never)
    assert not memory.of("car").credible  # type: ignore[union-attr]
    near = PlanarPose(x_m=2.5, y_m=0.3, yaw_rad=0.0)
    memory, _ = remember(memory, [Detection("car", place, 0.6)], near, 3, _never)
    assert memory.of("car").credible  # type: ignore[union-attr]


def _re_planned_and_pointed(looks: list[tuple[Detection, ...]], planned: tuple, final: tuple) -> list[str]:
    """Serve one request for the car whose looks find ``looks`` in turn: the first plan is on
    ``planned``, the last on ``final``, where the GA points; the log lines."""
    from agents.gesturer.policy_types import LogLine

    h = _harness(looks)
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    targets = [tuple(np.round(p.sighting.target_xyz_m[:2], 2)) for p in h.plan_calls]
    assert targets[0] == planned[:2] and targets[-1] == final[:2], targets
    assert h.kinds() == ["ShowReply", "ReadyToPoint"], h.kinds()
    assert np.allclose(h.state.conversation.sighting.target_xyz_m[:2], final[:2], atol=0.02)  # type: ignore[union-attr]
    return [i.text for _, i in h.intents if isinstance(i, LogLine)]


def test_a_planned_place_the_pointing_pose_judges_a_look_alike_is_searched_past_to_the_object():
    """Mixed seed 6: the first look, from afar, took the duck's look-alike for the duck; the
    look from the pointing pose, nearer, judged it a look-alike, and the GA pointed at it while
    the duck stood outside that view. Now the GA searches on from the pointing pose, finds the
    object judged the symbol's, plans on it and points there."""
    planned, real = (3.5, 0.3, 0.05), (1.8, -0.8, 0.05)
    first = (Detection("car", planned, 0.6),)
    confirm = (Detection("car", planned, 0.6, look_alike=True),)
    search = (Detection("car", real, 0.7), Detection("car", planned, 0.6, look_alike=True))
    logs = _re_planned_and_pointed([first, confirm, search], planned, real)
    assert any("(3.50, 0.30) looks like a look-alike: looking for it elsewhere" in m for m in logs), logs


def test_a_planned_place_the_pointing_pose_judges_a_look_alike_gives_way_to_a_credible_one_known():
    """As above, with the symbol's other place known and credible (less shape evidence at
    first): the GA re-plans on that one rather than search, and points there."""
    planned, other = (3.5, 0.3, 0.05), (3.5, -1.2, 0.05)
    first = (Detection("car", planned, 0.7), Detection("car", other, 0.5))
    doubted = (Detection("car", planned, 0.6, look_alike=True),)
    later = (Detection("car", other, 0.7),)
    logs = _re_planned_and_pointed([first, doubted, later], planned, other)
    assert any("looks like a look-alike; it is seen at (3.50, -1.20) too" in m for m in logs), logs
    assert not any("looking for it elsewhere" in m for m in logs), logs
