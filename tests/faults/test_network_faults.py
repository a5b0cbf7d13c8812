"""Issue 18, item 5 (network): the agents talk to the router through a network namespace with
added delay and packet loss (tests/faults/netfaults.py: a veth pair, iptables random drops on
its end, a userspace relay that delays every byte; this kernel has no netem). A whole pick-up
with its dialogue still ends with a typed result within its bound, and every process lives.

Skipped, with the reason, where namespaces or iptables are unavailable (not root, no
``ip netns``, no iptables' statistic match)."""

from __future__ import annotations

import os

import pytest

from anchoring.processes import free_tcp_port
from anchoring.session import TaskOutcome

from .live_session import LiveSession
from .netfaults import DelayRelay, Namespace, unavailable

pytestmark = pytest.mark.process

DELAY_S = 0.1  # each way, added by the relay
LOSS = 0.15  # of the packets in, and of those out of, the agents' namespace
TASK_BOUND_S = 240.0  # the pick-up with its dialogue; on loopback about 10-30 s (tests/faults/test_session_faults.py)


@pytest.fixture(scope="module")
def lossy_session(tmp_path_factory):
    reason = unavailable()
    if reason is not None:
        pytest.skip(reason)
    net = 200 + os.getpid() % 50
    namespace = Namespace(f"anc-faults-{os.getpid()}", net)
    relay = None
    live = None
    try:
        namespace.create()
        namespace.lose(LOSS)
        router_port = free_tcp_port()
        relay = DelayRelay((namespace.host_ip, free_tcp_port()), ("127.0.0.1", router_port), DELAY_S)
        live = LiveSession(
            tmp_path_factory.mktemp("network-faults"),
            connect=f"tcp/{namespace.host_ip}:{relay.listen[1]}",
            port=router_port,
            wrap=namespace.exec_prefix(),
            lease_ms=None,  # Zenoh's 10 s: a 1 s lease would end sessions on a lossy link
        )
        yield live.start(), namespace, relay
    finally:
        if live is not None:
            live.stop()
        if relay is not None:
            relay.close()
        namespace.close()


def test_a_pick_up_through_delay_and_loss_ends_typed_within_its_bound(lossy_session):
    live, namespace, relay = lossy_session
    outcome, took_s = live.run_task("t-net-1", "car", TASK_BOUND_S)
    dropped = namespace.dropped_packets()
    print(
        f"{DELAY_S * 1000:.0f} ms each way, {LOSS:.0%} loss ({dropped} packets dropped, "
        f"{relay.connections} relayed connections): {outcome} in {took_s:.1f} s"
    )
    assert relay.connections >= 2, "the agents did not go through the relay"
    assert dropped > 0, "no packet was dropped: the loss rules did not apply"
    assert isinstance(outcome, TaskOutcome), outcome
    assert outcome.success or outcome.reason, outcome
    assert not live.dead()
