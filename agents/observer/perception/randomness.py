"""Where the observer's randomness comes from: one generator per perception decision, and one
for visualization, all from the observer's seed.

Perception draws from a generator (the floor RANSAC's subsample and its triples). A decision's
generator is a function of the seed, what the decision is for and its simulation stamp only,
so a decision never depends on what was perceived before it, on how often the robot looked,
or on any visualization; and `anchoring evaluate` rebuilds the very same stream for a recorded
decision from its PerceptionInput (``step`` and ``header.stamp_ns``) and the seed. The
visualization (the published cloud's subsampling) has a stream of its own.
"""

from __future__ import annotations

import numpy as np

PURPOSES: dict[str, int] = {"visualization": 0, "look": 1, "gesture": 2, "ray_look": 3, "detection": 4}
"""What a generator is for; "gesture" and "detection" are PerceptionInput's ``step`` values."""

_SEED_MASK = 2**64 - 1


def perception_rng(seed: int, purpose: str, stamp_ns: int) -> np.random.Generator:
    """The generator of the ``purpose`` decision taken at simulation time ``stamp_ns``."""
    return np.random.default_rng([seed & _SEED_MASK, PURPOSES[purpose], stamp_ns])


def visualization_rng(seed: int) -> np.random.Generator:
    """The one stream the visualization draws from (never perception)."""
    return np.random.default_rng([seed & _SEED_MASK, PURPOSES["visualization"]])
