"""The planning tables shipped for a fast start-up (tools/ship_planning_tables.py) are what a
fresh build gives: the FOV table of the defaults and each shipped detection model's posterior.
A failure here means a default or a model file changed: run the tool."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from agents.planning.detection_gp import (
    DetectionGp,
    _kept_posterior,
    load_detection_model,
    posterior_path,
    shipped_model_path,
)
from agents.planning.fov import FovParams, build_fov_table, fov_table

ROOT = Path(__file__).resolve().parents[2]
MODEL_FILES = [shipped_model_path(), ROOT / "agents" / "observer" / "models" / "detection_model.json"]


def test_the_shipped_fov_table_is_a_fresh_build():
    shipped, fresh = fov_table(), build_fov_table()
    assert shipped.spec == fresh.spec and shipped.params == fresh.params
    np.testing.assert_allclose(shipped.overlap, fresh.overlap, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shipped.beta_rad, fresh.beta_rad, rtol=0, atol=1e-12)


def test_other_fov_parameters_are_built_not_read():
    params = FovParams(oa_hfov_deg=45.0)
    np.testing.assert_array_equal(fov_table(params).overlap, build_fov_table(params).overlap)
    np.testing.assert_array_equal(fov_table(n_cells=20).overlap, build_fov_table(n_cells=20).overlap)


def _fresh(gp: DetectionGp) -> DetectionGp:
    return DetectionGp.from_counts(gp.inputs, gp.n_trials, gp.n_success, gp.hyper)


@pytest.mark.parametrize("model_path", MODEL_FILES, ids=["shipped", "calibrated"])
def test_each_model_file_has_its_posterior_and_it_is_a_fresh_fit(model_path):
    assert _kept_posterior(model_path, model_path.read_bytes()) is not None, "stale: run tools/ship_planning_tables.py"
    model = load_detection_model(model_path)
    for gp in (model.right, model.left):
        if gp is None:
            continue
        fresh = _fresh(gp)
        for name, kept in gp.posterior_arrays().items():
            np.testing.assert_allclose(kept, fresh.posterior_arrays()[name], rtol=1e-9, atol=1e-12, err_msg=name)


def test_a_changed_model_file_is_fitted_not_read_stale(tmp_path):
    source = shipped_model_path()
    copy = tmp_path / "detection_model.json"
    shutil.copy(source, copy)
    shutil.copy(posterior_path(source), posterior_path(copy))
    assert _kept_posterior(copy, copy.read_bytes()) is not None
    copy.write_text(copy.read_text(encoding="utf-8").replace('"n_trials": [', '"n_trials": [ ', 1), encoding="utf-8")
    assert _kept_posterior(copy, copy.read_bytes()) is None
    changed, original = load_detection_model(copy), load_detection_model(source)
    np.testing.assert_allclose(changed.right.variance_matrix, original.right.variance_matrix, rtol=1e-9, atol=1e-12)
