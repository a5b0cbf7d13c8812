"""Shared synthetic scenes for the observer perception tests."""

from __future__ import annotations

import numpy as np
import pytest

from agents.observer.perception.frames import PinholeIntrinsics
from agents.observer.perception.params import PerceptionParams


@pytest.fixture
def intrinsics() -> PinholeIntrinsics:
    # A synthetic pinhole with its centre at ((W - 1) / 2, (H - 1) / 2) in pixel indices, the
    # tests' own camera since they were written (the simulator's has offsets 0, -1).
    return PinholeIntrinsics.from_hfov(320, 240, np.deg2rad(57.0), -0.5, -0.5)


@pytest.fixture
def params() -> PerceptionParams:
    return PerceptionParams()
