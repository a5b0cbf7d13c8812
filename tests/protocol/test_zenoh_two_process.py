"""ZenohBus between OS processes on loopback, through an `anchoring router` process."""

import sys
import time
from pathlib import Path

import pytest

from anchoring.processes import ManagedProcess, start_router
from protocol.bus_config import BusConfig
from protocol.messages import AgentInfo, Header, ProtocolError, ShowRequest
from protocol.zenoh_bus import ZenohBus

pytestmark = pytest.mark.process
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def router(tmp_path):
    process, endpoint = start_router(tmp_path)
    yield endpoint
    process.stop()


@pytest.fixture
def peer(router, tmp_path):
    process = ManagedProcess(
        "peer", [sys.executable, "-m", "tests.protocol.peer_process", router], tmp_path / "peer.log", cwd=REPO
    )
    process.wait_for_output("peer ready", 30.0)
    yield process
    process.stop()


def _wait_presence(watcher, alive: bool, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        event = watcher.get(timeout_s=0.05)
        if event is not None and event.agent_id == "peer" and event.alive == alive:
            return event
    raise TimeoutError(f"no presence event alive={alive} within {timeout_s} s")


def test_pub_sub_request_reply_and_liveliness_loss(router, peer):
    with ZenohBus(BusConfig(mode="client", connect=[router])) as bus:
        watcher = bus.watch_presence(bus.keys.presence_all())
        _wait_presence(watcher, alive=True, timeout_s=10.0)
        replies = bus.subscribe(bus.keys.link("tester"))

        # pub/sub: a message goes over and comes back decoded, unchanged
        message = ShowRequest(header=Header(sender="tester", conversation_id="c1", seq=1, stamp_ns=7), symbol="car")
        deadline = time.monotonic() + 10.0
        echoed = None
        while echoed is None and time.monotonic() < deadline:  # until routes are in place
            bus.publish(bus.keys.link("peer"), message)
            sample = replies.get(timeout_s=0.2)
            echoed = sample.decode("link") if sample else None
        assert echoed == message

        # malformed input: the peer answers with a typed error and keeps running
        bus.publish_raw(bus.keys.link("peer"), b"{oops", "application/json;anchoring.ShowRequest")
        error = replies.get(timeout_s=10.0).decode("link")
        assert isinstance(error, ProtocolError) and error.code == "not_json"
        assert peer.alive()

        # request/reply
        (reply,) = bus.request(bus.keys.info("peer"), None, timeout_s=10.0)
        assert reply.ok and isinstance(reply.message, AgentInfo) and reply.message.agent_id == "peer"

        # a server that never answers: the request ends at its timeout, empty
        start = time.monotonic()
        assert bus.request(bus.keys.info("silent"), None, timeout_s=0.5) == []
        assert time.monotonic() - start < 5.0

        # SIGKILL: the liveliness loss is seen within 2 s
        peer.kill()
        killed_at = time.monotonic()
        _wait_presence(watcher, alive=False, timeout_s=2.0)
        assert time.monotonic() - killed_at < 2.0


def test_subscriptions_on_separate_keys_keep_one_senders_order(router):
    """P-4.11: a command and the acknowledgement published after it arrive in that order,
    though each key has its own Zenoh subscriber (direct callbacks, protocol/zenoh_bus.py): an
    agent needs no subscriber wider than its own keys (P-1.6). With zenoh-python's default
    indirect callbacks about a fifth of such pairs arrived the other way round."""
    from protocol.bus import poll_until
    from protocol.messages import FollowPath, TickAck

    pairs = 3000
    with (
        ZenohBus(BusConfig(mode="client", connect=[router])) as receiver,
        ZenohBus(BusConfig(mode="client", connect=[router])) as sender,
    ):
        keys = receiver.keys
        commands = receiver.subscribe(keys.cmd_path("observer"), capacity=2 * pairs)
        acks = receiver.subscribe(keys.lockstep("observer"), capacity=2 * pairs)
        probe = FollowPath(
            header=Header(sender="observer", seq=0, stamp_ns=0),
            command_id=0,
            waypoints=[],
            linear_speed_m_s=0.5,
            angular_speed_rad_s=1.0,
        )
        assert poll_until(lambda: sender.publish(keys.cmd_path("observer"), probe) or commands.drain(), 10.0)
        for i in range(1, pairs + 1):
            header = Header(sender="observer", seq=2 * i, stamp_ns=i)
            sender.publish(keys.cmd_path("observer"), probe.model_copy(update={"header": header, "command_id": i}))
            sender.publish(keys.lockstep("observer"), TickAck(header=header, tick=i, wake_seen=0))
        taken: list = []

        def take() -> bool:
            # probes still in flight from the route check are not part of the test
            taken.extend(s for s in commands.drain() if s.decode("cmd").command_id > 0)
            taken.extend(acks.drain())
            return len(taken) >= 2 * pairs

        assert poll_until(take, 30.0)
        order = [s.key for s in sorted(taken, key=lambda s: s.arrival)]
        assert all(s.arrival > 0 for s in taken)
        assert order == [keys.cmd_path("observer"), keys.lockstep("observer")] * pairs
