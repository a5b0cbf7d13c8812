"""Layouts (world_sim/layout.py): every sampled layout is valid; the checks catch each problem."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from world_sim.layout import Disc, layout_problem, sample_layout
from world_sim.motion import Pose
from world_sim.scenario import Workspace

WORKSPACE = Workspace(x_min_m=-2.0, x_max_m=2.0, y_min_m=-2.0, y_max_m=2.0)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    radii=st.lists(st.floats(0.03, 0.2), min_size=1, max_size=8),
    clearance=st.floats(0.0, 0.2),
)
def test_sampled_layouts_are_valid(seed, radii, clearance):
    names = {f"o{i}": r for i, r in enumerate(radii)}
    robots = [Disc("ga", -1.5, 0.0, 0.15), Disc("oa", 1.4, -1.4, 0.35)]
    layout = sample_layout(np.random.default_rng(seed), WORKSPACE, names, (-1.0, 1.0, -1.0, 1.0), robots, clearance)
    if layout is not None:
        assert set(layout) == set(names)
        assert layout_problem(WORKSPACE, names, layout, robots, clearance) is None
        assert all(-1.0 <= p.x_m <= 1.0 and -1.0 <= p.y_m <= 1.0 for p in layout.values())


def test_each_problem_is_named():
    radii = {"a": 0.1, "b": 0.1}
    robots = [Disc("ga", 0.0, 1.0, 0.15)]
    assert "outside" in layout_problem(WORKSPACE, radii, {"a": Pose(1.95, 0.0, 0.0)}, robots, 0.0)
    assert "overlaps 'b'" in layout_problem(WORKSPACE, radii, {"a": Pose(0, 0, 0), "b": Pose(0.15, 0, 0)}, robots, 0.0)
    assert "robot 'ga'" in layout_problem(WORKSPACE, radii, {"a": Pose(0.0, 0.8, 0.0)}, robots, 0.0)
    assert layout_problem(WORKSPACE, radii, {"a": Pose(0, 0, 0), "b": Pose(0.25, 0, 0)}, robots, 0.0) is None
    assert "overlaps" in layout_problem(WORKSPACE, radii, {"a": Pose(0, 0, 0), "b": Pose(0.25, 0, 0)}, robots, 0.1)


def test_impossible_regions_give_none():
    radii = {f"o{i}": 0.2 for i in range(30)}
    assert (
        sample_layout(np.random.default_rng(0), WORKSPACE, radii, (-0.3, 0.3, -0.3, 0.3), [], 0.0, attempts=3) is None
    )
