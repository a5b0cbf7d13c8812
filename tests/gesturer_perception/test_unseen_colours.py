"""Issue 14: a colour no known object has is no class's colour (clutter seed 3: the ball, block
and mug stages took a dark grey cylinder for their object and the GA pointed at it).

The pixel table's rest is one training room; a bin neither the object nor that room showed
got P(class | bin) near 1 for every class (agents/gesturer/perception/colour.py,
``pixel_table_from``). The first test is the table's rule on counts; the second renders
neutral cylinders in colours of no known object (not the generated families' greys) in front
of the GA's camera and checks that the shipped models put no detection on them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.gesturer.perception.colour import N_COLOUR_BINS, pixel_table_from
from agents.gesturer.perception.detector import detect
from agents.gesturer.perception.model import load_models, shipped_models_dir
from world_sim.scenario import parse_scenario
from world_sim.sim import World

SCENARIO = Path("scenarios/demo.yaml")


def test_a_bin_nobody_showed_is_not_the_object_colour():
    rng = np.random.default_rng(3)
    counts_object = np.zeros(N_COLOUR_BINS)
    counts_object[5] = 40_000.0  # the object's own colour
    counts_object[6] = 300.0  # a little shading
    counts_rest = np.zeros(N_COLOUR_BINS)
    counts_rest[20:30] = rng.uniform(1e5, 1e6, 10)  # the training room: other colours only
    table = pixel_table_from(counts_object, counts_rest)
    assert table[5] > 0.9
    unseen = [b for b in range(N_COLOUR_BINS) if b not in (5, 6) and not 20 <= b < 30]
    assert float(table[unseen].max()) < 0.1


NEUTRAL_RGBA = ((0.5, 0.5, 0.5, 1.0), (0.25, 0.27, 0.3, 1.0), (0.7, 0.67, 0.6, 1.0))
"""Mid grey, slate, stone: unlike every known object's colour and unlike the families' fillers."""

CYLINDERS = ((0.9, -0.3, 0.13, 0.08), (1.3, 0.1, 0.12, 0.12), (1.7, -0.2, 0.14, 0.1), (1.1, 0.45, 0.11, 0.09))
"""(x, y) m in front of a GA at the origin facing +x, diameter and height m: ball- to mug-sized."""


def _room(rgba: tuple[float, ...]):
    document = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    document["objects"] = [
        {
            "symbol": f"thing-{k}",
            "shape": "cylinder",
            "size_m": [side, side, height],
            "color_rgba": list(rgba),
            "pose": {"x_m": x, "y_m": y, "yaw_rad": 0.0},
        }
        for k, (x, y, side, height) in enumerate(CYLINDERS)
    ]
    document["gesturer"]["start"] = {"x_m": 0.0, "y_m": 0.0, "yaw_rad": 0.0}
    document["observer"]["start"] = {"x_m": -1.5, "y_m": 1.5, "yaw_rad": 0.0}
    document.pop("tasks", None)
    return parse_scenario(document, "neutral cylinders")


@pytest.mark.parametrize("rgba", NEUTRAL_RGBA)
def test_no_known_class_on_a_neutral_cylinder(rgba):
    models = load_models(shipped_models_dir())
    with World.from_scenario(_room(rgba)) as world:
        frame = world.render(world.gesturer_id, segmentation=True)
        uids = {world.object_uid(s): s for s in world.object_symbols}
    assert frame.segmentation is not None
    visible = {uids[u] for u in np.unique(frame.segmentation) if u in uids}
    assert len(visible) == len(CYLINDERS), "every cylinder is in view"
    on_cylinder = []
    for symbol, found in detect(frame.rgb, models).best.items():
        x0, y0, x1, y1 = (round(v) for v in found.box_px)
        inside = frame.segmentation[max(y0, 0) : y1, max(x0, 0) : x1]
        for uid, name in uids.items():
            if np.count_nonzero(inside == uid) >= 0.5 * np.count_nonzero(frame.segmentation == uid):
                on_cylinder.append(f"{symbol} on {name} (score {found.score:.2f})")
    assert not on_cylinder
