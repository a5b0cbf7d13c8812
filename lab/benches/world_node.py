"""Real-time factor of the world node at --rate max.

Both robots shuttle back and forth (commands go straight to the core, as an agent's would
take effect), no agents in the lockstep, no camera traffic; the node publishes its clock,
positioning poses, truth and state messages as in a real run, and a listener subscribed to
every key (as the recorder is) receives them.

- ``rtf_node``: on an in-process MemoryBus.
- ``rtf_node_zenoh``: over real Zenoh on loopback: the node's session in peer mode listening
  on a free port, the listener's session connected to it (one process, two sessions).
"""

from __future__ import annotations

import socket
import time

from lab.benches.world import keep_moving
from protocol.bus import Bus
from protocol.memory_bus import MemoryBus, MemoryNetwork
from world_sim.node import NodeSettings, WorldNode
from world_sim.scenario import Scenario
from world_sim.sim import World


def _measure(scenario: Scenario, sim_seconds: float, bus: Bus, listener: Bus) -> float:
    with World.from_scenario(scenario) as world:
        tap = listener.subscribe(listener.keys.everything(), capacity=100_000)
        node = WorldNode(world, bus, NodeSettings(rate=None, lockstep_enabled=False))
        node.open()
        ids = dict.fromkeys(world.agent_ids, 0)
        ticks = int(sim_seconds * 1e9 / world.tick_ns)
        start = time.perf_counter()
        for _ in range(ticks):
            keep_moving(world, ids)
            node.poll(0.0)
            tap.drain()
        wall = time.perf_counter() - start
        node.close()
        tap.close()
        return node.counters["ticks"] * world.tick_ns / 1e9 / wall


def rtf_node(scenario: Scenario, sim_seconds: float) -> float:
    network = MemoryNetwork()
    with MemoryBus(network) as bus, MemoryBus(network) as listener:
        return _measure(scenario, sim_seconds, bus, listener)


def rtf_node_zenoh(scenario: Scenario, sim_seconds: float) -> float:
    from protocol.bus_config import BusConfig
    from protocol.zenoh_bus import ZenohBus

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    endpoint = f"tcp/127.0.0.1:{port}"
    with (
        ZenohBus(BusConfig(mode="peer", listen=[endpoint], connect=[])) as bus,
        ZenohBus(BusConfig(mode="client", connect=[endpoint])) as listener,
    ):
        _wait_until_connected(bus, listener)
        return _measure(scenario, sim_seconds, bus, listener)


def _wait_until_connected(bus: Bus, listener: Bus, timeout_s: float = 10.0) -> None:
    """Publish a probe until the listener hears it, so no measured message is lost to setup."""
    probe = listener.subscribe(listener.keys.bench("world-probe"))
    deadline = time.monotonic() + timeout_s
    while probe.get(0.05) is None:
        if time.monotonic() > deadline:
            raise TimeoutError("the benchmark's Zenoh sessions did not connect")
        bus.publish_raw(bus.keys.bench("world-probe"), b"probe", None)
    probe.close()
