"""Lockstep time is deterministic from the first task (P-4.14): the same scenario and seed give
the same session, stamp for stamp, however late the one who sends the task connects.

Each run starts a router, the world (default start: at the first task; lockstep on the two
robots only, so the operator is not a participant and nothing waits for it), the gesturer and
the observer as OS processes; the operator connects after a different wall-clock delay and
sends the demo's first task. Compared: every link message and the TaskResult, their stamps
included (seq aside: a sender's seq also counts its answers to clocks the world re-sends after
a wall-clock pause, P-4.10). A world started with ``--start now`` runs ahead while the agents
are idle, and the session then depends on the delay (measured, delays 0 and 4 s: the first
ShowRequest stamped at 517.8 s and 653.6 s of simulation time, and the task took 26.4 s and
17.1 s: other positioning noise, another plan).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
import yaml

from anchoring.processes import ManagedProcess, anchoring_command, start_router
from protocol.bus import poll_until
from protocol.bus_config import BusConfig

pytestmark = [pytest.mark.process, pytest.mark.slow]
DEMO = Path(__file__).resolve().parents[1] / "scenarios" / "demo.yaml"
TASK_WALL_S = 240.0


def _one_task_scenario(directory: Path) -> Path:
    document = yaml.safe_load(DEMO.read_text(encoding="utf-8"))
    document["tasks"] = document["tasks"][:1]
    path = directory / "scenario.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return path


def _session(directory: Path, operator_delay_s: float, start: str = "first-task") -> list[tuple[str, dict]]:
    """Link messages and the TaskResult of one session, in arrival order, seq removed."""
    from protocol.messages import Header, TaskRequest, TaskResult
    from protocol.zenoh_bus import ZenohBus

    directory.mkdir(parents=True, exist_ok=True)
    scenario = _one_task_scenario(directory)
    router, endpoint = start_router(directory)
    processes = [router]
    try:
        for name, *args in (
            ("world", "world", "--scenario", str(scenario), "--rate", "max", "--start", start),
            ("gesturer", "gesturer", "--scenario", str(scenario)),
            ("observer", "observer", "--store", str(directory / "anchors.json")),
        ):
            argv = anchoring_command(*args, "--connect", endpoint)
            processes.append(ManagedProcess(name, argv, directory / f"{name}.log"))
        with ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
            seen: list[tuple[str, dict]] = []
            link = bus.subscribe(bus.keys.link_all(), capacity=10_000)
            results = bus.subscribe(bus.keys.task_result("observer"), capacity=100)
            presence = bus.watch_presence(bus.keys.presence_all())
            present: set[str] = set()
            assert poll_until(
                lambda: (
                    present.update(e.agent_id for e in presence.drain() if e.alive)
                    or {"gesturer", "observer"} <= present
                ),
                120.0,
            ), [p.output()[-500:] for p in processes]
            time.sleep(operator_delay_s)  # the operator connecting late is what the test is about
            bus.publish(
                bus.keys.task("observer"),
                TaskRequest(
                    header=Header(sender="operator", seq=0, stamp_ns=0), task_id="t-1", action="pick_up", symbol="car"
                ),
            )

            def done() -> bool:
                for sample in link.drain() + results.drain():
                    document = json.loads(sample.payload)
                    document["header"].pop("seq")
                    seen.append((sample.key, document))
                return any(key.endswith("/result") for key, _ in seen)

            assert poll_until(done, TASK_WALL_S), [p.output()[-800:] for p in processes]
            result = TaskResult.model_validate(
                next(doc for key, doc in seen if key.endswith("/result"))
                | {"header": {"sender": "observer", "seq": 0, "stamp_ns": 0}}
            )
            assert result.outcome == "succeeded", result
            return seen
    finally:
        for process in reversed(processes):
            process.stop()


def test_the_session_does_not_depend_on_when_the_operator_connects(tmp_path):
    early = _session(tmp_path / "early", 0.0)
    late = _session(tmp_path / "late", 4.0)
    assert len(early) >= 8
    assert early == late  # same senders, conversations, stamps and contents, in the same order
    stamps = [doc["header"]["stamp_ns"] for _key, doc in early]
    assert stamps[0] == 0, "the first ShowRequest is stamped at tick 0: the session began with the task"
