"""The kit itself is tested: a deliberately broken gesturer (tests/conformance/broken_gesturer.py,
the minimal example with one fault) fails exactly the cases it should, and no others."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.process, pytest.mark.slow]

SPAWN = "{python} tests/conformance/broken_gesturer.py --fault %s --agent-id {agent_id} --connect {endpoint}"


@pytest.mark.parametrize(
    ("fault", "cases", "failing"),
    [
        ("crash-on-malformed", "2.2,3.1,3.5,3.13,4.1", {"3.1", "3.5", "4.1"}),  # survives garbage on other keys (3.13)
        ("out-of-order", "2.1,2.2,5.1,9.1", {"2.1", "9.1"}),  # every case that reaches a gesture
        ("attempt-limit", "2.1,9.1", {"9.1"}),
    ],
)
def test_a_broken_gesturer_fails_exactly_its_cases(tmp_path, fault, cases, failing):
    from conformance.deployment import RunOptions
    from conformance.runner import run
    from conformance.verdicts import Verdict

    options = RunOptions(
        role="gesturer",
        agent_id="gesturer",
        spawn=SPAWN % fault,
        cases=cases,
        report_dir=tmp_path,
        implementation=f"broken-{fault}",
    )
    report = run(options, log_dir=tmp_path / fault)
    verdicts = {r.case_id: r.verdict for r in report.results}
    assert set(verdicts) == set(cases.split(","))
    assert {case for case, verdict in verdicts.items() if verdict is Verdict.FAILED} == failing, [
        (r.case_id, r.verdict.name, r.reason) for r in report.results
    ]
    assert all(verdict is Verdict.OK for case, verdict in verdicts.items() if case not in failing)
