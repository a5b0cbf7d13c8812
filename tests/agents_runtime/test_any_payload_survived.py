"""No payload on any key raises out of a receiver (P-7.1, issue 18 item 1).

Each receiver (the gesturer node, the observer node, the world node, the recorder's writer) is
opened on a MemoryBus; every key it subscribes to and every queryable it serves is found on the
network (so a key added later is covered without touching this test), and hypothesis sends each
of them payloads of every shape: random bytes, deep nesting (1000 ``[`` killed both agents once),
JSON of any form, documents with a header and a kind, and good messages with one field
replaced, under every encoding. After each example the receiver handles its inbox, which must
not raise; the world, which catches a handler's error to survive it, must count none.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agents.observer.anchor_store import AnchorStore
from agents.observer.node import ObserverNode
from agents.observer.settings import ObserverSettings
from protocol.bus import Received, poll_until
from protocol.codec import encode
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import MESSAGE_MODELS, Clock, Header, ShowRequest, TaskRequest
from tests.described import gesturer_scene

DEEP = [b"[" * 1000, b'{"header": ' + b"[" * 1000, b'{"header": {"sender": ' + b"{" * 5000, b'{"a":' * 5000]
ENCODINGS = [None, "", "text/plain", "application/json;", *(f"application/json;{name}" for name in MESSAGE_MODELS)]
LAST_NS = 2**62
CLOCK_PERIOD_NS = 2**31
CLOCK_TICK = LAST_NS // CLOCK_PERIOD_NS
"""The test's Clock: everything stamped up to it is due at once."""
KINDS = [name.removeprefix("anchoring.") for name in MESSAGE_MODELS]

_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3),
    max_leaves=10,
)
_header = st.fixed_dictionaries(
    {},
    optional={
        "sender": st.sampled_from(["gesturer", "observer", "world", "x"]) | st.text(max_size=6) | _json,
        "seq": st.integers(min_value=-1, max_value=2**70) | _json,
        # up to the test's Clock: a stamp beyond it is held for its tick (agents/runtime/ticks.py) and
        # only given up on after seconds of wall time, which would make this test slow, not wiser
        "stamp_ns": st.integers(min_value=-5, max_value=LAST_NS) | st.floats() | st.text(max_size=4) | st.none(),
        "conversation_id": st.text(max_size=6),
        "protocol_version": st.sampled_from([1, 2, 99]) | _json,
    },
)
_document = st.fixed_dictionaries(
    {"header": _header}, optional={"kind": st.sampled_from(KINDS) | _json, "symbol": _json, "task_id": _json}
)
_GOOD = [
    ShowRequest(header=Header(sender="observer", seq=1, stamp_ns=0), symbol="car"),
    TaskRequest(header=Header(sender="operator", seq=1, stamp_ns=0), task_id="t1", action="pick_up", symbol="car"),
]


def _mutated(good: int, field: str, value: object) -> bytes:
    document = json.loads(encode(_GOOD[good])[0])
    document[field] = value
    return json.dumps(document).encode()


PAYLOADS = st.one_of(
    st.binary(max_size=200),
    st.sampled_from(DEEP),
    _json.map(lambda value: json.dumps(value).encode()),
    _document.map(lambda value: json.dumps(value).encode()),
    st.builds(_mutated, st.integers(0, len(_GOOD) - 1), st.sampled_from(["header", "kind", "symbol"]), _json),
)


def _concrete(key_expr: str) -> str:
    """A key the expression matches: every wildcard chunk becomes ``x``."""
    return "/".join("x" if chunk in ("*", "**") else chunk for chunk in key_expr.split("/"))


class Target:
    """A receiver on ``network`` and the keys it reads: ``drive`` handles its inbox once."""

    def __init__(self, network: MemoryNetwork, drive: Callable[[], None], known: tuple[set[int], set[int]]) -> None:
        self.drive = drive
        self.topics = sorted({_concrete(e) for h, (e, _) in network.subscribers.items() if h not in known[0]})
        self.services = sorted({_concrete(e) for h, (e, _) in network.servers.items() if h not in known[1]})


def _known(network: MemoryNetwork) -> tuple[set[int], set[int]]:
    return set(network.subscribers), set(network.servers)


def _barrage(target: Target, tester: MemoryBus, pool: ThreadPoolExecutor, payload: bytes, encoding: str | None) -> None:
    for key in target.topics:
        tester.publish_raw(key, payload, encoding)
    pending: list[Future] = [pool.submit(tester.request_raw, key, payload, encoding, 5.0) for key in target.services]
    target.drive()
    assert poll_until(lambda: (target.drive(), all(f.done() for f in pending))[1], 10.0), "a request went unanswered"
    for future in pending:
        future.result()


def _run(target: Target, tester: MemoryBus) -> None:
    assert target.topics, "the receiver subscribes to nothing?"
    with ThreadPoolExecutor(4) as pool:

        @settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
        @given(PAYLOADS, st.sampled_from(ENCODINGS))
        def survives(payload: bytes, encoding: str | None) -> None:
            _barrage(target, tester, pool, payload, encoding)

        survives()
        for payload in DEEP:  # the cases that once killed both agents, always
            for encoding in (None, "application/json;anchoring.ShowRequest"):
                _barrage(target, tester, pool, payload, encoding)


def _clock(tester: MemoryBus) -> None:
    """A Clock far ahead, so that everything stamped before it is handled at once (its time is
    tick x period, as P-4.16 requires)."""
    tester.publish(
        tester.keys.clock(),
        Clock(
            header=Header(sender="world", seq=1, stamp_ns=0),
            tick=CLOCK_TICK,
            sim_time_ns=CLOCK_TICK * CLOCK_PERIOD_NS,
            tick_period_ns=CLOCK_PERIOD_NS,
        ),
    )


@pytest.fixture
def network() -> Iterator[tuple[MemoryNetwork, MemoryBus]]:
    network = MemoryNetwork()
    tester = MemoryBus(network)
    yield network, tester
    tester.close()


def test_the_gesturer_survives_any_payload_on_any_key(network):
    from agents.gesturer.node import GesturerNode
    from agents.gesturer.perception.model import load_models
    from agents.gesturer.settings import GesturerSettings
    from tests.described import gesturer_body

    network, tester = network
    settings_ = GesturerSettings()
    models = load_models(settings_.model_dir)
    known = _known(network)
    node = GesturerNode(
        MemoryBus(network), settings_.policy_config(frozenset(models), gesturer_body()), models, gesturer_scene()
    )
    node.open()
    try:
        _clock(tester)
        node.poll()  # the Clock taken before the barrage: the clock key gets bad payloads too
        assert node.shell.tick == CLOCK_TICK
        _run(Target(network, node.poll, known), tester)
    finally:
        node.close()


def test_the_observer_survives_any_payload_on_any_key(network, tmp_path):
    from tests.observer_node.harness import resources

    network, tester = network
    known = _known(network)
    store = AnchorStore.open(tmp_path / "anchors.json", "observer")
    node = ObserverNode(MemoryBus(network), ObserverSettings(), store, resources())
    node.open()
    try:
        _clock(tester)
        node.poll()  # the Clock taken before the barrage: the clock key gets bad payloads too
        assert node.shell.tick == CLOCK_TICK
        _run(Target(network, node.poll, known), tester)
    finally:
        node.close()


def test_the_world_survives_any_payload_on_any_key(network):
    from tests.described import demo_scenario
    from world_sim.node import NodeSettings, WorldNode
    from world_sim.sim import World

    network, tester = network
    known = _known(network)
    world = World.from_scenario(demo_scenario())
    node = WorldNode(world, MemoryBus(network), NodeSettings(wait_for=frozenset({"gesturer", "observer"})))
    node.open()
    try:
        _run(Target(network, node.handle_inputs, known), tester)
        assert node.counters.get("internal_errors", 0) == 0
    finally:
        node.close()
        world.close()


def test_the_recorder_writes_any_payload_on_any_key(tmp_path):
    from recordings.session_writer import SessionWriter

    keys = MemoryBus().keys
    topics = [keys.link("gesturer"), keys.task("observer"), keys.clock(), keys.state_all("observer"), keys.log("x")]
    writer = SessionWriter.create(tmp_path / "session.mcap")
    lock = threading.Lock()

    @settings(max_examples=60, deadline=None)
    @given(PAYLOADS, st.sampled_from(ENCODINGS), st.sampled_from(topics))
    def writes(payload: bytes, encoding: str | None, key_expr: str) -> None:
        with lock:
            writer.write(Received(_concrete(key_expr), payload, encoding, 1))

    try:
        writes()
        for payload in DEEP:
            writer.write(Received(keys.link("gesturer"), payload, "application/json;anchoring.ShowRequest", 1))
    finally:
        writer.close()
    assert writer.stats.messages >= len(DEEP)
