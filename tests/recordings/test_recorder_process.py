"""The recorder as its own process: clean close on SIGTERM, a readable file after SIGKILL,
and a replay of its file that gives the same messages in the same order."""

import json
import threading
import time

import pytest

from anchoring.processes import ManagedProcess, anchoring_command, start_router
from protocol.bus import poll_until
from protocol.bus_config import BusConfig
from protocol.codec import encode
from protocol.messages import Header, PleasePoint
from protocol.zenoh_bus import ZenohBus
from recordings.reader import read_recording
from recordings.replay import replay, select_messages
from recordings.validate import validate_recording

pytestmark = pytest.mark.process


def _message(seq: int) -> PleasePoint:
    return PleasePoint(
        header=Header(sender="observer", conversation_id="c1", seq=seq, stamp_ns=seq * 1000), round=1, attempt=1
    )


def decode_seq(payload: bytes) -> int:
    return json.loads(payload)["header"]["seq"]


def _start_recorder(tmp_path, endpoint, name="session.mcap"):
    out = tmp_path / name
    recorder = ManagedProcess(
        "recorder", anchoring_command("record", "--out", str(out), "--connect", endpoint), tmp_path / f"{name}.log"
    )
    recorder.wait_for_output("recorder ready", 30.0)
    return recorder, out


def _wait_for_recorder(bus) -> None:
    """The recorder declares its token after its subscriber: once seen, recording is routed."""
    watcher = bus.watch_presence(bus.keys.presence("recorder"))
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        event = watcher.get(timeout_s=0.1)
        if event is not None and event.alive:
            watcher.close()
            return
    raise TimeoutError("recorder token not seen")


def _recorded_on(path, key: str) -> int:
    """Messages of ``key`` in the recorder's file so far (it is read as a truncated file)."""
    return sum(m.key == key for m in read_recording(path).messages) if path.exists() else 0


@pytest.fixture
def router(tmp_path):
    process, endpoint = start_router(tmp_path)
    yield endpoint
    process.stop()


def test_sigterm_writes_a_complete_valid_file_and_replay_matches(router, tmp_path):
    recorder, out = _start_recorder(tmp_path, router)
    with (
        ZenohBus(BusConfig(mode="client", connect=[router])) as bus,
        ZenohBus(BusConfig(mode="client", connect=[router])) as listener,
    ):
        key = bus.keys.link("gesturer")
        heard = listener.subscribe(key, capacity=1000)
        sent = [_message(seq) for seq in range(200)]
        _wait_for_recorder(bus)
        for message in sent:
            bus.publish(key, message)
        bus.publish_raw(key, b"garbage", None)
        # Closing a session may drop what it has not flushed yet: wait until a second
        # subscriber of the router has everything before closing the publisher.
        assert poll_until(lambda: heard.inbox.received >= 201, 30.0)
    # The router delivers to each subscriber over its own link: the listener having all 201
    # says nothing of the recorder, which may lag behind (a loaded machine: 72 still in flight
    # to it when SIGTERM came, so they were lost). Wait for the recorder's own evidence: its
    # file, whose chunks it finishes every 0.5 s, holds all of them.
    assert poll_until(lambda: _recorded_on(out, key) >= 201, 30.0, interval_s=0.1), _recorded_on(out, key)
    assert recorder.stop() == 0
    recording = read_recording(out)
    assert recording.complete and recording.error is None
    ours = [m for m in recording.messages if m.key == "anchoring/link/gesturer"]
    payloads = [m.data for m in ours if not m.undecodable]
    sent_bytes = [encode(m)[0] for m in sent]
    assert payloads == sent_bytes  # every message, in order
    assert ours[-1].undecodable and ours[-1].data == b"garbage"
    assert validate_recording(recording).ok
    assert "dropped 0" in recorder.output()

    # replay into a subscriber: the same messages, in the same order
    with (
        ZenohBus(BusConfig(mode="client", connect=[router])) as listener,
        ZenohBus(BusConfig(mode="client", connect=[router])) as player,
    ):
        subscription = listener.subscribe("anchoring/link/gesturer", capacity=10_000)
        probe = listener.subscribe("anchoring/link/probe")
        while probe.get(timeout_s=0.05) is None:  # until the listener's routes exist
            player.publish(player.keys.link("probe"), _message(0))
        selected = select_messages(recording, "anchoring/link/gesturer", 0.0)
        stats = replay(selected, player, threading.Event(), rate=None)
        assert stats.published == len(selected)
        received = []
        deadline = time.monotonic() + 30.0
        while len(received) < len(selected) and time.monotonic() < deadline:
            sample = subscription.get(timeout_s=0.5)
            if sample is not None:
                received.append((sample.payload, sample.encoding))
    assert received == [(m.data, m.encoding) for m in selected]


def test_sigkill_leaves_a_file_readable_up_to_about_the_last_second(router, tmp_path):
    recorder, out = _start_recorder(tmp_path, router, "killed.mcap")
    with ZenohBus(BusConfig(mode="client", connect=[router])) as bus:
        key = bus.keys.link("gesturer")
        probe = bus.subscribe(key)
        _wait_for_recorder(bus)
        # A steady 500 Hz stream, five times a live session's busiest key: a flood would measure
        # the recorder's throughput (a bench's job), and the router drops what a slow
        # subscriber cannot take, which says nothing about what a SIGKILL loses.
        period_s = 0.002
        published_at = []
        start = time.monotonic()
        seq = 0
        while time.monotonic() - start < 5.0:
            bus.publish(key, _message(seq))
            published_at.append(time.time_ns())
            seq += 1
            next_at = start + seq * period_s
            while (left_s := next_at - time.monotonic()) > 0:
                probe.get(timeout_s=left_s)
        recorder.kill()
        killed_ns = time.time_ns()
    recorder.stop()
    recording = read_recording(out)
    assert not recording.complete
    assert recording.messages, recording.error
    last_ns = recording.messages[-1].log_time_ns
    # The recorder finishes a chunk at least every 0.5 s of wall time (--flush-period-s); on a
    # loaded machine its loop falls behind by more (measured: 1.54 s lost with two busy loops
    # on the two cores), so the bound leaves room for that: 3 s, still only the last chunks.
    assert killed_ns - last_ns < 3.0e9, f"lost {(killed_ns - last_ns) / 1e9:.2f} s"
    # Everything published more than those 3 s before the kill is in the file, in order.
    settled = sum(stamp_ns < killed_ns - 3.0e9 for stamp_ns in published_at)
    recorded_seqs = [decode_seq(m.data) for m in recording.messages]
    assert recorded_seqs == sorted(recorded_seqs)
    assert set(range(settled)) <= set(recorded_seqs), f"{settled - len(set(range(settled)) & set(recorded_seqs))} lost"
