"""The node's handling of bad and unexpected input, its info queryable and its lockstep
reports, on a MemoryBus without a world (the test publishes the Clock itself)."""

from __future__ import annotations

import json
import threading

from agents.observer.anchor_store import AnchorStore
from agents.observer.node import ObserverNode
from agents.observer.settings import load_settings
from protocol.bus import poll_until
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import (
    AgentInfo,
    Clock,
    Header,
    IdleUntil,
    InfoRequest,
    ProtocolError,
    ShowReply,
    ShowRequest,
    TaskRequest,
    TaskResult,
)

from .harness import resources


def _header(sender: str, seq: int = 0, conversation_id: str = "") -> Header:
    return Header(sender=sender, seq=seq, stamp_ns=0, conversation_id=conversation_id)


def _node(tmp_path, network):
    settings = load_settings(None, {}, {"store_path": tmp_path / "anchors.json"})
    node = ObserverNode(MemoryBus(network), settings, AnchorStore.open(settings.store_path, "observer"), resources())
    node.open()
    return node


def test_bad_link_input_is_answered_and_counted_for_the_lockstep(tmp_path):
    network = MemoryNetwork()
    tester = MemoryBus(network)
    keys = tester.keys
    errors = tester.subscribe(keys.link("gesturer"))
    lockstep = tester.subscribe(keys.lockstep("observer"))
    node = _node(tmp_path, network)
    try:
        tester.publish(
            keys.clock(), Clock(header=_header("world"), tick=3, sim_time_ns=150_000_000, tick_period_ns=50_000_000)
        )
        bad = json.dumps(
            {
                "header": {"sender": "gesturer", "seq": 1, "stamp_ns": 0},
                "kind": "ShowReply",
                "symbol": "car",
                "accepted": "yes",
            }
        ).encode()
        tester.publish_raw(keys.link("observer"), bad, "application/json;anchoring.ShowReply")
        tester.publish_raw(keys.link("observer"), b"not json", None)  # no sender to answer: only counted
        tester.publish(keys.link("observer"), ShowRequest(header=_header("gesturer", 2, "g-1"), symbol="car"))
        assert poll_until(lambda: (node.poll(), node.shell.wake_seen == 3)[1], 5.0)
        replies = [s.decode("link") for s in errors.drain()]
        assert isinstance(replies[0], ProtocolError) and replies[0].code == "invalid"
        assert isinstance(replies[1], ShowReply) and not replies[1].accepted and replies[1].reason == "unknown_symbol"
        assert len(replies) == 2  # the undecodable one had no readable sender
        reports = [s.decode("lockstep") for s in lockstep.drain()]
        assert reports and isinstance(reports[-1], IdleUntil)
        assert reports[-1].tick == 3 and reports[-1].wake_seen == 3 and reports[-1].until_ns is None
        seqs = [r.header.seq for r in replies + reports]
        assert len(set(seqs)) == len(seqs)  # one numbering over every key (P-2.2)

        # a re-sent Clock is answered again (P-4.10)
        tester.publish(
            keys.clock(), Clock(header=_header("world"), tick=3, sim_time_ns=150_000_000, tick_period_ns=50_000_000)
        )
        assert poll_until(lambda: (node.poll(), bool(lockstep.drain()))[1], 5.0)
    finally:
        node.close()


def test_info_lists_the_store_and_a_second_task_is_rejected_while_busy(tmp_path):
    network = MemoryNetwork()
    tester = MemoryBus(network)
    keys = tester.keys
    results = tester.subscribe(keys.task_result("observer"))
    node = _node(tmp_path, network)
    try:
        tester.publish(keys.clock(), Clock(header=_header("world"), tick=0, sim_time_ns=0, tick_period_ns=50_000_000))
        for task_id in ("one", "two"):
            tester.publish(
                keys.task("observer"),
                TaskRequest(header=_header("operator"), task_id=task_id, action="pick_up", symbol="car"),
            )
        tester.publish_raw(keys.task("observer"), b"{}", None)
        assert poll_until(lambda: (node.poll(), node.shell.wake_seen == 3)[1], 5.0)
        answers = [s.decode("tasks") for s in results.drain()]
        rejected = [a for a in answers if isinstance(a, TaskResult)]
        assert [(r.task_id, r.outcome) for r in rejected] == [
            ("two", "rejected")
        ]  # "one" is running: it asked a gesturer
        assert any(isinstance(a, ProtocolError) for a in answers)

        replies = []
        thread = threading.Thread(
            target=lambda: replies.extend(
                tester.request(keys.info("observer"), InfoRequest(header=_header("operator")), 5.0)
            )
        )
        thread.start()
        assert poll_until(lambda: (node.poll(), not thread.is_alive())[1], 5.0)
        info = replies[0].message
        assert isinstance(info, AgentInfo) and info.role == "observer" and info.symbols == [] and info.busy
    finally:
        node.close()


def test_a_corrupt_store_stops_the_process_with_a_clear_error(tmp_path):
    import subprocess
    import sys

    store = tmp_path / "anchors.json"
    store.write_text("{ not json", encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "anchoring.cli", "observer", "--store", str(store)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and str(store) in done.stderr
    assert store.read_text(encoding="utf-8") == "{ not json"  # never overwritten


def test_an_unexpected_exception_ends_the_task_with_its_reason_and_the_node_serves_on(tmp_path, monkeypatch):
    """A bug while carrying out a task (here: the policy raising on the gesturer's reply) ends
    that task failed with the error as its reason, the conversation aborted; the next task is
    served (issue 15, item 2)."""
    import agents.observer.node as node_module
    from agents.observer import policy_io

    real_step = node_module.step

    def buggy_step(state, event, now_ns):
        if isinstance(event, policy_io.LinkReceived) and isinstance(event.message, ShowReply):
            raise RuntimeError("planted bug")
        return real_step(state, event, now_ns)

    monkeypatch.setattr(node_module, "step", buggy_step)
    network = MemoryNetwork()
    tester = MemoryBus(network)
    keys = tester.keys
    results = tester.subscribe(keys.task_result("observer"))
    to_gesturer = tester.subscribe(keys.link("gesturer"))
    node = _node(tmp_path, network)

    sent: list = []  # what the gesturer received

    def shown(count: int) -> bool:
        sent.extend(s.decode("link") for s in to_gesturer.drain())
        return sum(isinstance(m, ShowRequest) for m in sent) >= count

    try:
        tester.publish(keys.clock(), Clock(header=_header("world"), tick=0, sim_time_ns=0, tick_period_ns=50_000_000))
        tester.publish(
            keys.task("observer"),
            TaskRequest(header=_header("operator"), task_id="one", action="pick_up", symbol="car"),
        )
        assert poll_until(lambda: (node.poll(), shown(1))[1], 5.0)
        request = sent[-1]
        tester.publish(
            keys.link("observer"),
            ShowReply(header=_header("gesturer", 1, request.header.conversation_id), symbol="car", accepted=True),
        )
        answers: list = []
        assert poll_until(
            lambda: (node.poll(), answers.extend(s.decode("tasks") for s in results.drain()), answers)[2], 5.0
        )
        (result,) = answers
        assert isinstance(result, TaskResult) and result.task_id == "one" and result.outcome == "failed"
        assert "internal error" in result.reason and "planted bug" in result.reason
        assert node.shell.counters["internal_error"] == 1
        shown(0)
        assert [(type(m).__name__, getattr(m, "outcome", None)) for m in sent[1:]] == [("ConversationEnd", "aborted")]

        tester.publish(
            keys.task("observer"),
            TaskRequest(header=_header("operator"), task_id="two", action="pick_up", symbol="car"),
        )
        assert poll_until(lambda: (node.poll(), shown(2))[1], 5.0)  # not rejected as busy: it serves on
        assert not [s.decode("tasks") for s in results.drain()]
    finally:
        node.close()


def test_a_task_whose_taking_fails_is_answered_failed(tmp_path, monkeypatch):
    """The policy raising on the TaskRequest itself: that task still gets a failed result."""
    import agents.observer.node as node_module
    from agents.observer import policy_io

    real_step = node_module.step

    def buggy_step(state, event, now_ns):
        if isinstance(event, policy_io.TaskRequested) and event.request.task_id == "bad":
            raise KeyError("planted")
        return real_step(state, event, now_ns)

    monkeypatch.setattr(node_module, "step", buggy_step)
    network = MemoryNetwork()
    tester = MemoryBus(network)
    keys = tester.keys
    results = tester.subscribe(keys.task_result("observer"))
    node = _node(tmp_path, network)
    try:
        tester.publish(keys.clock(), Clock(header=_header("world"), tick=0, sim_time_ns=0, tick_period_ns=50_000_000))
        tester.publish(
            keys.task("observer"),
            TaskRequest(header=_header("operator"), task_id="bad", action="pick_up", symbol="car"),
        )
        answers: list = []
        assert poll_until(
            lambda: (node.poll(), answers.extend(s.decode("tasks") for s in results.drain()), answers)[2], 5.0
        )
        (result,) = answers
        assert (result.task_id, result.outcome) == ("bad", "failed") and "KeyError" in result.reason
        assert not node.state.busy
    finally:
        node.close()
