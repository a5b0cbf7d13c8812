"""Shared fixtures: the fitted synthetic detection model and the FOV table (built once)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.planning.detection_gp import fit_detection_model, synthetic_trials
from agents.planning.fov import build_fov_table


@pytest.fixture(scope="session")
def synthetic_model():
    return fit_detection_model(synthetic_trials(np.random.default_rng(7)), source="test")


@pytest.fixture(scope="session")
def fov_table():
    return build_fov_table()
