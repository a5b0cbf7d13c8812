"""AgentShell on a MemoryBus: headers, presence, info, wake counting, lockstep messages, errors."""

import threading

from agents.runtime.shell import AgentShell
from protocol.codec import DecodeError
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import AgentInfo, Clock, Header, IdleUntil, ProtocolError, ShowRequest, TickAck


def _world_clock(bus, tick):
    bus.publish(
        bus.keys.clock(),
        Clock(
            header=Header(sender="world", seq=tick, stamp_ns=tick * 50_000_000),
            tick=tick,
            sim_time_ns=tick * 50_000_000,
            tick_period_ns=50_000_000,
        ),
    )


def test_headers_count_up_and_carry_sim_time():
    net = MemoryNetwork()
    world, agent_bus = MemoryBus(net), MemoryBus(net)
    shell = AgentShell(agent_bus, "gesturer", "gesturer")
    shell.open()
    _world_clock(world, 3)
    assert shell.update_clock() and shell.tick == 3
    first, second = shell.header("c1"), shell.header("c1")
    assert (first.seq, second.seq) == (0, 1)
    assert first.stamp_ns == 150_000_000 and first.conversation_id == "c1"
    assert not shell.update_clock()  # nothing new
    _world_clock(world, 3)
    assert shell.update_clock() and shell.tick == 3  # a re-sent tick is answered again (P-4.10)


def test_presence_and_info():
    net = MemoryNetwork()
    agent_bus, client = MemoryBus(net), MemoryBus(net)
    shell = AgentShell(agent_bus, "gesturer", "gesturer", symbols=lambda: ["mug", "car"])
    watcher = client.watch_presence(client.keys.presence_all())
    shell.open()
    assert [e.agent_id for e in watcher.drain()] == ["gesturer"]
    thread = threading.Thread(
        target=lambda: client_replies.extend(client.request(client.keys.info("gesturer"), None, 5.0))
    )
    client_replies: list = []
    thread.start()
    while thread.is_alive():
        shell.serve_info(busy=False)
        thread.join(0.01)
    (reply,) = client_replies
    assert isinstance(reply.message, AgentInfo) and reply.message.symbols == ["car", "mug"]
    shell.close()
    assert [e.alive for e in watcher.drain()] == [False]


def test_wake_messages_are_counted_and_reported_in_acks():
    net = MemoryNetwork()
    world, observer, agent_bus = MemoryBus(net), MemoryBus(net), MemoryBus(net)
    shell = AgentShell(agent_bus, "gesturer", "gesturer", wake_keys={"link": agent_bus.keys.link("gesturer")})
    shell.open()
    acks = world.subscribe(world.keys.lockstep_all())
    _world_clock(world, 1)
    shell.update_clock()
    request = ShowRequest(header=Header(sender="observer", conversation_id="c1", seq=0, stamp_ns=0), symbol="car")
    observer.publish(observer.keys.link("gesturer"), request)
    observer.publish_raw(observer.keys.link("gesturer"), b"junk", None)  # malformed counts too (P-4.4)
    assert len(shell.take("link")) == 2
    shell.ack()
    shell.idle_until(None)
    ack, idle = [s.decode("lockstep") for s in acks.drain()]
    assert isinstance(ack, TickAck) and (ack.tick, ack.wake_seen) == (1, 2)
    assert isinstance(idle, IdleUntil) and (idle.until_ns, idle.wake_seen) == (None, 2)


def test_bad_link_input_is_answered_with_a_typed_error_but_errors_are_not():
    net = MemoryNetwork()
    agent_bus, peer = MemoryBus(net), MemoryBus(net)
    shell = AgentShell(agent_bus, "gesturer", "gesturer")
    shell.open()
    inbox = peer.subscribe(peer.keys.link("observer"))
    sample_error = DecodeError("invalid", "bad symbol", "symbol", "anchoring.ShowRequest", seq=7)
    shell.reply_error(_received(), sample_error, "observer")
    (error,) = [s.decode("link") for s in inbox.drain()]
    assert isinstance(error, ProtocolError) and (error.code, error.field_path) == ("invalid", "symbol")
    assert (error.in_reply_to_schema, error.in_reply_to_seq) == ("anchoring.ShowRequest", 7)  # P-7.2
    shell.reply_error(_received(), DecodeError("invalid", "x", "", ProtocolError.SCHEMA_NAME), "observer")
    assert inbox.drain() == []  # P-7.3


def _received():
    from protocol.bus import Received

    return Received("anchoring/link/gesturer", b"", None, 0)


def _clock(tick, sender="world", epoch="00000000000000aa", period_ns=50_000_000, sim_time_ns=None):
    return Clock(
        header=Header(sender=sender, conversation_id=epoch, seq=tick, stamp_ns=tick * period_ns),
        tick=tick,
        sim_time_ns=tick * period_ns if sim_time_ns is None else sim_time_ns,
        tick_period_ns=period_ns,
    )


def test_the_clock_is_taken_from_the_world_only_and_never_jumps(capsys):
    """P-4.16: a forged Clock (another sender, a jump past the limit, a changed period, an
    inconsistent time, a new epoch while the world is still there) is refused and counted."""
    net = MemoryNetwork()
    world, forger, agent_bus = MemoryBus(net), MemoryBus(net), MemoryBus(net)
    token = world.declare_presence("world", world.keys.world_presence())
    shell = AgentShell(agent_bus, "gesturer", "gesturer")
    shell.open()
    world.publish(world.keys.clock(), _clock(3))
    assert shell.update_clock() and (shell.tick, shell.epoch) == (3, "00000000000000aa")
    for forged in (
        _clock(4, sender="observer"),
        _clock(20_000_000_000),  # the probe's tick 2e10: 31 years ahead
        _clock(5, period_ns=10_000_000),
        _clock(6, sim_time_ns=1),
        _clock(0, epoch="00000000000000bb"),
    ):
        forger.publish(forger.keys.clock(), forged)
        assert not shell.update_clock() and shell.tick == 3, forged
    refused = {k: v for k, v in shell.counters.items() if k.startswith("bad_input.clock_")}
    assert refused == {f"bad_input.clock_{k}": 1 for k in ("sender", "jump", "period", "inconsistent", "epoch")}
    world.publish(world.keys.clock(), _clock(4))
    assert shell.update_clock() and shell.tick == 4  # the world's own next tick still counts
    assert not shell.world_lost()
    token.close()  # the world is gone; a restarted one is a new epoch from tick 0
    assert shell.world_lost() and not shell.world_lost()  # once per loss
    world.publish(world.keys.clock(), _clock(0, epoch="00000000000000bb"))
    assert shell.update_clock() and (shell.tick, shell.epoch) == (0, "00000000000000bb")


def test_after_the_world_s_token_went_nothing_is_due_until_its_next_clock():
    """P-4.17: a loss of the world's token (a router restarted or paused) leaves the agent with
    the old tick while the world may run on; held input is due again (and world_back says so,
    once) only with a Clock that arrived after the loss, not one that was already in."""
    net = MemoryNetwork()
    world, agent_bus = MemoryBus(net), MemoryBus(net)
    token = world.declare_presence("world", world.keys.world_presence())
    shell = AgentShell(agent_bus, "gesturer", "gesturer")
    shell.open()
    assert shell.release_ns == -1  # before the first Clock (P-4.12)
    world.publish(world.keys.clock(), _clock(3))
    assert shell.update_clock() and shell.release_ns == shell.now_ns == 150_000_000
    assert not shell.world_back()
    world.publish(world.keys.clock(), _clock(4))  # in before the loss, taken after it
    token.close()
    assert shell.update_clock() and shell.tick == 4
    assert shell.world_lost() and shell.clock_stale and shell.release_ns == -1 and not shell.world_back()
    token = world.declare_presence("world", world.keys.world_presence())
    assert not shell.update_clock() and shell.release_ns == -1  # back, but its clock not yet heard
    world.publish(world.keys.clock(), _clock(2000))  # it ran on meanwhile
    assert shell.update_clock() and shell.release_ns == shell.now_ns == 100_000_000_000
    assert shell.world_back() and not shell.world_back()  # once per loss
    assert not shell.world_lost()
