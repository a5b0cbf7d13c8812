"""The anchor store: round trips, survival of SIGKILL, refusal of corrupt or foreign files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from agents.observer.anchor_model import ModelPayload
from agents.observer.anchor_store import AnchorStore, AnchorStoreError

REPO = Path(__file__).resolve().parents[2]


def payload(seed: int) -> ModelPayload:
    rng = np.random.default_rng(seed)
    histogram = rng.random((16, 16))
    return ModelPayload(
        {
            "histogram": histogram / histogram.sum(),
            "counts": rng.integers(0, 999, (3,), dtype=np.uint16),
            "tiny": np.float32([[1.5, -2.0]]),
        },
        {"bins": 16, "theta": 0.12, "source": "cloud", "ok": True},
    )


def test_round_trip_keeps_arrays_metadata_and_history(tmp_path):
    path = tmp_path / "store.json"
    store = AnchorStore.open(path, "observer")
    assert store.symbols() == [] and not path.exists()
    store.add("car", payload(1), "gesturer", 5_000)
    store.add("car", payload(2), "gesturer-b", 9_000)
    store.add("ball", payload(3), "gesturer", 7_000)
    store.record_match("car", 0, 11_000)
    store.record_match("car", None, 12_000)
    store.record_match("car", None, 13_000)
    again = AnchorStore.open(path, "observer")
    assert again.symbols() == ["ball", "car"]
    first, second = again.models("car")
    assert first.model.same_as(payload(1)) and second.model.same_as(payload(2))
    assert first.model.arrays["counts"].dtype == np.uint16 and first.model.arrays["tiny"].shape == (1, 2)
    assert (first.anchored_at_ns, first.anchored_from, first.match_count, first.last_matched_ns) == (
        5_000,
        "gesturer",
        1,
        11_000,
    )
    assert (second.anchored_from, second.match_count, second.last_matched_ns) == ("gesturer-b", 2, 13_000)


def test_bad_payloads_and_indices_are_refused(tmp_path):
    with pytest.raises(ValueError):
        ModelPayload({"h": np.array(["a"])})
    with pytest.raises(ValueError):
        ModelPayload({"h": np.zeros(2)}, {"nested": {"no": 1}})
    store = AnchorStore.open(tmp_path / "s.json", "observer")
    with pytest.raises(KeyError):
        store.record_match("car", 0, 1)
    store.add("car", payload(1), "gesturer", 1)
    with pytest.raises(IndexError):
        store.record_match("car", 3, 1)


def test_killed_writer_restarts_with_everything_it_had_stored(tmp_path):
    path = tmp_path / "store.json"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    for _ in range(2):  # kill, restart, kill again: the second run continues from the first
        before = sum(
            len(AnchorStore.open(path, "observer").models(s)) for s in AnchorStore.open(path, "observer").symbols()
        )
        child = subprocess.Popen(
            [sys.executable, "-m", "tests.observer_agent.store_writer", str(path)],
            cwd=REPO,
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            confirmed = 0
            deadline = time.monotonic() + 60
            while confirmed < before + 25 and time.monotonic() < deadline:
                line = child.stdout.readline()
                assert line, "writer exited early"
                confirmed = int(line.split()[1])
            os.kill(child.pid, signal.SIGKILL)  # most likely in the middle of a write
        finally:
            child.kill()
            child.wait(timeout=30)
            child.stdout.close()
        assert child.returncode == -signal.SIGKILL
        store = AnchorStore.open(path, "observer")  # parses, checksum holds
        survived = sum(len(store.models(s)) for s in store.symbols())
        assert survived >= confirmed  # nothing confirmed is lost
        assert [r.model.metadata["n"] for s in store.symbols() for r in store.models(s)] == [
            n for s in store.symbols() for n in range(survived) if f"sym-{n % 5}" == s
        ]
        assert not list(tmp_path.glob(".store.json.tmp-*"))  # leftovers of the kill were cleaned up


def _corrupt(path: Path, how: str) -> None:
    text = path.read_text()
    if how == "truncated":
        path.write_text(text[: len(text) // 2])
    elif how == "bit_flip":
        document = json.loads(text)
        model = document["content"]["symbols"]["car"][0]["model"]["arrays"]["histogram"]
        model["data"] = ("B" if model["data"][0] != "B" else "C") + model["data"][1:]
        path.write_text(json.dumps(document))
    elif how == "foreign":
        path.write_text(json.dumps({"some": "other tool's file"}))
    elif how == "not_utf8":
        path.write_bytes(b"\xff\xfe\x00garbage")


@pytest.mark.parametrize("how", ["truncated", "bit_flip", "foreign", "not_utf8"])
def test_corrupt_or_foreign_file_is_refused_and_left_untouched(tmp_path, how):
    path = tmp_path / "store.json"
    AnchorStore.open(path, "observer").add("car", payload(1), "gesturer", 1)
    _corrupt(path, how)
    damaged = path.read_bytes()
    with pytest.raises(AnchorStoreError, match=r"never overwritten|not an anchor store|corrupt") as error:
        AnchorStore.open(path, "observer")
    assert str(path) in str(error.value)
    assert path.read_bytes() == damaged


def test_store_of_another_agent_is_refused(tmp_path):
    path = tmp_path / "store.json"
    AnchorStore.open(path, "observer-a").add("car", payload(1), "gesturer", 1)
    with pytest.raises(AnchorStoreError, match="observer-a"):
        AnchorStore.open(path, "observer-b")


def test_file_changed_behind_the_stores_back_is_not_overwritten(tmp_path):
    path = tmp_path / "store.json"
    store = AnchorStore.open(path, "observer")
    store.add("car", payload(1), "gesturer", 1)
    other = AnchorStore.open(path, "observer")
    other.add("ball", payload(2), "gesturer", 2)
    written = path.read_bytes()
    with pytest.raises(AnchorStoreError, match="changed since it was read"):
        store.add("cup", payload(3), "gesturer", 3)
    assert path.read_bytes() == written
    assert store.symbols() == ["car"]  # the failed write changed nothing in memory either


def test_file_appearing_after_open_is_not_overwritten(tmp_path):
    path = tmp_path / "store.json"
    store = AnchorStore.open(path, "observer")
    path.write_text("precious")
    with pytest.raises(AnchorStoreError, match="appeared"):
        store.add("car", payload(1), "gesturer", 1)
    assert path.read_text() == "precious"
