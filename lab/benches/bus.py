"""`anchoring bench bus`: round trip and throughput of the Bus + codec against raw Zenoh.

Two OS processes on loopback (this one and a peer spawned from it), Zenoh peer mode, one
session each. Both paths do their work on an application thread, the way nodes must:
- raw: zenoh-python's default FIFO channel, ``recv()`` on the app thread, bytes echoed back;
- bus: Bus.subscribe inbox, decode to the pydantic model, encode it again, publish.
``overhead_ratio`` is bus against raw. Two more raw numbers: raw with the echo inside the
Zenoh callback (the floor of the transport), and raw as a raw zenoh-python user writes the
Bus's round trip (``overhead_ratio_vs_raw_json``: a JSON document built, dumped and parsed by
the standard library on both sides, no schema: what the Bus adds over doing the same job by
hand, where ``overhead_ratio`` also counts the JSON work itself). ``cpu_us_per_round_trip`` is
this process's CPU time (all its threads, Zenoh's included) per round trip of each path: on a
loaded machine a round trip's wall time grows with the CPU it needs, and this does not.
Blocks of raw and bus round trips alternate so drift on a shared machine hits both alike, and
the ratio is the median over ``runs`` separate runs of such blocks (issue 19 item 5).

The floor: ``rawcodec`` is raw zenoh-python doing the Bus's whole job by hand with no Bus (the
message built and encoded by protocol.codec, decoded with its schema and the link family's
checks and encoded again by the peer, decoded here; the bytes echo's FIFO channels).
``overhead_ratio_floor`` (rawcodec over the bytes echo) is what that job costs by itself, so no
bus that validates what arrives and sends the same JSON gets ``overhead_ratio`` under it, and
``overhead_ratio_vs_raw_codec`` (the Bus over rawcodec) is what the Bus's own machinery
(doorbell, inboxes, Received) adds. On the 2-core machine of issue 19 the floor was 1.5-1.6 in
CPU per round trip and 1.55-2.76 in wall time (at a load of 8-12), above the goal of 1.3: the
job's Python is about 13 us a round trip in a loop (building the message 3.5, encode 1.4 and
decode 3.2 us on each side, against the echo's 1-2 us), and a round trip's wall time grows
several times that. Not because the application thread holds the CPU that long: spinning for
the job's time (``rawspin``) costs little. The job's code runs cold between waits
(``job_us_sender_between_waits``, the sender's part timed inside the rawcodec round trips,
is several times ``job_us_per_side``'s, timed in a loop), which is also why the standard
library's JSON (``overhead_ratio_vs_raw_json``) costs as much as the codec. See
docs/experiments.md, "The bus against raw Zenoh".

``rawspin`` is the bytes echo with the job's Python time and none of its work: each side spins
a pure-Python loop for as long as its part of the job takes it, measured in its own process
before the runs (here: build, encode and decode; the peer: decode and encode), then echoes the
bytes. ``overhead_ratio_spin_floor`` (rawspin over the bytes echo) is then what spending that
CPU time on the application thread costs a round trip by itself, whatever the work is: no
implementation of the job in Python on these threads gets under it.

``stages_us`` gives the cost of each stage of the bus's path on its own (medians, this
process): building the message (``validate``), ``encode``, ``publish`` (the Zenoh put through
the Bus), the receiving ``callback`` on Zenoh's thread (the post to the doorbell), ``queue``
(from that post to the node's thread holding the sample: the wake-up, and the copy out of the
zenoh.Sample into its inbox) and ``decode``.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import zenoh

from anchoring.processes import free_tcp_port
from protocol.bus import Bus, Doorbell
from protocol.bus_config import BusConfig
from protocol.codec import decode, encode
from protocol.messages import Header, PleasePoint, TickAck
from protocol.zenoh_bus import ZenohBus

PEER_ID = "bench-peer"

RATIOS_COMPARE = {
    "overhead_ratio": (
        "Bus round trip (pydantic model published, decoded and encoded again by the peer's node"
        " thread, decoded here) p50 over raw zenoh-python's bytes echo (FIFO channel, recv on an"
        " app thread, no JSON) p50; median of the runs. The issue's own baseline (its 1.97), goal 1.3"
    ),
    "overhead_ratio_vs_raw_json": (
        "the same Bus round trip p50 over raw zenoh-python doing that job by hand (a JSON document"
        " built and dumped, parsed and dumped back by the peer, parsed here; stdlib json, no schema)"
        " p50; median of the runs: what the Bus adds over the same work without it"
    ),
    "overhead_ratio_floor": (
        "raw zenoh-python doing the Bus's whole job by hand, no Bus (the message built and encoded by"
        " protocol.codec, decoded with its schema and the link family's checks and encoded again by the"
        " peer, decoded here; the same FIFO channels as the bytes echo) p50 over the bytes echo p50;"
        " median of the runs: the floor of overhead_ratio for any bus that does the Bus's job"
    ),
    "overhead_ratio_spin_floor": (
        "raw zenoh-python's bytes echo with each side first spinning a pure-Python loop for as long as"
        " its part of the Bus's job takes it (measured in its process: build, encode and decode here,"
        " decode and encode in the peer) p50 over the bytes echo p50; median of the runs: what the job's"
        " CPU time alone costs, whatever the code"
    ),
    "overhead_ratio_vs_raw_codec": (
        "the Bus round trip p50 over that by-hand round trip p50; median of the runs: what the Bus's"
        " own machinery (doorbell, inboxes, Received) adds to the job it does"
    ),
}
"""What each ratio in the JSON compares (the JSON carries it as ``ratios_compare``)."""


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
        raw_cb_pong = session.declare_publisher(keys.bench("rawcb-pong"))
        session.declare_subscriber(
            keys.bench("rawcb-ping"),
            lambda sample: raw_cb_pong.put(sample.payload.to_bytes(), encoding=sample.encoding),
        )
        bus_ping = bus.subscribe(keys.bench("bus-ping"), capacity=1024)
        flood = bus.subscribe(keys.bench("flood"), capacity=1_000_000)

        def bytes_back(sample: zenoh.Sample) -> tuple[bytes, zenoh.Encoding]:
            return sample.payload.to_bytes(), sample.encoding

        def json_back(sample: zenoh.Sample) -> tuple[bytes, zenoh.Encoding]:
            document = json.loads(sample.payload.to_bytes())
            return json.dumps(document, separators=(",", ":")).encode(), sample.encoding

        codec_encodings: dict[str, zenoh.Encoding] = {}

        def codec_back(sample: zenoh.Sample) -> tuple[bytes, zenoh.Encoding]:
            payload, encoding = encode(decode(sample.payload.to_bytes(), str(sample.encoding), "link"))
            return payload, codec_encodings.get(encoding) or codec_encodings.setdefault(
                encoding, zenoh.Encoding(encoding)
            )

        payload, encoding = encode(_control_message(0))
        peer_job_ns = _job_ns(lambda: encode(decode(payload, encoding, "link")))

        def spin_back(sample: zenoh.Sample) -> tuple[bytes, zenoh.Encoding]:
            _spin(peer_job_ns)
            return sample.payload.to_bytes(), sample.encoding

        for prefix, back in (
            ("raw", bytes_back),
            ("rawjson", json_back),
            ("rawcodec", codec_back),
            ("rawspin", spin_back),
        ):
            _start_echo(session, keys, prefix, back, stop)
        threading.Thread(target=_serve_one_way, args=(bus, stop), daemon=True).start()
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


def _start_echo(
    session: zenoh.Session,
    keys,
    prefix: str,
    back: Callable[[zenoh.Sample], tuple[bytes, zenoh.Encoding]],
    stop: threading.Event,
) -> None:
    """A thread answering each sample on ``{prefix}-ping`` (FIFO channel, ``recv()`` on it)
    with what ``back`` makes of it, on ``{prefix}-pong``, until ``stop`` or shutdown."""
    pong = session.declare_publisher(keys.bench(f"{prefix}-pong"))
    ping = session.declare_subscriber(keys.bench(f"{prefix}-ping"))

    def echo() -> None:
        while not stop.is_set():
            try:
                sample = ping.recv()
            except Exception:  # noqa: BLE001 - the subscriber is gone at shutdown
                return
            payload, encoding = back(sample)
            pong.put(payload, encoding=encoding)

    threading.Thread(target=echo, daemon=True).start()


def _wait_for_peer(bus: Bus, timeout_s: float) -> None:
    watcher = bus.watch_presence(bus.keys.presence(PEER_ID))
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        event = watcher.get(timeout_s=0.2)
        if event is not None and event.alive:
            watcher.close()
            return
    raise TimeoutError("bench peer did not come up")


def _spin(duration_ns: int) -> None:
    """Hold the application thread's CPU (and the GIL) for ``duration_ns`` in Python bytecode."""
    end = time.perf_counter_ns() + duration_ns
    while time.perf_counter_ns() < end:
        pass


def _job_ns(job: Callable[[], object], n: int = 2000) -> int:
    """The median time of ``job`` in this process (ns), after a warm-up."""
    for _ in range(200):
        job()
    return int(statistics.median(_timed(job, n)))


def _raw_round_trips(
    session: zenoh.Session,
    keys,
    n: int,
    prefix: str,
    spin_ns: int = 0,
    job_in_round_trip_ns: list[int] | None = None,
) -> list[int]:
    """``n`` round trips of raw zenoh-python, FIFO channel, ``recv()`` on this thread: ``raw``
    sends fixed bytes the peer echoes as they are (the transport's floor, beside ``rawcb``
    whose echo runs in Zenoh's callback); ``rawjson`` is what a raw zenoh-python user writes
    for the Bus's round trip: a JSON document built and dumped per message, parsed by the
    peer and dumped back, parsed here (the standard library's json; no schema); ``rawcodec``
    does the Bus's whole job by hand, with no Bus: the message built and encoded by the codec,
    decoded (schema-validated, the link family's checks) and encoded again by the peer,
    decoded here, over the same FIFO channels (the floor of any bus that does that job)."""
    publisher = session.declare_publisher(keys.bench(f"{prefix}-ping"))
    subscriber = session.declare_subscriber(keys.bench(f"{prefix}-pong"))
    try:
        payload, encoding = encode(_control_message(0))
        zenoh_encoding = zenoh.Encoding(encoding)
        samples = []
        for seq in range(n):
            start = time.perf_counter_ns()
            if prefix == "rawjson":
                publisher.put(_json_control_message(seq), encoding=zenoh_encoding)
                json.loads(subscriber.recv().payload.to_bytes())
            elif prefix == "rawspin":
                _spin(spin_ns)
                publisher.put(payload, encoding=zenoh_encoding)
                subscriber.recv()
            elif prefix == "rawcodec":
                built = encode(_control_message(seq))[0]
                job_started = time.perf_counter_ns()
                publisher.put(built, encoding=zenoh_encoding)
                reply = subscriber.recv()
                decoding = time.perf_counter_ns()
                decode(reply.payload.to_bytes(), str(reply.encoding), "link")
                if job_in_round_trip_ns is not None:  # this side's job, as it runs between waits
                    job_in_round_trip_ns.append(job_started - start + time.perf_counter_ns() - decoding)
            else:
                publisher.put(payload, encoding=zenoh_encoding)
                subscriber.recv()
            samples.append(time.perf_counter_ns() - start)
        return samples
    finally:
        subscriber.undeclare()
        publisher.undeclare()


def _json_control_message(seq: int) -> bytes:
    """The bytes of _control_message(seq), as a raw user builds them (same size, same fields)."""
    header = {"sender": "bench", "conversation_id": "bench", "seq": seq, "stamp_ns": seq, "protocol_version": 1}
    document = {"header": header, "kind": "PleasePoint", "round": 1, "attempt": 1}
    return json.dumps(document, separators=(",", ":")).encode()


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
            payload, encoding = encode(_control_message(0))
            job_ns = _job_ns(lambda: decode(encode(_control_message(1))[0], encoding, "link"))
            peer_job_ns = _job_ns(lambda: encode(decode(payload, encoding, "link")))  # as the peer times its own
            for prefix in ("raw", "rawjson", "rawcodec", "rawcb", "rawspin"):
                _raw_round_trips(bus.session, bus.keys, 200, prefix, job_ns)
            _bus_round_trips(bus, 200, 0)
            raw: list[int] = []
            raw_json: list[int] = []
            raw_codec: list[int] = []
            raw_cb: list[int] = []
            bus_rtt: list[int] = []
            ratios: list[float] = []
            json_ratios: list[float] = []
            floor_ratios: list[float] = []
            codec_ratios: list[float] = []
            spin_ratios: list[float] = []
            raw_spin: list[int] = []
            job_between_waits: list[int] = []
            per_block = max(1, round_trips // (blocks * runs))
            cpu_ns = {"raw": 0, "rawjson": 0, "rawcodec": 0, "bus": 0}

            for _run in range(runs):
                run_raw: list[int] = []
                run_json: list[int] = []
                run_codec: list[int] = []
                run_bus: list[int] = []
                run_spin: list[int] = []
                for _block in range(blocks):
                    first_seq = len(bus_rtt) + len(run_bus)
                    run_raw += _cpu(cpu_ns, "raw", lambda: _raw_round_trips(bus.session, bus.keys, per_block, "raw"))
                    run_bus += _cpu(cpu_ns, "bus", lambda seq=first_seq: _bus_round_trips(bus, per_block, seq))
                    run_json += _cpu(
                        cpu_ns, "rawjson", lambda: _raw_round_trips(bus.session, bus.keys, per_block, "rawjson")
                    )
                    run_codec += _cpu(
                        cpu_ns,
                        "rawcodec",
                        lambda: _raw_round_trips(bus.session, bus.keys, per_block, "rawcodec", 0, job_between_waits),
                    )
                    raw_cb += _raw_round_trips(bus.session, bus.keys, per_block, "rawcb")
                    run_spin += _raw_round_trips(bus.session, bus.keys, per_block, "rawspin", job_ns)
                ratios.append(_percentile_us(run_bus, 0.5) / _percentile_us(run_raw, 0.5))
                json_ratios.append(_percentile_us(run_bus, 0.5) / _percentile_us(run_json, 0.5))
                floor_ratios.append(_percentile_us(run_codec, 0.5) / _percentile_us(run_raw, 0.5))
                codec_ratios.append(_percentile_us(run_bus, 0.5) / _percentile_us(run_codec, 0.5))
                spin_ratios.append(_percentile_us(run_spin, 0.5) / _percentile_us(run_raw, 0.5))
                raw_spin += run_spin
                raw += run_raw
                raw_json += run_json
                raw_codec += run_codec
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
        "raw_json_rtt_p50_us": round(_percentile_us(raw_json, 0.5), 1),
        "overhead_ratio_vs_raw_json": round(statistics.median(json_ratios), 3),
        "overhead_ratios_vs_raw_json": [round(r, 3) for r in json_ratios],
        "raw_codec_rtt_p50_us": round(_percentile_us(raw_codec, 0.5), 1),
        "overhead_ratio_floor": round(statistics.median(floor_ratios), 3),
        "overhead_ratios_floor": [round(r, 3) for r in floor_ratios],
        "raw_spin_rtt_p50_us": round(_percentile_us(raw_spin, 0.5), 1),
        "overhead_ratio_spin_floor": round(statistics.median(spin_ratios), 3),
        "overhead_ratios_spin_floor": [round(r, 3) for r in spin_ratios],
        "job_us_per_side": {"sender": round(job_ns / 1000, 2), "peer": round(peer_job_ns / 1000, 2)},
        "job_us_sender_between_waits": _median_us(job_between_waits),
        "overhead_ratio_vs_raw_codec": round(statistics.median(codec_ratios), 3),
        "overhead_ratios_vs_raw_codec": [round(r, 3) for r in codec_ratios],
        "ratios_compare": RATIOS_COMPARE,
        "stages_us": stages,
        "cpu_us_per_round_trip": {path: round(ns / 1000 / len(bus_rtt), 1) for path, ns in cpu_ns.items()},
        "raw_callback_rtt_p50_us": round(_percentile_us(raw_cb, 0.5), 1),
        "bus_msgs_per_s": round(rate),
        "bus_flood_dropped": dropped,
        "round_trips_each": len(bus_rtt),
        "payload_bytes": len(encode(_control_message(0))[0]),
        "bus_rtt_mean_us": round(statistics.fmean(bus_rtt) / 1000.0, 1),
        "transport": "zenoh peer-to-peer, tcp loopback, two OS processes",
    }


def _cpu(cpu_ns: dict[str, int], path: str, run: Callable[[], list[int]]) -> list[int]:
    """``run()``, its CPU time in this process added to ``cpu_ns[path]``."""
    started = time.process_time_ns()
    samples = run()
    cpu_ns[path] += time.process_time_ns() - started
    return samples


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

    ``callback`` is what Zenoh's thread runs per sample of a subscription, the doorbell's
    post, timed here on a real sample (Zenoh's taking of the GIL around it is not in it).
    ``queue`` is the one-way latency through the Bus less that through raw zenoh-python's
    FIFO channel, the same payload sent by the peer on a trigger and stamped with the
    system-wide monotonic clock as it is put: what the receiving side of the Bus adds."""
    message = _control_message(1)
    payload, encoding = encode(message)
    key = bus.keys.bench("stage")
    result = {
        "validate": _median_us(_timed(lambda: _control_message(1), n)),
        "encode": _median_us(_timed(lambda: encode(message), n)),
        "publish": _median_us(_timed(lambda: bus.publish_raw(key, payload, encoding), n)),
        "decode": _median_us(_timed(lambda: decode(payload, encoding, "link"), n)),
    }
    raw_oneway, bus_oneway, sample = _one_way(bus, n // 4)
    spare = Doorbell()  # its queue is never taken from: the timing only
    result["callback"] = _median_us(_timed(lambda: spare.post(sample), n))
    result["queue"] = round(_median_us(bus_oneway) - _median_us(raw_oneway), 2)
    result["oneway_raw"] = _median_us(raw_oneway)
    result["oneway_bus"] = _median_us(bus_oneway)
    return result


def _one_way(bus: ZenohBus, n: int) -> tuple[list[int], list[int], zenoh.Sample]:
    """One-way latencies (ns) of ``n`` raw and ``n`` Bus samples, alternating, and a raw sample."""
    keys, session = bus.keys, bus.session
    go = session.declare_publisher(keys.bench("oneway-go"))
    raw = session.declare_subscriber(keys.bench("raw-oneway"))
    through_bus = bus.subscribe(keys.bench("bus-oneway"), capacity=1024)
    raw_ns: list[int] = []
    bus_ns: list[int] = []
    try:
        deadline = time.monotonic() + 20.0
        while raw.try_recv() is None:  # until the routes to and from the peer are in place
            if time.monotonic() > deadline:
                raise TimeoutError("no one-way sample from the peer")
            go.put(b"raw")
            time.sleep(0.05)
        time.sleep(0.1)
        while raw.try_recv() is not None or through_bus.drain():
            pass
        sample = None
        for _ in range(n):
            go.put(b"raw")
            sample = raw.recv()
            raw_ns.append(time.perf_counter_ns() - int(sample.payload.to_bytes()[:_STAMP_DIGITS]))
            go.put(b"bus")
            received = through_bus.get(timeout_s=5.0)
            taken = time.perf_counter_ns()
            if received is None:
                raise TimeoutError("bus one-way sample lost")
            bus_ns.append(taken - int(received.payload[:_STAMP_DIGITS]))
        assert sample is not None
        return raw_ns, bus_ns, sample
    finally:
        through_bus.close()
        raw.undeclare()
        go.undeclare()


_STAMP_DIGITS = 20


def _stamped(size: int) -> bytes:
    """A payload of ``size`` bytes that starts with the monotonic clock now (ns, zero-padded)."""
    return f"{time.perf_counter_ns():0{_STAMP_DIGITS}d}".encode().ljust(size, b" ")


def _serve_one_way(bus: ZenohBus, stop: threading.Event) -> None:
    """The peer's side of _one_way: on each trigger, a stamped payload on the raw or Bus key."""
    keys, session = bus.keys, bus.session
    trigger = session.declare_subscriber(keys.bench("oneway-go"))
    raw_out = session.declare_publisher(keys.bench("raw-oneway"))
    bus_key = keys.bench("bus-oneway")
    size = len(encode(_control_message(0))[0])
    encoding = zenoh.Encoding("application/octet-stream")
    while not stop.is_set():
        try:
            which = trigger.recv().payload.to_bytes()
        except Exception:  # noqa: BLE001 - the subscriber is gone at shutdown
            return
        if which == b"raw":
            raw_out.put(_stamped(size), encoding=encoding)
        else:
            bus.publish_raw(bus_key, _stamped(size), "application/octet-stream")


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
