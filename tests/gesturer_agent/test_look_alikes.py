"""Look-alikes (issue 14, the similar-colour family): objects coloured like the target that the
detector scores as high as the target. The memory keeps every hypothesis of a symbol with its
evidence, the pointing pose confirms the target by its place among what was seen, and the
planner counts the look-alikes near the target (eq 3)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.gesturer.memory import Detection, ObjectMemory, remember
from agents.gesturer.policy_types import CaptureAndLocate, Sighting
from agents.planning.pointing import success_probability
from protocol.messages import ShowRequest
from protocol.messages.geometry import PlanarPose
from tests.gesturer_agent.harness import Harness

HERE = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
TARGET = (2.0, 0.6, 0.05)
LOOK_ALIKE = (2.0, 0.9, 0.05)  # 0.3 m beside the target
OTHER = (2.0, -0.6, 0.05)


def _never(x_m: float, y_m: float) -> bool:
    return False


@settings(max_examples=60, deadline=None)
@given(
    bearing=st.floats(0.0, 2 * math.pi),
    spacing_m=st.floats(0.22, 0.6),
    noise_m=st.floats(0.0, 0.09),
    noise_bearing=st.floats(0.0, 2 * math.pi),
)
def test_a_look_alike_beside_the_target_stays_a_hypothesis_of_its_own(bearing, spacing_m, noise_m, noise_bearing):
    """Two objects of one symbol at least 0.22 m apart are two entries, and a later detection
    within the localization error (< 0.1 m) of one refines that one, whatever the geometry."""
    a = (1.5, 0.0, 0.05)
    b = (a[0] + spacing_m * math.cos(bearing), a[1] + spacing_m * math.sin(bearing), 0.05)
    memory, _ = remember(ObjectMemory(), [Detection("mug", a, 2.0), Detection("mug", b, 3.0)], HERE, 1, _never)
    assert len(memory.hypotheses("mug")) == 2
    again = (a[0] + noise_m * math.cos(noise_bearing), a[1] + noise_m * math.sin(noise_bearing), 0.05)
    memory, _ = remember(memory, [Detection("mug", again, 2.0)], HERE, 2, _never)
    entries = memory.hypotheses("mug")
    assert len(entries) == 2
    refined = next(e for e in entries if e.looks == 2)
    assert math.dist(refined.xyz_m[:2], a[:2]) < 0.1 and refined.evidence == 4.0


def test_the_hypothesis_with_the_most_evidence_is_the_target_not_the_last_best_score():
    memory = ObjectMemory()
    for t in range(1, 4):  # the target seen three times with margin 2
        memory, _ = remember(memory, [Detection("mug", TARGET, 2.0)], HERE, t, _never)
    memory, _ = remember(memory, [Detection("mug", LOOK_ALIKE, 5.0)], HERE, 4, _never)  # one high score
    assert math.dist(memory.of("mug").xyz_m[:2], TARGET[:2]) < 1e-9
    assert [round(h.evidence, 1) for h in memory.hypotheses("mug")] == [6.0, 5.0]


def test_a_detection_on_an_object_of_another_kind_is_not_a_hypothesis():
    memory, _ = remember(
        ObjectMemory(), [Detection("car", OTHER, 4.0), Detection("block", TARGET, 1.0)], HERE, 1, _never
    )
    memory, _ = remember(memory, [Detection("car", OTHER, 4.0), Detection("block", OTHER, 6.0)], HERE, 2, _never)
    assert memory.of("block").xyz_m[:2] == TARGET[:2]


def _looks(n_find: int, confirm: tuple[Detection, ...]):
    """Detections of each look: the first ``n_find`` see the target (margin 3) and the
    look-alike (margin 2); later looks (the confirm at the pointing pose) see ``confirm``."""

    def detections(intent: CaptureAndLocate, n: int) -> tuple[Detection, ...]:
        if n <= n_find:
            return (Detection("car", TARGET, 3.0), Detection("car", LOOK_ALIKE, 2.0), Detection("cup", OTHER, 3.0))
        return confirm

    return detections


def _sighting(intent: CaptureAndLocate, n: int) -> Sighting:
    return Sighting(np.array([TARGET, LOOK_ALIKE, OTHER]), 0)


def test_a_confirm_whose_best_score_is_on_a_look_alike_seen_before_points_at_the_planned_target():
    """At the pointing pose the look-alike scores best and the target is not re-detected: the
    look-alike was seen at its place before, so it is not the target having moved."""
    h = Harness(locate=_sighting, detections=_looks(1, (Detection("car", LOOK_ALIKE, 3.5),)))
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    assert len(h.plan_calls) == 1 and h.kinds() == ["ShowReply", "ReadyToPoint"]
    assert np.allclose(h.state.conversation.sighting.target_xyz_m[:2], TARGET[:2])


def test_the_plan_counts_every_look_alike_near_the_target():
    h = Harness(locate=_sighting, detections=_looks(1, (Detection("car", TARGET, 3.0),)))
    h.say(ShowRequest, symbol="car")
    h.advance(30.0)
    counted = h.plan_calls[0].sighting
    assert np.allclose(counted.target_xyz_m[:2], TARGET[:2])
    assert any(math.dist(p[:2], LOOK_ALIKE[:2]) < 1e-9 for p in counted.objects_xyz_m)


def test_objects_near_the_target_that_the_plan_did_not_count_make_it_plan_once_more():
    new = (2.3, 0.6, 0.05)
    confirm = (Detection("car", TARGET, 3.0), Detection("car", new, 2.5))
    h = Harness(locate=_sighting, detections=_looks(1, confirm))
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    assert len(h.plan_calls) == 2 and h.kinds() == ["ShowReply", "ReadyToPoint"]
    assert any(math.dist(p[:2], new[:2]) < 1e-9 for p in h.plan_calls[1].sighting.objects_xyz_m)
    assert np.allclose(h.plan_calls[1].sighting.target_xyz_m[:2], TARGET[:2])


def test_a_clearly_better_shape_over_two_looks_moves_the_target_to_that_hypothesis():
    """Found with nearly equal shape scores; at the pointing pose the look-alike's HOG score is
    far better again: over two looks its shape is clearly the target's, so it re-plans to it."""

    def detections(intent: CaptureAndLocate, n: int) -> tuple[Detection, ...]:
        if n == 1:
            return (Detection("car", TARGET, 3.0, 0.5), Detection("car", LOOK_ALIKE, 3.0, 0.4))
        return (Detection("car", LOOK_ALIKE, 3.0, 1.2), Detection("car", TARGET, 3.0, 0.5))

    h = Harness(locate=_sighting, detections=detections)
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    assert np.allclose(h.plan_calls[0].sighting.target_xyz_m[:2], TARGET[:2])
    assert np.allclose(h.plan_calls[1].sighting.target_xyz_m[:2], LOOK_ALIKE[:2], atol=0.05)


def test_the_hypothesis_with_the_better_shape_is_the_target():
    """Every hypothesis passed the colour stage; the HOG (shape) score ranks them."""
    memory, _ = remember(
        ObjectMemory(), [Detection("mug", TARGET, 2.0, 0.9), Detection("mug", LOOK_ALIKE, 6.0, 0.3)], HERE, 1, _never
    )
    assert memory.of("mug").xyz_m[:2] == TARGET[:2]
    memory, _ = remember(memory, [Detection("mug", TARGET, 2.0, 0.7)], HERE, 2, _never)
    assert abs(memory.of("mug").shape_mean - 0.8) < 1e-9


def test_a_switch_that_would_end_the_conversation_points_at_the_planned_hypothesis():
    """With no re-plan left, more evidence elsewhere does not end the conversation."""
    from tests.gesturer_agent.harness import config

    confirm = (Detection("car", LOOK_ALIKE, 3.0, 2.0),)
    h = Harness(config(max_replans_per_round=0), _sighting, _looks(1, confirm))
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"]
    assert np.allclose(h.state.conversation.sighting.target_xyz_m[:2], TARGET[:2])


def test_a_new_look_alike_while_the_target_is_missed_is_not_the_target_moving():
    """At the pointing pose the detector misses the target, re-detects the known look-alike
    and finds a third object of its colour: the target stays where it was seen."""
    third = (2.6, 0.6, 0.05)
    confirm = (Detection("car", LOOK_ALIKE, 2.0), Detection("car", third, 2.0))
    h = Harness(locate=_sighting, detections=_looks(1, confirm))
    h.say(ShowRequest, symbol="car")
    h.advance(60.0)
    assert all(np.allclose(p.sighting.target_xyz_m[:2], TARGET[:2]) for p in h.plan_calls)
    assert h.kinds() == ["ShowReply", "ReadyToPoint"]


def test_counting_look_alikes_moves_the_pointing_pose_off_the_line_through_them():
    """The planner (eq 3) with the look-alike counted picks a pose where the gesture singles
    out the target; the pose it picks when the look-alike is not counted predicts less."""
    from agents.gesturer.pointing_pose import SceneParams, plan_pointing_pose
    from agents.gesturer.policy_types import PlanPointingPose

    params = SceneParams(-0.5, 3.5, -1.5, 1.5)
    start = PlanarPose(x_m=2.0, y_m=-1.2, yaw_rad=math.pi / 2)  # the look-alike lies straight behind the target
    alone = np.array([TARGET, OTHER])
    counted = np.array([TARGET, OTHER, LOOK_ALIKE])
    plans = {}
    for name, objects in (("alone", alone), ("counted", counted)):
        intent = PlanPointingPose(1, "car", 1, start, Sighting(objects, 0), (), ())
        event, _ = plan_pointing_pose(intent, params)
        assert event.plan is not None
        plans[name] = event.plan.goal
    origin = {k: np.array([[g.x_m, g.y_m, params.pointing.shoulder_height_m]]) for k, g in plans.items()}
    kappa = params.pointing.kappa
    assert success_probability(origin["counted"], counted, 0, kappa)[0] >= 0.9
    # Measured: 0.95 against 0.51 (the uncounted plan points along the line through both).
    assert (
        success_probability(origin["counted"], counted, 0, kappa)[0]
        > success_probability(origin["alone"], counted, 0, kappa)[0] + 0.2
    )
