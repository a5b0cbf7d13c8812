"""Test helpers: a world node on a MemoryBus thread, and a scripted lockstep agent."""

from __future__ import annotations

import sys
import threading
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

from protocol.bus import Bus
from protocol.codec import encode
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import Clock, FollowPath, IdleUntil, PositioningPose, TickAck
from protocol.messages.base import Header
from world_sim.node import NodeSettings, WorldNode
from world_sim.sim import World

STOP_WITHIN_S = 20.0
"""Wall seconds a node thread has to stop once its flag is set and its bus woken."""
STOP_LATE_S = 40.0
"""More wall seconds for one that did not (a warning with where it was), before the test fails."""


def join_stopped(thread: threading.Thread) -> None:
    """Join a node thread whose stop flag is set: within STOP_WITHIN_S, or a warning saying where
    it was then and STOP_LATE_S more, or an AssertionError with that stack. (A node thread once
    missed 20 s in CI on an idle 2-core machine, not reproduced since: the stack says why.)"""
    thread.join(STOP_WITHIN_S)
    if not thread.is_alive():
        return
    frame = sys._current_frames().get(thread.ident or -1)
    where = "".join(traceback.format_stack(frame)) if frame is not None else "(no frame)"
    thread.join(STOP_LATE_S)
    late = f"{thread.name} took over {STOP_WITHIN_S:g} s to stop; it was at:\n{where}"
    assert not thread.is_alive(), late.replace("took over", "did not stop within")
    warnings.warn(late, stacklevel=2)


class NodeThread:
    """A WorldNode serving on its own MemoryBus in a background thread; stop() joins it."""

    def __init__(self, scenario, settings: NodeSettings, network: MemoryNetwork | None = None, seed=None):
        self.network = network or MemoryNetwork()
        self.world = World.from_scenario(scenario, seed)
        self.bus = MemoryBus(self.network)
        self.node = WorldNode(self.world, self.bus, settings, epoch="00000000000000e1")  # runs compared byte for byte
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        try:
            self.node.run(self._stop)
        except BaseException as error:  # noqa: BLE001 - surfaced by stop()
            self._error = error

    def start(self) -> NodeThread:
        self.node.open()
        self._thread.start()
        return self

    def client(self) -> MemoryBus:
        return MemoryBus(self.network)

    def stop(self) -> None:
        self._stop.set()
        self.bus.doorbell.wake()
        self._thread.join(10.0)
        assert not self._thread.is_alive(), "world node thread did not stop"
        self.node.close()
        self.world.close()
        if self._error is not None:
            raise self._error

    def __enter__(self) -> NodeThread:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def header(sender: str, seq: int = 0, stamp_ns: int = 0) -> Header:
    return Header(sender=sender, seq=seq, stamp_ns=stamp_ns)


@dataclass
class ScriptedAgent:
    """A lockstep participant: at each tick it records what it sees, runs its script, and
    (after ``delay_s`` of wall time, to be slow on purpose) acknowledges the tick.

    ``script`` maps a tick to a function(agent, tick) that sends commands. The record is the
    agent's view of simulation time: per tick, its latest positioning pose and the state
    messages it consumed, with the tick it consumed them at.
    """

    bus: Bus
    agent_id: str
    script: dict[int, Callable[[ScriptedAgent, int], None]] = field(default_factory=dict)
    delay_s: float = 0.0
    until_tick: int = 100
    idle_until_ns: int | None = None
    record: list[tuple] = field(default_factory=list)
    seq: int = 0

    def send(self, key: str, message) -> None:
        self.bus.publish(key, message)

    def next_header(self, stamp_ns: int) -> Header:
        self.seq += 1
        return header(self.agent_id, self.seq, stamp_ns)

    def run(self, stop: threading.Event, deadline_s: float = 60.0) -> None:
        keys = self.bus.keys
        token = self.bus.declare_presence(self.agent_id)
        clock_sub = self.bus.subscribe(keys.clock())
        state_sub = self.bus.subscribe(keys.state_all(self.agent_id))
        ips_sub = self.bus.subscribe(keys.ips(self.agent_id), capacity=1)
        lockstep_key = keys.lockstep(self.agent_id)
        wake_seen, tick, stamp_ns = 0, -1, 0
        latest_pose = None
        end = time.monotonic() + deadline_s
        try:
            while not stop.is_set() and time.monotonic() < end:
                seen = self.bus.doorbell.rings
                states = state_sub.drain()
                clocks = [s.decode("clock") for s in clock_sub.drain()]
                for sample in ips_sub.drain():
                    message = sample.decode("ips")
                    assert isinstance(message, PositioningPose)
                    latest_pose = (message.header.stamp_ns, message.pose.x_m, message.pose.y_m, message.pose.yaw_rad)
                wake_seen += len(states)
                for sample in states:
                    message = sample.decode("state")
                    self.record.append(
                        (
                            "state",
                            tick,
                            type(message).__name__,
                            getattr(message, "command_id", None),
                            getattr(message, "status", None),
                        )
                    )
                new_ticks = [c for c in clocks if isinstance(c, Clock) and c.tick > tick]
                if new_ticks:
                    tick, stamp_ns = new_ticks[-1].tick, new_ticks[-1].sim_time_ns
                    self.record.append(("tick", tick, stamp_ns, latest_pose))
                    if tick in self.script:
                        self.script[tick](self, tick)
                    if self.delay_s:
                        time.sleep(self.delay_s)
                    if tick >= self.until_tick:
                        return
                if new_ticks or states or clocks:
                    if self.idle_until_ns is not None and stamp_ns < self.idle_until_ns:
                        msg = IdleUntil(
                            header=self.next_header(stamp_ns),
                            tick=max(tick, 0),
                            until_ns=self.idle_until_ns,
                            wake_seen=wake_seen,
                        )
                    else:
                        msg = TickAck(header=self.next_header(stamp_ns), tick=max(tick, 0), wake_seen=wake_seen)
                    self.bus.publish(lockstep_key, msg)
                self.bus.wait_for_input(0.05, seen)
        finally:
            token.close()
            for sub in (clock_sub, state_sub, ips_sub):
                sub.close()


def follow_path(
    agent: ScriptedAgent, command_id: int, waypoints, linear=0.4, angular=1.0, final_yaw=None, stamp_ns=0, robot=None
):
    """Publish a FollowPath for ``robot`` (default: the agent's own robot)."""
    from protocol.messages.geometry import Point2D

    message = FollowPath(
        header=agent.next_header(stamp_ns),
        command_id=command_id,
        waypoints=[Point2D(x_m=x, y_m=y) for x, y in waypoints],
        final_yaw_rad=final_yaw,
        linear_speed_m_s=linear,
        angular_speed_rad_s=angular,
    )
    agent.send(agent.bus.keys.cmd_path(robot or agent.agent_id), message)


def raw(message) -> bytes:
    return encode(message)[0]
