"""The operator's watch (P-3.2, P-3.4): a lost world or observer ends it at once with a reason,
and its task ids are its own (issue 18, findings 5 and 6). On a MemoryBus, no processes."""

import pytest

from anchoring.session import Operator, PeerGone
from protocol.memory_bus import MemoryBus, MemoryNetwork


def _deployment():
    net = MemoryNetwork()
    world, observer, gesturer, operator_bus = (MemoryBus(net) for _ in range(4))
    tokens = {
        "world": world.declare_presence("world", world.keys.world_presence()),
        "observer": observer.declare_presence("observer"),
        "gesturer": gesturer.declare_presence("gesturer"),
    }
    return tokens, Operator(operator_bus, lambda _text: None, list)


@pytest.mark.parametrize("lost", ["world", "observer"])
def test_a_lost_peer_ends_the_operator_with_a_reason(lost):
    tokens, operator = _deployment()
    operator.wait_for_agents(["gesturer", "observer"], 5.0)
    operator.pump()  # all there: nothing raised
    tokens[lost].close()
    with pytest.raises(PeerGone, match="world is gone" if lost == "world" else "observer is gone"):
        operator.pump()
    operator.close()


def test_an_agent_the_operator_does_not_wait_for_may_come_and_go():
    tokens, operator = _deployment()
    operator.wait_for_agents(["observer"], 5.0)
    tokens["gesturer"].close()
    operator.pump()
    operator.close()


def test_task_ids_carry_the_operators_prefix(monkeypatch):
    from types import SimpleNamespace

    from anchoring.session import TaskOutcome

    operator = Operator(MemoryBus(MemoryNetwork()), lambda _text: None, list, task_prefix="op1a2b3c4d")
    sent: list[str] = []

    def run_task(observer_id, task_id, symbol, timeout_s, action="pick_up", at_m=None):
        sent.append(task_id)
        return TaskOutcome(symbol, True, True, 1, 1, 1.0, True, symbol, "")

    monkeypatch.setattr(operator, "run_task", run_task)
    pick = SimpleNamespace(action="pick_up", symbol="car")
    scenario = SimpleNamespace(tasks=[pick, pick], observer=SimpleNamespace(agent_id="observer"), seed=0)
    operator.run_scenario_tasks(scenario)
    assert sent == ["op1a2b3c4d-1", "op1a2b3c4d-2"]
    operator.close()
