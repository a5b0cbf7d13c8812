"""Look-alikes in the HOG training renders (lab/gesturer_training/render.py): bodies coloured
like a known object with another shape, labelled by their own names, so that the trainer's
windows on other objects and its hard negatives include them."""

from __future__ import annotations

import numpy as np

from lab.gesturer_training.render import LOOK_ALIKE_COLOUR, RenderSettings, render_samples, with_look_alikes
from world_sim.scenario import load_scenario

SCENARIO = load_scenario("scenarios/demo.yaml")


def test_each_look_alike_has_its_objects_colour_and_another_shape():
    known = list(SCENARIO.gesturer.known_symbols)
    scenario, names = with_look_alikes(SCENARIO, known, 3, np.random.default_rng(0))
    by_symbol = {o.symbol: o for o in scenario.objects}
    assert sorted(names) == sorted(known) and all(len(v) == 3 for v in names.values())
    for symbol, alikes in names.items():
        original = by_symbol[symbol]
        for name in alikes:
            alike = by_symbol[name]
            assert alike.shape in ("box", "cylinder", "sphere") and alike.shape != original.shape
            assert np.all(np.abs(np.subtract(alike.color_rgba, original.color_rgba)) <= LOOK_ALIKE_COLOUR + 1e-9)
        others = [shape for shape in ("box", "cylinder", "sphere") if shape != original.shape]
        assert {by_symbol[n].shape for n in alikes} == set(others)  # every other shape, in turn


def test_training_renders_label_the_look_alikes_beside_the_known_objects():
    settings = RenderSettings(look_alikes_per_class=2, p_look_alike=1.0, p_empty=0.0)
    samples = list(render_samples(SCENARIO, 6, np.random.default_rng(3), settings))
    labels = [set(s.image.boxes) for s in samples]
    alikes = [{b for b in boxes if b.startswith("look-alike-")} for boxes in labels]
    assert sum(map(len, alikes)) >= 6  # about one per known object in view
    of_shown = [
        a.removeprefix("look-alike-").rsplit("-", 1)[0] in boxes for boxes, al in zip(labels, alikes) for a in al
    ]
    assert sum(of_shown) >= 0.8 * len(of_shown)  # with its object in the image (unless that is hidden)
    plain = list(render_samples(SCENARIO, 6, np.random.default_rng(3)))
    assert not any(b.startswith("look-alike-") for s in plain for b in s.image.boxes)
