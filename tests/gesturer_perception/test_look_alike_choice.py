"""`look_alike_choice` of `anchoring bench detector` (lab/gesturer_training/look_alikes.py):
which object the class's detection lands on, judged by truth, on similar-colour layouts."""

from __future__ import annotations

import math

from agents.gesturer.perception.model import load_models, shipped_models_dir
from lab.gesturer_training.look_alikes import OUTCOMES, LookAlikePlan, _outcome, look_alike_choice


def test_a_detection_is_judged_by_the_object_it_was_localized_at():
    target, alikes = (0.0, 0.0), [(0.5, 0.0)]
    assert _outcome(None, target, alikes) == "none"
    assert _outcome((0.1, 0.05), target, alikes) == "target"
    assert _outcome((0.45, 0.05), target, alikes) == "look_alike"
    assert _outcome((0.0, 1.0), target, alikes) == "elsewhere"


def test_the_shares_of_every_class_add_up_over_views_that_show_the_target():
    report = look_alike_choice(load_models(shipped_models_dir()), LookAlikePlan(layouts=3, first_seed=1000, views=2))
    assert report["views"] == 6 == sum(c["views"] for c in report["per_class"].values())
    assert math.isclose(sum(report[f"on_{k}"] for k in OUTCOMES), 1.0, abs_tol=1e-3)
    for shares in report["per_class"].values():
        assert math.isclose(sum(shares[f"on_{k}"] for k in OUTCOMES), 1.0, abs_tol=1e-3)
