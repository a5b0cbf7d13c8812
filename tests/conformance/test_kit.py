"""The conformance kit (issue 10): its pure parts, and whole runs against the project's
gesturer and the minimal example (examples/minimal_gesturer.py), each with its own router
and world, every process stopped by the kit's Deployment.

The process runs assert what docs/conformance.md promises: no FAILED verdict, and the one
optional feature the minimal example leaves out (decoding by kind, P-2.1) is UNIMPLEMENTED.
"""

from __future__ import annotations

import json

import pytest

from conformance.registry import cases_of, select
from conformance.report import Report
from conformance.verdicts import CaseResult, Findings, Verdict


def test_every_case_cites_statements_of_the_spec():
    text = open("docs/protocol.md", encoding="utf-8").read()
    for case in cases_of("gesturer"):
        for statement in case.statements:
            assert f"**{statement}**" in text, (case.case_id, statement)


def test_selection_by_patterns():
    cases = cases_of("gesturer")
    chosen = [c.case_id for c in select(cases, "1.*,3.2")]
    assert chosen == ["1.1", "1.2", "1.3", "1.4", "3.2"]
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

    options = RunOptions(role="gesturer", agent_id="gesturer", spawn=spawn, cases=cases, report_dir=tmp_path,
                         implementation=name)
    report = run(options, log_dir=tmp_path / name)
    report.write(tmp_path)
    return report


@pytest.mark.process
@pytest.mark.slow
def test_minimal_example_passes_what_it_implements(tmp_path):
    report = _run(tmp_path, "{python} examples/minimal_gesturer.py --agent-id {agent_id} --connect {endpoint}", "minimal")
    verdicts = report.verdicts()
    assert not report.failed, [(r.case_id, r.reason) for r in report.failed]
    assert verdicts["3.12"] == "UNIMPLEMENTED"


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

    options = RunOptions(role="observer", agent_id="observer", report_dir=tmp_path, implementation="observer",
                         spawn="anchoring observer --gesturer {peer_id} --store {store} --connect {endpoint}")
    report = run(options, log_dir=tmp_path / "observer")
    assert len(report.results) >= 16
    assert not report.failed, [(r.case_id, r.reason) for r in report.failed]
