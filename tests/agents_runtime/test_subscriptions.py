"""P-1.6 and P-1.10: an agent subscribes to its own keys only, one subscription per key
expression, none that could carry ground truth, so a router's access control can allow it
exactly those (issue 18). Checked on the real nodes, opened on a bus that records what they ask."""

from __future__ import annotations

import zenoh

from agents.observer.anchor_store import AnchorStore
from agents.observer.node import ObserverNode
from agents.observer.settings import ObserverSettings
from protocol.memory_bus import MemoryBus, MemoryNetwork
from tests.described import gesturer_scene


class RecordingBus(MemoryBus):
    """A MemoryBus that remembers every key expression it was asked to subscribe to."""

    def __init__(self) -> None:
        super().__init__(MemoryNetwork())
        self.asked: list[str] = []

    def subscribe(self, key_expr: str, capacity: int = 1024):
        self.asked.append(key_expr)
        return super().subscribe(key_expr, capacity)


def _check(asked: list[str], me: str, peers: tuple[str, ...]) -> None:
    keys = MemoryBus().keys
    allowed = {keys.clock(), keys.ips_all(), keys.state_all(me), keys.link(me), keys.task(me)}
    allowed |= {keys.ips(agent) for agent in (me, *peers)}
    assert set(asked) <= allowed, sorted(set(asked) - allowed)
    assert {keys.clock(), keys.state_all(me), keys.link(me), keys.task(me)} <= set(asked)
    truth = [zenoh.KeyExpr(keys.truth_state()), zenoh.KeyExpr(keys.truth_events())]
    assert not [e for e in asked if any(zenoh.KeyExpr(e).intersects(t) for t in truth)]


def test_the_gesturer_subscribes_to_its_own_keys_only():
    from agents.gesturer.node import GesturerNode
    from agents.gesturer.perception.model import load_models
    from agents.gesturer.settings import GesturerSettings
    from tests.described import gesturer_body

    settings = GesturerSettings()
    models = load_models(settings.model_dir)
    bus = RecordingBus()
    node = GesturerNode(bus, settings.policy_config(frozenset(models), gesturer_body()), models, gesturer_scene())
    node.open()
    try:
        _check(bus.asked, "gesturer", ("observer",))
    finally:
        node.close()


def test_the_observer_subscribes_to_its_own_keys_only(tmp_path):
    from tests.observer_node.harness import resources

    bus = RecordingBus()
    store = AnchorStore.open(tmp_path / "anchors.json", "observer")
    node = ObserverNode(bus, ObserverSettings(), store, resources())
    node.open()
    try:
        _check(bus.asked, "observer", ("gesturer",))
    finally:
        node.close()
