"""Shared synthetic scenes for the observer perception tests."""

from __future__ import annotations

import numpy as np
import pytest

from agents.observer.perception.frames import PinholeIntrinsics
from agents.observer.perception.params import PerceptionParams


@pytest.fixture
def intrinsics() -> PinholeIntrinsics:
    return PinholeIntrinsics.from_hfov(320, 240, np.deg2rad(57.0))


@pytest.fixture
def params() -> PerceptionParams:
    return PerceptionParams()
