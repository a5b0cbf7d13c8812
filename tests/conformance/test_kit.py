"""The conformance kit (issue 10): its pure parts, and whole runs against the project's
gesturer and the minimal example (examples/minimal_gesturer.py), each with its own router
and world, every process stopped by the kit's Deployment.

The process runs assert what docs/conformance.md promises: no FAILED verdict, and the one
optional feature the minimal example leaves out (decoding by kind, P-2.1) is UNIMPLEMENTED.
A frozen protocol 1.0 gesturer (tests/conformance/minimal_gesturer_1_0.py) still works with
the 1.1 kit (P-8.2): the kit sees it speaks 1.0 and leaves out the 1.1 cases.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conformance.registry import cases_of, select
from conformance.report import Report
from conformance.verdicts import CaseResult, Findings, Verdict


def test_every_case_cites_statements_of_the_spec():
    text = Path("docs/protocol.md").read_text(encoding="utf-8")
    for role in ("gesturer", "observer"):
        for case in cases_of(role):
            for statement in case.statements:
                assert f"**{statement}**" in text, (role, case.case_id, statement)


def test_the_observer_role_has_the_dialogue_cases_the_issue_names():
    ids = {c.case_id for c in cases_of("observer")}
    # happy path, refusals, duplicates/stale, out of order, timeouts, peer loss, limits, two tasks
    assert {"2.1", "2.2", "5.1", "5.2", "6.1", "7.1", "7.2", "8.1", "8.2", "9.1", "9.2", "10.1"} <= ids


def test_selection_by_patterns():
    cases = cases_of("gesturer")
    chosen = [c.case_id for c in select(cases, "1.*,3.2")]
    assert chosen == ["1.1", "1.2", "1.3", "1.4", "1.5", "3.2"]
    assert select(cases, None) == cases


def test_the_worst_note_is_the_verdict():
    findings = Findings()
    assert findings.verdict() is Verdict.OK
    findings.note(Verdict.INFORMATIONAL, "a")
    findings.note(Verdict.NON_STRICT, "b")
    assert findings.verdict() is Verdict.NON_STRICT and findings.reason().startswith("b")
    findings.note(Verdict.FAILED, "c")
    assert findings.verdict() is Verdict.FAILED


def test_report_files(tmp_path):
    report = Report("impl", "gesturer", "gesturer")
    report.results.append(CaseResult("1.1", "t", ("P-3.3",), Verdict.FAILED, "why", 0.5))
    report.excluded["11.1"] = "needs --spawn"
    index, page = report.write(tmp_path)
    document = json.loads(index.read_text())
    case = document["implementations"]["impl"]["cases"]["1.1"]
    assert case["verdict"] == "FAILED" and case["statements"] == ["P-3.3"] and case["duration_s"] == 0.5
    assert "needs --spawn" in page.read_text() and report.failed


def _run(tmp_path, spawn, name, cases=None):
    from conformance.deployment import RunOptions
    from conformance.runner import run

    options = RunOptions(
        role="gesturer", agent_id="gesturer", spawn=spawn, cases=cases, report_dir=tmp_path, implementation=name
    )
    report = run(options, log_dir=tmp_path / name)
    report.write(tmp_path)
    return report


@pytest.mark.process
@pytest.mark.slow
def test_minimal_example_passes_what_it_implements(tmp_path):
    report = _run(
        tmp_path, "{python} examples/minimal_gesturer.py --agent-id {agent_id} --connect {endpoint}", "minimal"
    )
    verdicts = report.verdicts()
    assert not report.failed, [(r.case_id, r.reason) for r in report.failed]
    assert verdicts["3.12"] == "UNIMPLEMENTED"
    # it has no camera and no arm: it cannot know an object is absent, and moves nothing
    assert verdicts["2.5"] == verdicts["2.6"] == "INFORMATIONAL"
    assert {case for case, verdict in verdicts.items() if verdict != "OK"} == {"2.5", "2.6", "3.12"}


@pytest.mark.process
@pytest.mark.slow
def test_a_protocol_1_0_gesturer_still_works_with_1_1_peers(tmp_path):
    """P-8.2: the 1.1 kit (observer, world) and a 1.0 gesturer dialogue as before. The kit
    reads "1.0" from the gesturer's answer to a 1.1 InfoRequest (P-8.4) and leaves out the
    cases of 1.1 requirements; what 1.1 only clarified (a code, a field_path) is NON-STRICT."""
    from conformance.registry import cases_of

    report = _run(
        tmp_path,
        "{python} tests/conformance/minimal_gesturer_1_0.py --agent-id {agent_id} --connect {endpoint}",
        "minimal-1.0",
    )
    assert not report.failed, [(r.case_id, r.reason) for r in report.failed]
    assert any("speaks protocol 1.0" in note for note in report.notes), report.notes
    newer = {c.case_id for c in cases_of("gesturer") if c.since == "1.1"}
    assert newer and newer <= set(report.excluded) and not newer & set(report.verdicts())
    assert {case for case, verdict in report.verdicts().items() if verdict == "NON-STRICT"} <= {"3.9", "9.1", "9.2"}


@pytest.mark.process
@pytest.mark.slow
def test_project_gesturer_passes(tmp_path):
    report = _run(tmp_path, "anchoring gesturer --scenario {scenario} --connect {endpoint}", "gesturer")
    assert not report.failed, [(r.case_id, r.reason) for r in report.failed]


@pytest.mark.process
@pytest.mark.slow
def test_project_observer_passes(tmp_path):
    from conformance.deployment import RunOptions
    from conformance.runner import run

    options = RunOptions(
        role="observer",
        agent_id="observer",
        report_dir=tmp_path,
        implementation="observer",
        spawn="anchoring observer --gesturer {peer_id} --store {store} --connect {endpoint}",
    )
    report = run(options, log_dir=tmp_path / "observer")
    assert [r.case_id for r in report.results] == [c.case_id for c in cases_of("observer")]
    assert not report.failed, [(r.case_id, r.reason) for r in report.failed]
    assert report.verdicts()["2.1"] == "OK", "the kit's gesture was not anchored"


@pytest.mark.process
@pytest.mark.slow
def test_a_misconfigured_observer_fails_exactly_the_cases_it_should(tmp_path):
    """Our observer with four attempts per round, two rounds and a 5 s ShowReply timeout
    breaks P-5.7/P-5.8 (no Replan after the third failed attempt), P-5.9 (gives up after two
    rounds) and P-5.10 (ends before the 10 s deadline); the happy path still passes."""
    from conformance.deployment import RunOptions
    from conformance.runner import run

    config = tmp_path / "observer.yaml"
    config.write_text("dialogue: {show_reply_timeout_s: 5.0}\n", encoding="utf-8")
    options = RunOptions(
        role="observer",
        agent_id="observer",
        report_dir=tmp_path,
        implementation="misconfigured",
        cases="2.1,7.1,9.1,9.2",
        spawn=f"anchoring observer --config {config} --attempts 4 --rounds 2 --gesturer {{peer_id}} "
        "--store {store} --connect {endpoint}",
    )
    report = run(options, log_dir=tmp_path / "misconfigured")
    assert report.verdicts() == {"2.1": "OK", "7.1": "FAILED", "9.1": "FAILED", "9.2": "FAILED"}, [
        (r.case_id, r.verdict.value, r.reason[:200]) for r in report.results
    ]


@pytest.mark.process
def test_sigterm_stops_the_kit_and_every_process_it_started(tmp_path):
    """A kit stopped by SIGTERM (a CI timeout, say) stops its router, world and implementation
    first (it used to die at once and leave them running)."""
    import signal
    import subprocess
    import sys

    from protocol.bus import poll_until
    from tests.proc_tree import alive, children_of

    log_path = tmp_path / "kit.log"
    with open(log_path, "wb") as log:
        kit = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "anchoring.cli",
                "conformance",
                "--role",
                "gesturer",
                "--agent-id",
                "gesturer",
                "--cases",
                "7.2",
                "--report",
                str(tmp_path / "report"),
                "--spawn",
                "{python} examples/minimal_gesturer.py --agent-id {agent_id} --connect {endpoint}",
            ],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    try:
        assert poll_until(lambda: len(children_of(kit.pid)) >= 3, 120.0), log_path.read_text()  # router, world, IUT
        children = children_of(kit.pid)
        kit.send_signal(signal.SIGTERM)
        assert kit.wait(timeout=60) == 130, log_path.read_text()
    finally:
        if kit.poll() is None:
            kit.kill()
            kit.wait()
    assert not [pid for pid in children if alive(pid)]
