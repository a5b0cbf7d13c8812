"""`anchoring bench view`: what the live view costs, measured against no view in the same run.

1. Bridging, with a real `anchoring view` process on a router: this process publishes
   foxglove.Log messages, receives each one twice, from its own Zenoh subscriber (the bus)
   and from a Foxglove WebSocket client of the view, and takes the difference of the two
   receive times (one clock, one process) as the lag the view adds. A paced run (``rate_hz``)
   gives the lag p50/p99; a flood gives messages per second bridged, and how many the view
   or the SDK dropped.
2. The demo: `anchoring demo` with and without ``--view``, alternated so drift on a shared
   machine hits both alike; with the view, a client subscribed to every channel as Foxglove
   would be. Goal: the view adds under 5 % to the demo's wall time.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from anchoring.processes import ManagedProcess, anchoring_command, start_router
from protocol.bus import poll_until
from protocol.bus_config import BusConfig
from protocol.messages.foxglove import Log, LogLevel, Time
from protocol.zenoh_bus import ZenohBus
from recordings.view_client import FoxgloveClient, MessageData

GOAL_ADDED_FRACTION = 0.05
WARM_UP = 999_999_000
"""``line`` of the messages that only make the channel exist and check the subscription."""


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))]


def _log(index: int, text_bytes: int) -> Log:
    return Log(timestamp=Time.from_ns(index), level=LogLevel.INFO, message="x" * text_bytes, name="bench", line=index)


class _Collector:
    """Reads a client on its own thread: wall receive time of each message by its ``line``."""

    def __init__(self, client: FoxgloveClient) -> None:
        self.client = client
        self.received: dict[int, int] = {}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            frame = self.client.receive(0.1)
            if isinstance(frame, MessageData):
                self.received.setdefault(json.loads(frame.payload)["line"], frame.received_wall_ns)

    def close(self) -> None:
        self.stop.set()
        self.thread.join()


def bench_bridging(messages: int, rate_hz: float, text_bytes: int, out_dir: Path) -> dict:
    router, endpoint = start_router(out_dir)
    view = ManagedProcess("view", anchoring_command("view", "--port", "0", "--connect", endpoint), out_dir / "view.log")
    try:
        view.wait_for_output("view ready: ", 60.0)
        url = next(line for line in view.output().splitlines() if line.startswith("view ready: ")).split()[2]
        with ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
            key = bus.keys.bench("view")
            direct = bus.subscribe(key, capacity=1_000_000)
            client = FoxgloveClient(url)
            deadline = time.monotonic() + 30.0  # the view's channel exists once it has seen the key
            while not any(c["topic"] == key for c in client.channels.values()):
                if time.monotonic() > deadline:
                    raise TimeoutError("the view never advertised the bench key")
                bus.publish(key, _log(WARM_UP, 0))
                client.receive(0.1)
            (channel_id,) = [i for i, c in client.channels.items() if c["topic"] == key]
            client.subscribe([channel_id])
            collector = _Collector(client)
            try:
                assert poll_until(
                    lambda: bus.publish(key, _log(WARM_UP + 1, 0)) or WARM_UP + 1 in collector.received, 30.0, 0.05
                )
                direct.drain()
                paced = _run(bus, key, direct, collector, range(messages), rate_hz, text_bytes)
                flood = _run(bus, key, direct, collector, range(messages, 3 * messages), None, text_bytes)
            finally:
                collector.close()
                client.close()
    finally:
        view.stop()
        router.stop()
    final = [line for line in view.output().splitlines() if line.startswith("view: bridged ")]
    numbers = [int(word) for word in final[-1].replace(",", " ").split() if word.isdigit()] if final else []
    view_counts = dict(zip(("bridged", "channels", "not_bridged", "dropped_in_inbox", "cpu_ms"), numbers))
    return {"paced": paced, "flood": flood, "view_process": view_counts}


def _run(bus, key, direct, collector: _Collector, indices: range, rate_hz: float | None, text_bytes: int) -> dict:
    """Publish ``indices`` (paced at ``rate_hz``, or as fast as possible) and match both receptions."""
    start = time.monotonic()
    for n, index in enumerate(indices):
        if rate_hz is not None:
            delay = start + n / rate_hz - time.monotonic()
            if delay > 0:
                time.sleep(delay)  # pacing the load, not waiting for a result
        bus.publish(key, _log(index, text_bytes))
    last = indices[-1]
    poll_until(lambda: last in collector.received, 10.0, 0.01)
    at_bus = {}
    for sample in direct.drain():
        at_bus[json.loads(sample.payload)["line"]] = sample.received_wall_ns
    lags_ms = [(collector.received[i] - at_bus[i]) / 1e6 for i in indices if i in collector.received and i in at_bus]
    through = [collector.received[i] for i in indices if i in collector.received]
    span_s = (max(through) - min(through)) / 1e9 if len(through) > 1 else float("nan")
    return {
        "published": len(indices),
        "bridged_to_client": len(through),
        "messages_per_s": round((len(through) - 1) / span_s, 1) if span_s and span_s > 0 else None,
        "added_lag_ms_p50": round(_percentile(lags_ms, 0.5), 3) if lags_ms else None,
        "added_lag_ms_p99": round(_percentile(lags_ms, 0.99), 3) if lags_ms else None,
        "rate_hz": rate_hz,
        "payload_bytes": len(_log(0, text_bytes).model_dump_json()),
    }


def _demo_once(out_dir: Path, view: bool) -> dict:
    summary_path = out_dir / "summary.json"
    command = [*anchoring_command("demo", "--no-analysis", "--out", str(out_dir)), "--summary-json", str(summary_path)]
    if view:
        command += ["--view", "--view-port", "0"]
    log_path = out_dir / "demo.log"
    out_dir.mkdir(parents=True, exist_ok=True)
    received = 0
    with open(log_path, "wb") as log:
        demo = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)
        try:
            if view:
                received = _follow_view(demo, log_path)
            demo.wait(timeout=600)
        finally:
            if demo.poll() is None:
                demo.kill()
                demo.wait()
    summary = json.loads(summary_path.read_text())
    cpu_ms = None
    for view_log in out_dir.glob("*/view.log"):
        final = [line for line in view_log.read_text().splitlines() if line.startswith("view: bridged ")]
        if final:
            cpu_ms = int(final[-1].split(" ms of CPU")[0].rsplit(" ", 1)[-1])
    return {
        "wall_time_s": summary["wall_time_s"],
        "success": summary["success"],
        "client_messages": received,
        "view_cpu_s": None if cpu_ms is None else cpu_ms / 1000,
    }


def _follow_view(demo: subprocess.Popen, log_path: Path) -> int:
    """A client on the demo's view subscribed to every channel, as Foxglove would be; messages read."""
    import re

    deadline = time.monotonic() + 120.0
    while not (found := re.search(r"live view: (ws://\S+)", log_path.read_text())):
        if demo.poll() is not None or time.monotonic() > deadline:
            return 0
        time.sleep(0.05)  # polling the demo's log for its line, bounded by the deadline
    received = 0
    subscribed: set[int] = set()
    try:
        with FoxgloveClient(found.group(1)) as client:
            while demo.poll() is None:
                new = set(client.channels) - subscribed
                if new:
                    client.subscribe(new)
                    subscribed |= new
                received += isinstance(client.receive(0.1), MessageData)
    except Exception:  # noqa: BLE001 - the view closes the connection when the demo ends
        pass
    return received


def bench_demo(runs: int, out_dir: Path) -> dict:
    plain, viewed = [], []
    for run in range(runs):
        plain.append(_demo_once(out_dir / f"plain-{run}", view=False))
        viewed.append(_demo_once(out_dir / f"view-{run}", view=True))
    plain_s = statistics.median(r["wall_time_s"] for r in plain)
    view_s = statistics.median(r["wall_time_s"] for r in viewed)
    return {
        "runs_each": runs,
        "wall_time_s_without_view": [r["wall_time_s"] for r in plain],
        "wall_time_s_with_view": [r["wall_time_s"] for r in viewed],
        "client_messages_with_view": [r["client_messages"] for r in viewed],
        "view_process_cpu_s": [r["view_cpu_s"] for r in viewed],
        "all_succeeded": all(r["success"] for r in plain + viewed),
        "median_without_s": plain_s,
        "median_with_s": view_s,
        "added_fraction": round(view_s / plain_s - 1.0, 4),
        "goal_added_fraction": GOAL_ADDED_FRACTION,
        "meets_goal": view_s / plain_s - 1.0 < GOAL_ADDED_FRACTION,
    }


def run_bench_view(messages: int = 2000, rate_hz: float = 500.0, demo_runs: int = 3, text_bytes: int = 200) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench-view-") as tmp:
        out = Path(tmp)
        result = {"bridging": bench_bridging(messages, rate_hz, text_bytes, out / "bridging")}
        if demo_runs > 0:
            result["demo"] = bench_demo(demo_runs, out / "demo")
    return result
