"""MemoryBus semantics: the same contract the Zenoh bus keeps, testable in one process."""

import threading

from protocol.bus import Inbox
from protocol.codec import DecodeError
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import AgentInfo, Header, InfoRequest, ProtocolError, ShowRequest

H = Header(sender="observer", conversation_id="c1", seq=1, stamp_ns=0)


def test_pub_sub_across_buses_with_wildcards():
    net = MemoryNetwork()
    observer, gesturer = MemoryBus(net), MemoryBus(net)
    sub = gesturer.subscribe(gesturer.keys.link_all())
    observer.publish(observer.keys.link("gesturer"), ShowRequest(header=H, symbol="car"))
    observer.publish(observer.keys.clock(), ShowRequest(header=H, symbol="mug"))  # not matched
    (sample,) = sub.drain()
    assert sample.key == "anchoring/link/gesturer"
    assert sample.decode("link") == ShowRequest(header=H, symbol="car")


def test_bounded_inbox_drops_oldest_and_counts():
    inbox: Inbox[int] = Inbox(3)
    for i in range(5):
        inbox.put(i)
    assert inbox.drain() == [2, 3, 4]
    assert (inbox.dropped, inbox.received) == (2, 5)


def test_latest_wins_subscription():
    bus = MemoryBus()
    sub = bus.subscribe(bus.keys.ips_all(), capacity=1)
    for seq in range(10):
        bus.publish_raw(bus.keys.ips("gesturer"), str(seq).encode(), None)
    assert [s.payload for s in sub.drain()] == [b"9"]


def test_malformed_sample_is_delivered_and_decodes_to_typed_error():
    bus = MemoryBus()
    sub = bus.subscribe(bus.keys.link_all())
    bus.publish_raw(bus.keys.link("gesturer"), b"{not json", "application/json;anchoring.ShowRequest")
    (sample,) = sub.drain()
    try:
        sample.decode("link")
    except DecodeError as error:
        assert error.code == "not_json"
    else:
        raise AssertionError("expected DecodeError")


def test_request_reply_served_from_another_thread():
    net = MemoryNetwork()
    client, server_bus = MemoryBus(net), MemoryBus(net)
    server = server_bus.serve(server_bus.keys.info("gesturer"))

    def serve_one():
        request = server.get(timeout_s=5.0)
        with request:
            assert isinstance(request.decode("info"), InfoRequest)
            request.reply(
                AgentInfo(
                    header=H.model_copy(update={"sender": "gesturer"}),
                    agent_id="gesturer",
                    role="gesturer",
                    protocol_version=1,
                    supported_versions=[1],
                )
            )

    thread = threading.Thread(target=serve_one)
    thread.start()
    (reply,) = client.request(client.keys.info("gesturer"), InfoRequest(header=H), timeout_s=5.0)
    thread.join()
    assert reply.ok and reply.message.agent_id == "gesturer"


def test_request_times_out_when_nobody_finishes():
    net = MemoryNetwork()
    client, server_bus = MemoryBus(net), MemoryBus(net)
    server_bus.serve(server_bus.keys.info("gesturer"))  # never answered
    assert client.request(client.keys.info("gesturer"), None, timeout_s=0.05) == []
    assert client.request(client.keys.info("nobody"), None, timeout_s=5.0) == []  # no server: at once


def test_error_reply_is_not_ok():
    net = MemoryNetwork()
    client, server_bus = MemoryBus(net), MemoryBus(net)
    server = server_bus.serve(server_bus.keys.camera("observer"))

    def refuse():
        with server.get(timeout_s=5.0) as request:
            request.reply(ProtocolError(header=H, code="unknown_agent", detail="no such robot"))

    thread = threading.Thread(target=refuse)
    thread.start()
    (reply,) = client.request(client.keys.camera("observer"), None, timeout_s=5.0)
    thread.join()
    assert not reply.ok and reply.message.code == "unknown_agent"


def test_presence_history_appear_and_loss_on_kill():
    net = MemoryNetwork()
    gesturer, watcher_bus = MemoryBus(net), MemoryBus(net)
    gesturer.declare_presence("gesturer")
    watcher = watcher_bus.watch_presence(watcher_bus.keys.presence_all())
    (present,) = watcher.drain()
    assert (present.agent_id, present.alive) == ("gesturer", True)
    gesturer.kill()
    (gone,) = watcher.drain()
    assert (gone.agent_id, gone.alive) == ("gesturer", False)


def test_doorbell_wakes_a_waiting_node():
    net = MemoryNetwork()
    node, other = MemoryBus(net), MemoryBus(net)
    sub = node.subscribe(node.keys.link("gesturer"))
    seen = node.doorbell.rings
    thread = threading.Thread(
        target=lambda: other.publish(other.keys.link("gesturer"), ShowRequest(header=H, symbol="car"))
    )
    thread.start()
    node.wait_for_input(5.0, seen)
    thread.join()
    assert len(sub.drain()) == 1
