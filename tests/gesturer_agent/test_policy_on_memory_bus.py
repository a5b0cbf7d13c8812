"""The policy behind a thin bus driver on MemoryBus, with a scripted observer on its own bus.

The driver is what a node shell does around the pure core (drain inbox, decode, step,
publish with the node's own sequence numbers), minus the world: world intents are answered
by the scripted world of harness.py in simulation time. Single-threaded, so deterministic.
"""

from __future__ import annotations

import itertools

from agents.gesturer.policy_types import Intent, LinkReceived, PeerLost, Phase, SendLink
from protocol.codec import DecodeError, encode
from protocol.keys import Keys
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import (
    ConversationEnd,
    Header,
    Message,
    ObservationResult,
    PleasePoint,
    ShowRequest,
)
from tests.gesturer_agent.harness import GA, OA, Harness

KEYS = Keys()


class BusDriver(Harness):
    """Harness whose link I/O goes over a Bus; ``decode_errors`` counts bad inputs (P-7.1)."""

    def __init__(self, bus: MemoryBus) -> None:
        super().__init__()
        self.bus = bus
        self.link = bus.subscribe(KEYS.link(GA))
        self.presence = bus.watch_presence(KEYS.presence_all())
        self.token = bus.declare_presence(GA)
        self.seq = itertools.count()
        self.decode_errors = 0

    def _execute(self, intent: Intent) -> None:
        if isinstance(intent, SendLink):
            message = intent.stamped(next(self.seq))
            self.sent.append((intent.receiver_id, message))
            self.bus.publish(KEYS.link(intent.receiver_id), message)
        else:
            super()._execute(intent)

    def pump(self) -> None:
        for received in self.link.drain():
            try:
                message = received.decode("link")
            except DecodeError:
                self.decode_errors += 1
                continue
            self.feed(LinkReceived(message))
        for event in self.presence.drain():
            if not event.alive and event.agent_id:
                self.feed(PeerLost(event.agent_id))

    def run(self, seconds: float, tick_s: float = 0.1) -> None:
        for _ in range(round(seconds / tick_s)):
            self.pump()
            self.advance(tick_s)
        self.pump()


class ScriptedObserver:
    def __init__(self, network: MemoryNetwork, agent_id: str = OA) -> None:
        self.bus = MemoryBus(network)
        self.agent_id = agent_id
        self.inbox = self.bus.subscribe(KEYS.link(agent_id))
        self.token = self.bus.declare_presence(agent_id)
        self.seq = itertools.count()
        self.received: list[Message] = []

    def send(self, driver: BusDriver, cls: type[Message], conversation_id: str = "c1", **fields) -> Message:
        header = Header(
            sender=self.agent_id, conversation_id=conversation_id, seq=next(self.seq), stamp_ns=driver.now_ns
        )
        message = cls(header=header, **fields)
        self.bus.publish(KEYS.link(GA), message)
        return message

    def take(self) -> list[str]:
        messages = [r.decode("link") for r in self.inbox.drain()]
        self.received.extend(messages)
        return [m.kind for m in messages]


def setup() -> tuple[BusDriver, ScriptedObserver]:
    network = MemoryNetwork()
    return BusDriver(MemoryBus(network)), ScriptedObserver(network)


def test_happy_path_over_the_bus():
    ga, oa = setup()
    oa.send(ga, ShowRequest, symbol="car")
    ga.run(20.0)
    assert oa.take() == ["ShowReply", "ReadyToPoint"]
    oa.send(ga, PleasePoint, round=1, attempt=1)
    ga.run(15.0)
    assert oa.take() == ["GestureStart", "PointingDone"]
    oa.send(ga, ObservationResult, round=1, attempt=1, success=True)
    oa.send(ga, ConversationEnd, symbol="car", outcome="anchored")
    ga.run(1.0)
    assert ga.state.phase is Phase.IDLE and oa.take() == []
    seqs = [m.header.seq for m in oa.received]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)  # the node's counter (P-2.2)


def test_duplicate_sample_and_garbage_over_the_bus():
    ga, oa = setup()
    oa.send(ga, ShowRequest, symbol="car")
    ga.run(20.0)
    oa.take()
    please = oa.send(ga, PleasePoint, round=1, attempt=1)
    payload, encoding = encode(please)
    oa.bus.publish_raw(KEYS.link(GA), payload, encoding)  # the same sample again
    oa.bus.publish_raw(KEYS.link(GA), b"{not json", None)
    ga.run(15.0)
    assert oa.take() == ["GestureStart", "PointingDone"]
    assert ga.decode_errors == 1 and ga.state.phase is Phase.READY


def test_observer_crash_mid_gesture_over_the_bus_p5_13():
    ga, oa = setup()
    oa.send(ga, ShowRequest, symbol="car")
    ga.run(20.0)
    oa.send(ga, PleasePoint, round=1, attempt=1)
    ga.run(2.5)
    assert ga.state.phase is Phase.HOLDING
    oa.take()
    sent = len(ga.sent)
    oa.bus.kill()
    ga.run(5.0)
    assert ga.state.phase is Phase.IDLE and not ga.state.arm_out
    assert len(ga.sent) == sent  # nothing was sent to the lost observer
    # a second observer is served at once
    other = ScriptedObserver(ga.bus.network, "observer2")
    other.send(ga, ShowRequest, symbol="cup", conversation_id="o2-1")
    ga.run(20.0)
    assert other.take() == ["ShowReply", "ReadyToPoint"]
