"""The live view: a Foxglove WebSocket server that a real client reads as Foxglove does.

In process: the bridge's channels, schemas, times and payloads as a client of the Foxglove
WebSocket protocol sees them, and bad clients. As processes: `anchoring demo --view` during a
whole session, a client that subscribes and decodes, and bad clients that do not disturb it.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from websockets.exceptions import ConnectionClosed

from protocol.codec import decode, encode
from protocol.foxglove_jsonschema import foxglove_problem
from protocol.keys import Keys
from protocol.messages import LINK_MODELS, Clock, Header, PleasePoint, ShowReply, ShowRequest
from protocol.messages.foxglove import Log, Time
from recordings.view import FoxgloveBridge
from recordings.view_client import FoxgloveClient, MessageData, ServerTime

KEYS = Keys()


def _clock(tick: int) -> Clock:
    return Clock(
        header=Header(sender="world", seq=tick, stamp_ns=tick * 50_000_000),
        tick=tick,
        sim_time_ns=tick * 50_000_000,
        tick_period_ns=50_000_000,
    )


def _log(text: str) -> Log:
    return Log(timestamp=Time.from_ns(1), level=2, message=text, name="observer")


def _feed(bridge: FoxgloveBridge, key: str, message) -> None:
    payload, encoding = encode(message)
    assert bridge.feed(key, payload, encoding)


def _until(client: FoxgloveClient, condition, timeout_s: float = 10.0) -> list:
    """Frames until ``condition(frames)`` holds (fails at the deadline)."""
    frames = []
    deadline = time.monotonic() + timeout_s
    while not condition(frames):
        assert time.monotonic() < deadline, frames[-5:]
        frame = client.receive(0.2)
        if frame is not None:
            frames.append(frame)
    return frames


def _fed_until_received(bridge, client: FoxgloveClient, key: str, message) -> MessageData:
    """Feed ``message`` until the client gets it: the protocol does not acknowledge a
    subscription, so the first feeds may come before the server has it."""
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        _feed(bridge, key, message)
        frame = client.receive(0.1)
        while frame is not None:
            if isinstance(frame, MessageData):
                return frame
            frame = client.receive(0.05)
    raise AssertionError(f"{key}: nothing received")


@pytest.fixture
def bridge():
    with FoxgloveBridge(port=0) as served:
        yield served


def test_a_client_sees_every_channel_with_a_schema_foxglove_loads_and_decodes_messages(bridge):
    _feed(bridge, KEYS.clock(), _clock(0))
    _feed(bridge, KEYS.log("observer"), _log("before"))
    with FoxgloveClient(f"ws://127.0.0.1:{bridge.port}") as client:
        assert client.wait_for_channels(lambda channels: len(channels) == 2, 10.0)
        assert client.server_info["capabilities"] == ["time"]
        by_topic = {c["topic"]: c for c in client.channels.values()}
        assert set(by_topic) == {KEYS.clock(), KEYS.log("observer")}
        for channel in by_topic.values():
            assert (channel["encoding"], channel["schemaEncoding"]) == ("json", "jsonschema")
            assert foxglove_problem(json.loads(channel["schema"]), channel["schemaName"]) is None
        assert by_topic[KEYS.log("observer")]["schemaName"] == "foxglove.Log"
        client.subscribe(c["id"] for c in by_topic.values())
        _fed_until_received(bridge, client, KEYS.clock(), _clock(0))  # the subscription is in effect
        # a new key after the client connected is advertised to it, with its family's other schemas
        _feed(
            bridge,
            KEYS.link("gesturer"),
            ShowRequest(header=Header(sender="observer", seq=0, stamp_ns=0), symbol="car"),
        )
        assert client.wait_for_channels(lambda channels: len(channels) == 2 + len(LINK_MODELS), 10.0)
        sent = []
        for tick in (1, 2, 3):
            _feed(bridge, KEYS.clock(), _clock(tick))
            message = _log(f"tick {tick}")
            _feed(bridge, KEYS.log("observer"), message)
            sent.append(message)
        frames = _until(
            client,
            lambda f: (
                sum(isinstance(x, MessageData) for x in f) >= 6 and sum(isinstance(x, ServerTime) for x in f) >= 3
            ),
        )
    data = [f for f in frames if isinstance(f, MessageData)]
    logs = [d for d in data if client.channels[d.channel_id]["topic"] == KEYS.log("observer")]
    assert [decode(d.payload, "application/json;foxglove.Log") for d in logs] == sent
    assert [d.log_time_ns for d in logs] == [50_000_000, 100_000_000, 150_000_000]  # the world's clock
    assert [f.time_ns for f in frames if isinstance(f, ServerTime)][-3:] == [50_000_000, 100_000_000, 150_000_000]


def test_what_has_no_known_schema_is_not_bridged_and_each_schema_of_a_key_has_its_channel(bridge):
    assert not bridge.feed(KEYS.link("gesturer"), b"not json", "application/json;anchoring.ShowRequest")
    assert not bridge.feed(KEYS.link("gesturer"), b"{}", "application/json;anchoring.Nothing")
    assert not bridge.feed(KEYS.link("gesturer"), b"{}", None)
    header = Header(sender="gesturer", conversation_id="c", seq=0, stamp_ns=0)
    _feed(bridge, KEYS.link("observer"), ShowReply(header=header, symbol="car", accepted=True))
    with FoxgloveClient(f"ws://127.0.0.1:{bridge.port}") as client:
        # every message a link key may carry has its channel from the first message on
        assert client.wait_for_channels(lambda channels: len(channels) == len(LINK_MODELS), 10.0)
        topics = {c["topic"]: c["schemaName"] for c in client.channels.values()}
        assert topics[KEYS.link("observer")] == "anchoring.ShowRequest"  # the family's first
        assert topics[f"{KEYS.link('observer')}#anchoring.ShowReply"] == "anchoring.ShowReply"
        # an agent's presence prepares its link and task keys before their first message
        bridge.prepare_agent("gesturer")
        count = len(LINK_MODELS) * 2 + 3 * 2
        assert client.wait_for_channels(lambda channels: len(channels) == count, 10.0)
        ids = {c["topic"]: i for i, c in client.channels.items()}
        client.subscribe([ids[f"{KEYS.link('gesturer')}#anchoring.PleasePoint"]])
        please = PleasePoint(header=header, round=1, attempt=1)
        data = _fed_until_received(bridge, client, KEYS.link("gesturer"), please)
    assert decode(data.payload, "application/json;anchoring.PleasePoint") == please
    assert bridge.stats.not_bridged == 3 and bridge.stats.bridged >= 2


def test_bad_clients_are_answered_or_dropped_and_a_good_one_is_served(bridge):
    _feed(bridge, KEYS.clock(), _clock(0))
    good = FoxgloveClient(f"ws://127.0.0.1:{bridge.port}")
    assert good.wait_for_channels(lambda channels: len(channels) == 1, 10.0)
    (clock_id,) = good.channels
    with FoxgloveClient(f"ws://127.0.0.1:{bridge.port}") as bad:
        assert bad.wait_for_channels(lambda channels: len(channels) == 1, 10.0)
        bad.subscribe([123_456, clock_id])
        bad.send_raw(b"\x67garbage")
        bad.send_raw("{not json")
        bad.send_raw(json.dumps({"op": "subscribe", "subscriptions": "nope"}))
        statuses = _until(bad, lambda f: sum(isinstance(x, dict) and x.get("op") == "status" for x in f) >= 3)
        messages = [s["message"] for s in statuses if isinstance(s, dict) and s.get("op") == "status"]
        assert any("Unknown channel ID: 123456" in m for m in messages), messages
        assert any("Invalid message" in m for m in messages), messages
    with FoxgloveClient(f"ws://127.0.0.1:{bridge.port}") as gone:  # disconnects mid-stream, abruptly
        assert gone.wait_for_channels(lambda channels: len(channels) == 1, 10.0)
        gone.subscribe([clock_id])
        for tick in range(1, 200):
            _feed(bridge, KEYS.clock(), _clock(tick))
        gone.ws.socket.close()
    good.subscribe([clock_id])
    _until(good, lambda f: any(isinstance(x, ServerTime) and x.time_ns == 199 * 50_000_000 for x in f))
    _feed(bridge, KEYS.clock(), _clock(200))
    frames = _until(good, lambda f: any(isinstance(x, MessageData) for x in f))
    (data,) = [f for f in frames if isinstance(f, MessageData)]
    assert decode(data.payload, "application/json;anchoring.Clock") == _clock(200)
    good.close()


# -- during a whole session ----------------------------------------------------------------------


@pytest.mark.process
@pytest.mark.slow
def test_a_client_of_demo_view_decodes_the_session_and_bad_clients_do_not_disturb_it(tmp_path):
    log_path = tmp_path / "demo.log"
    summary_path = tmp_path / "summary.json"
    command = [sys.executable, "-m", "anchoring.cli", "demo", "--view", "--view-port", "0", "--no-analysis"]
    with open(log_path, "wb") as log:
        demo = subprocess.Popen(
            [*command, "--out", str(tmp_path / "out"), "--summary-json", str(summary_path)],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    try:
        deadline = time.monotonic() + 120.0
        while not (found := re.search(r"live view: (ws://\S+)", log_path.read_text())):
            assert demo.poll() is None and time.monotonic() < deadline, log_path.read_text()[-3000:]
            time.sleep(0.05)
        url = found.group(1)
        wanted = {KEYS.clock(), KEYS.world_tf(), KEYS.world_scene(), KEYS.link("gesturer")}
        with FoxgloveClient(url) as client, FoxgloveClient(url) as bad:
            bad.send_raw(b"\x01\x02garbage")
            bad.subscribe([987_654])
            subscribed: set[int] = set()
            heard: dict[str, int] = {}  # key (a topic without its #schema) -> messages decoded
            deadline = time.monotonic() + 120.0
            while not wanted <= set(heard):
                assert time.monotonic() < deadline, (heard, client.statuses)
                new = {i for i, c in client.channels.items() if c["topic"].split("#")[0] in wanted} - subscribed
                if new:  # subscribe to a channel as soon as it is advertised, as a Foxglove panel does
                    client.subscribe(new)
                    bad.subscribe(new)
                    subscribed |= new
                try:
                    frame = client.receive(0.2)
                except ConnectionClosed as closed:
                    topics = sorted(c["topic"] for c in client.channels.values())
                    raise AssertionError(f"the view closed before {wanted - set(heard)}: {heard} {topics}") from closed
                if isinstance(frame, MessageData):
                    channel = client.channels[frame.channel_id]
                    message = decode(frame.payload, f"application/json;{channel['schemaName']}")
                    assert channel["schemaName"] == message.SCHEMA_NAME
                    key = channel["topic"].split("#")[0]
                    heard[key] = heard.get(key, 0) + 1
            bad.ws.socket.close()  # gone mid-stream
            problems = {
                c["topic"]: foxglove_problem(json.loads(c["schema"]), c["schemaName"]) for c in client.channels.values()
            }
        assert demo.wait(timeout=300) == 0, log_path.read_text()[-3000:]
    finally:
        if demo.poll() is None:
            demo.kill()
            demo.wait()
    assert len(problems) > 10 and not any(problems.values()), problems
    summary = json.loads(summary_path.read_text())
    assert summary["success"] and summary["view"] == url and summary["exit_codes"]["view"] == 0


def test_replay_view_serves_a_recording_with_its_timing_without_a_bus(bridge):
    import threading

    from recordings.reader import read_recording
    from recordings.replay import replay

    recording = read_recording(Path(__file__).resolve().parents[1] / "data" / "golden.mcap")
    stop = threading.Event()
    with FoxgloveClient(f"ws://127.0.0.1:{bridge.port}") as client:
        player = threading.Thread(target=replay, args=(recording.messages, None, stop), kwargs={"view": bridge})
        player.start()
        try:
            assert client.wait_for_channels(lambda c: KEYS.clock() in {x["topic"] for x in c.values()}, 10.0)
            client.subscribe([i for i, c in client.channels.items() if c["topic"] == KEYS.clock()])
            # the recording's first clock is at simulation time 0, which a fast subscriber
            # receives too: wait for a later one, where 0 (unset) and the clock's time differ
            frames = _until(client, lambda f: any(_clock_after_start(x) for x in f))
        finally:
            stop.set()
            player.join()
    data = next(f for f in frames if _clock_after_start(f))
    clock = decode(data.payload, "application/json;anchoring.Clock")
    assert data.log_time_ns == clock.sim_time_ns > 0  # simulation time, from the recorded clock


def _clock_after_start(frame) -> bool:
    if not isinstance(frame, MessageData):
        return False
    return decode(frame.payload, "application/json;anchoring.Clock").sim_time_ns > 0


def test_view_commands_say_what_is_wrong_in_one_line(tmp_path, bridge):
    golden = str(Path(__file__).resolve().parents[1] / "data" / "golden.mcap")
    lonely = subprocess.run(
        [sys.executable, "-m", "anchoring.cli", "replay", golden, "--no-bus"], capture_output=True, text=True
    )
    assert lonely.returncode == 2 and "--no-bus without --view" in lonely.stderr
    taken = subprocess.run(
        [sys.executable, "-m", "anchoring.cli", "replay", golden, "--view", "--no-bus", "--port", str(bridge.port)],
        capture_output=True,
        text=True,
    )
    assert taken.returncode == 1 and f"cannot serve on 127.0.0.1:{bridge.port}" in taken.stderr, taken.stderr
