"""Model files: round trip, and clear errors for another version or a broken file."""

import io
import json

import numpy as np
import pytest

from agents.gesturer.perception.model import (
    MODEL_FORMAT_VERSION,
    ModelFileError,
    ModelVersionError,
    load_model,
    load_models,
    save_model,
)


def test_round_trip(tile_model, tmp_path):
    path = save_model(tile_model, tmp_path / "tile.npz")
    loaded = load_model(path)
    assert loaded.symbol == "tile" and loaded.threshold == pytest.approx(tile_model.threshold)
    for a, b in zip(loaded.views, tile_model.views):
        np.testing.assert_array_equal(a.root, b.root)
        assert [p.anchor_rc for p in a.parts] == [p.anchor_rc for p in b.parts]
    assert set(load_models(tmp_path)) == {"tile"}


def _rewrite_meta(path, **changes):
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(arrays["meta"].tobytes())
    meta.update(changes)
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    path.write_bytes(buffer.getvalue())


def test_other_version_gives_a_clear_error(tile_model, tmp_path):
    path = save_model(tile_model, tmp_path / "tile.npz")
    _rewrite_meta(path, format_version=MODEL_FORMAT_VERSION + 1)
    with pytest.raises(ModelVersionError) as error:
        load_model(path)
    message = str(error.value)
    assert str(path) in message and f"version {MODEL_FORMAT_VERSION + 1}" in message
    assert "train-detector" in message


def test_broken_files_give_a_model_file_error(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ModelFileError, match=r"junk\.npz"):
        load_model(junk)
    with pytest.raises(ModelFileError, match="no detector model file"):
        load_models(tmp_path, ["car"])
