"""After an ambiguous attempt of the round, a gesture from the same pointing pose picks only
when decisive (ActivityParams.decisive_probability): that pose's own error is shared by its
gestures. Mixed seed 94: attempts ambiguous at P 0.52 and 0.53 between the duck and a thing
right behind it, then the third took the thing with P 0.62."""

from __future__ import annotations

import math
from dataclasses import replace

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Say
from agents.observer.activities.observe import Observe
from agents.observer.perception.pipeline import ObservationOutcome
from tests.observer_node.test_ray_doubt import ASIDE, DECOY, _look_from
from tests.observer_node.test_view_backoff import TARGET, _situation


def _answer(probability: float, after_ambiguous: bool) -> tuple[io.GestureObserved, list[str]]:
    look = _look_from((-1.69, 0.45, -0.2), [TARGET, DECOY])  # both in view: the target is selected
    assert look.outcome is ObservationOutcome.SUCCESS and look.selection is not None
    look = replace(look, selection=replace(look.selection, probability=probability))
    intent = io.ObserveGesture(1, "gesturer", "car", "right", 1, 3, 2.0, after_ambiguous=after_ambiguous)
    acts = Acts(_situation(ASIDE))
    answer = Observe(1, intent)._conclude(look, "", acts)
    return answer, [r.text for r in acts.requests if isinstance(r, Say)]


def test_a_pick_that_just_clears_the_minimum_after_an_ambiguous_attempt_is_ambiguous():
    answer, said = _answer(0.62, after_ambiguous=True)
    assert not answer.success and answer.failure_reason == "ambiguous" and answer.model is None
    assert any(": ambiguous (an earlier attempt of this round was" in line for line in said), said


def test_a_decisive_pick_or_one_without_an_ambiguous_attempt_before_stands():
    for probability, after in ((0.62, False), (0.85, True)):
        answer, _ = _answer(probability, after_ambiguous=after)
        assert answer.success and answer.object_xy_m is not None, (probability, after)
        assert math.dist(answer.object_xy_m, (0.0, 0.0)) < 0.1
