"""`anchoring bench bus`: round trip and throughput of the Bus + codec against raw Zenoh.

Two OS processes on loopback (this one and a peer spawned from it), Zenoh peer mode, one
session each. Both paths do their work on an application thread, the way nodes must:
- raw: zenoh-python's default FIFO channel, ``recv()`` on the app thread, bytes echoed back;
- bus: Bus.subscribe inbox, decode to the pydantic model, encode it again, publish.
A third number, raw with the echo inside the Zenoh callback, shows the floor of the transport.
Blocks of raw and bus round trips alternate so drift on a shared machine hits both alike, and
the ratio is the median over ``runs`` separate runs of such blocks (issue 19 item 5).

``stages_us`` gives the cost of each stage of the bus's path on its own (medians, this
process): building the message (``validate``), ``encode``, ``publish`` (the Zenoh put through
the Bus), the receiving ``callback`` on Zenoh's thread (copy out, inbox, doorbell), ``queue``
(from the callback's inbox put to the node's thread holding the sample) and ``decode``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import threading
import time

import zenoh

from anchoring.processes import free_tcp_port
from protocol import zenoh_bus
from protocol.bus import Bus
from protocol.bus_config import BusConfig
from protocol.codec import decode, encode
from protocol.messages import Header, PleasePoint, TickAck
from protocol.zenoh_bus import ZenohBus

PEER_ID = "bench-peer"


def _control_message(seq: int, sender: str = "bench") -> PleasePoint:
    return PleasePoint(header=Header(sender=sender, conversation_id="bench", seq=seq, stamp_ns=seq), round=1, attempt=1)


def _percentile_us(samples_ns: list[int], q: float) -> float:
    ordered = sorted(samples_ns)
    index = min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))
    return ordered[index] / 1000.0


def run_peer(connect: str, root: str, stop: threading.Event) -> None:
    """The echoing side (run in the spawned process)."""
    with ZenohBus(BusConfig(mode="peer", connect=[connect], root=root)) as bus:
        keys = bus.keys
        session = bus.session
        raw_pong = session.declare_publisher(keys.bench("raw-pong"))
        raw_ping = session.declare_subscriber(keys.bench("raw-ping"))
        raw_cb_pong = session.declare_publisher(keys.bench("rawcb-pong"))
        session.declare_subscriber(
            keys.bench("rawcb-ping"),
            lambda sample: raw_cb_pong.put(sample.payload.to_bytes(), encoding=sample.encoding),
        )
        bus_ping = bus.subscribe(keys.bench("bus-ping"), capacity=1024)
        flood = bus.subscribe(keys.bench("flood"), capacity=1_000_000)

        def raw_echo() -> None:
            while not stop.is_set():
                try:
                    sample = raw_ping.recv()
                except Exception:  # noqa: BLE001 - the subscriber is gone at shutdown
                    return
                raw_pong.put(sample.payload.to_bytes(), encoding=sample.encoding)

        threading.Thread(target=raw_echo, daemon=True).start()
        token = bus.declare_presence(PEER_ID)
        flood_count = 0
        seen = bus.doorbell.rings
        while not stop.is_set():
            seen = bus.wait_for_input(0.2, seen)
            for sample in bus_ping.drain():
                # decoded and encoded again, as the raw path echoes its bytes
                bus.publish(keys.bench("bus-pong"), sample.decode("link"))
            for sample in flood.drain():
                message = sample.decode()
                if isinstance(message, TickAck):
                    done = TickAck(
                        header=Header(sender=PEER_ID, seq=0, stamp_ns=0),
                        tick=flood_count,
                        wake_seen=flood.inbox.dropped,
                    )
                    bus.publish(keys.bench("flood-done"), done)
                    flood_count = 0
                else:
                    flood_count += 1
        token.close()


def _wait_for_peer(bus: Bus, timeout_s: float) -> None:
    watcher = bus.watch_presence(bus.keys.presence(PEER_ID))
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        event = watcher.get(timeout_s=0.2)
        if event is not None and event.alive:
            watcher.close()
            return
    raise TimeoutError("bench peer did not come up")


def _raw_round_trips(session: zenoh.Session, keys, n: int, callback_echo: bool) -> list[int]:
    prefix = "rawcb" if callback_echo else "raw"
    publisher = session.declare_publisher(keys.bench(f"{prefix}-ping"))
    subscriber = session.declare_subscriber(keys.bench(f"{prefix}-pong"))
    try:
        payload, encoding = encode(_control_message(0))
        zenoh_encoding = zenoh.Encoding(encoding)
        samples = []
        for _ in range(n):
            start = time.perf_counter_ns()
            publisher.put(payload, encoding=zenoh_encoding)
            subscriber.recv()
            samples.append(time.perf_counter_ns() - start)
        return samples
    finally:
        subscriber.undeclare()
        publisher.undeclare()


def _bus_round_trips(bus: Bus, n: int, first_seq: int) -> list[int]:
    subscription = bus.subscribe(bus.keys.bench("bus-pong"), capacity=1024)
    key = bus.keys.bench("bus-ping")
    try:
        samples = []
        for i in range(n):
            start = time.perf_counter_ns()
            bus.publish(key, _control_message(first_seq + i))
            sample = subscription.get(timeout_s=5.0)
            if sample is None:
                raise TimeoutError("bus pong lost")
            sample.decode("link")
            samples.append(time.perf_counter_ns() - start)
        return samples
    finally:
        subscription.close()


def _warm_up(bus: ZenohBus, deadline_s: float) -> None:
    """Until both echo paths answer (routes between the two peers are in place)."""
    deadline = time.monotonic() + deadline_s
    subscription = bus.subscribe(bus.keys.bench("bus-pong"), capacity=1024)
    while time.monotonic() < deadline:
        bus.publish(bus.keys.bench("bus-ping"), _control_message(0))
        if subscription.get(timeout_s=0.1) is not None:
            break
    else:
        raise TimeoutError("bench peer does not answer")
    subscription.close()


def run_bench_bus(
    round_trips: int = 2000, flood_messages: int = 20_000, blocks: int = 4, runs: int = 5
) -> dict[str, object]:
    port = free_tcp_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    root = f"anchoring-bench-{port}"
    with ZenohBus(BusConfig(mode="peer", connect=[], listen=[endpoint], root=root)) as bus:
        peer = subprocess.Popen(
            [sys.executable, "-m", "lab.benches.bus", "--peer", endpoint, root],
            stdin=subprocess.DEVNULL,
        )
        try:
            _wait_for_peer(bus, 20.0)
            _warm_up(bus, 20.0)
            for callback_echo in (False, True):
                _raw_round_trips(bus.session, bus.keys, 200, callback_echo)
            _bus_round_trips(bus, 200, 0)
            raw: list[int] = []
            raw_cb: list[int] = []
            bus_rtt: list[int] = []
            ratios: list[float] = []
            per_block = max(1, round_trips // (blocks * runs))
            for _run in range(runs):
                run_raw: list[int] = []
                run_bus: list[int] = []
                for _block in range(blocks):
                    run_raw += _raw_round_trips(bus.session, bus.keys, per_block, callback_echo=False)
                    run_bus += _bus_round_trips(bus, per_block, len(bus_rtt) + len(run_bus))
                    raw_cb += _raw_round_trips(bus.session, bus.keys, per_block, callback_echo=True)
                ratios.append(_percentile_us(run_bus, 0.5) / _percentile_us(run_raw, 0.5))
                raw += run_raw
                bus_rtt += run_bus
            rate, dropped = _flood(bus, flood_messages)
            stages = _stages(bus)
        finally:
            peer.terminate()
            try:
                peer.wait(timeout=10)
            except subprocess.TimeoutExpired:
                peer.kill()
                peer.wait()
    bus_p50 = _percentile_us(bus_rtt, 0.5)
    raw_p50 = _percentile_us(raw, 0.5)
    return {
        "bus_rtt_p50_us": round(bus_p50, 1),
        "bus_rtt_p99_us": round(_percentile_us(bus_rtt, 0.99), 1),
        "raw_rtt_p50_us": round(raw_p50, 1),
        "raw_rtt_p99_us": round(_percentile_us(raw, 0.99), 1),
        "overhead_ratio": round(statistics.median(ratios), 3),
        "overhead_ratios": [round(r, 3) for r in ratios],
        "overhead_ratio_pooled": round(bus_p50 / raw_p50, 3),
        "stages_us": stages,
        "raw_callback_rtt_p50_us": round(_percentile_us(raw_cb, 0.5), 1),
        "bus_msgs_per_s": round(rate),
        "bus_flood_dropped": dropped,
        "round_trips_each": len(bus_rtt),
        "payload_bytes": len(encode(_control_message(0))[0]),
        "bus_rtt_mean_us": round(statistics.fmean(bus_rtt) / 1000.0, 1),
        "transport": "zenoh peer-to-peer, tcp loopback, two OS processes",
    }


def _median_us(samples_ns: list[int]) -> float:
    return round(statistics.median(samples_ns) / 1000.0, 2)


def _timed(function, n: int) -> list[int]:
    samples = []
    for _ in range(n):
        start = time.perf_counter_ns()
        function()
        samples.append(time.perf_counter_ns() - start)
    return samples


def _stages(bus: ZenohBus, n: int = 2000) -> dict[str, float]:
    """Each stage of the bus's path timed on its own (see the module docstring), medians in us.

    The callback and the queue are timed on real samples from the peer (its echoes of bus-ping)
    with two probes, for this measurement only: one where the callback starts copying the
    sample out (zenoh_bus._received) and one where its inbox put returns."""
    message = _control_message(1)
    payload, encoding = encode(message)
    key = bus.keys.bench("stage")
    result = {
        "validate": _median_us(_timed(lambda: _control_message(1), n)),
        "encode": _median_us(_timed(lambda: encode(message), n)),
        "publish": _median_us(_timed(lambda: bus.publish_raw(key, payload, encoding), n)),
        "decode": _median_us(_timed(lambda: decode(payload, encoding, "link"), n)),
    }
    subscription = bus.subscribe(bus.keys.bench("bus-pong"), capacity=1024)
    inbox = subscription.inbox
    put, received = inbox.put, zenoh_bus._received
    entered: list[int] = []
    returned: list[int] = []

    def noted_received(sample, arrival):
        entered.append(time.perf_counter_ns())
        return received(sample, arrival)

    def noted_put(item) -> None:
        put(item)
        returned.append(time.perf_counter_ns())

    callback: list[int] = []
    queue: list[int] = []
    inbox.put = noted_put  # type: ignore[method-assign]
    zenoh_bus._received = noted_received
    try:
        for seq in range(n // 4):
            bus.publish(bus.keys.bench("bus-ping"), _control_message(seq))
            sample = subscription.get(timeout_s=5.0)
            taken = time.perf_counter_ns()
            if sample is None or not returned:
                raise TimeoutError("bus pong lost")
            callback.append(returned[-1] - entered[-1])
            queue.append(taken - returned[-1])
    finally:
        zenoh_bus._received = received
        subscription.close()
    result["callback"] = _median_us(callback)
    result["queue"] = _median_us(queue)
    return result


def _flood(bus: ZenohBus, n: int) -> tuple[float, int]:
    """One-way: ``n`` small messages as fast as possible; the peer decodes and counts them."""
    done = bus.subscribe(bus.keys.bench("flood-done"), capacity=16)
    key = bus.keys.bench("flood")
    messages = [_control_message(i) for i in range(n)]
    start = time.perf_counter()
    for message in messages:
        bus.publish(key, message)
    bus.publish(key, TickAck(header=Header(sender="bench", seq=n, stamp_ns=0), tick=n, wake_seen=0))
    sample = done.get(timeout_s=60.0)
    elapsed = time.perf_counter() - start
    done.close()
    if sample is None:
        raise TimeoutError("flood not acknowledged")
    report = sample.decode()
    assert isinstance(report, TickAck)
    return report.tick / elapsed, report.wake_seen


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--peer":
        from protocol.shutdown import stop_on_signals

        run_peer(sys.argv[2], sys.argv[3], stop_on_signals())
    else:
        print("usage: python -m lab.benches.bus --peer ENDPOINT ROOT", file=sys.stderr)
        sys.exit(2)
