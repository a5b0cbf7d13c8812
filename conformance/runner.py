"""Runs the selected cases of one role against one implementation and builds the report.

Each case gets a Context: the kit (its participants and waits), the deployment, and ways to
note a verdict. After each case the kit checks what every case must also hold: the IUT is
still running (P-7.1) and everything it sent the kit decoded (P-1.1, P-1.5, P-2.3). A spawned
IUT that died is restarted before the next case, so one crash fails the case that caused it
and not every case after it.
"""

from __future__ import annotations

import itertools
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

from conformance.deployment import Deployment, RunOptions
from conformance.kit import Kit, Participant
from conformance.registry import Case, cases_of, select
from conformance.report import Report
from conformance.verdicts import CaseEnded, CaseResult, Findings, Verdict
from protocol.messages import Replan


@dataclass
class Context:
    """What a case function gets."""

    case: Case
    deployment: Deployment
    findings: Findings = field(default_factory=Findings)
    _ids: itertools.count = field(default_factory=itertools.count)
    cleanup: list[Callable[[], None]] = field(default_factory=list)
    marks: dict[str, int] = field(default_factory=dict)
    """Each participant's inbox length when the case began: what came before is another case's."""

    @property
    def kit(self) -> Kit:
        assert self.deployment.kit is not None
        return self.deployment.kit

    @property
    def iut_id(self) -> str:
        return self.deployment.options.agent_id

    @property
    def peer(self) -> Participant:
        return self.deployment.peer

    @property
    def peer2(self) -> Participant:
        return self.deployment.peer2

    def cid(self) -> str:
        """A conversation id unique in the run: the case id and a counter."""
        return f"conf-{self.case.case_id.replace('.', '-')}-{next(self._ids)}"

    # -- verdicts ---------------------------------------------------------------------------------
    def fail(self, reason: str) -> NoReturn:
        raise CaseEnded(Verdict.FAILED, reason)

    def unimplemented(self, reason: str) -> NoReturn:
        raise CaseEnded(Verdict.UNIMPLEMENTED, reason)

    def check(self, condition: bool, reason: str) -> None:
        if not condition:
            self.fail(reason)

    def non_strict(self, reason: str) -> None:
        self.findings.note(Verdict.NON_STRICT, reason)

    def informational(self, reason: str) -> None:
        self.findings.note(Verdict.INFORMATIONAL, reason)


def run_case(case: Case, deployment: Deployment) -> CaseResult:
    kit = deployment.kit
    assert kit is not None
    kit.transcript = []
    marks = {p.agent_id: p.mark() for p in kit.participants.values()}
    ctx = Context(case, deployment, marks=marks)
    deployment.expected_exit = False
    started = time.monotonic()
    try:
        case.run(ctx)
    except CaseEnded as ended:
        ctx.findings.note(ended.verdict, ended.reason)
    except Exception as error:  # noqa: BLE001 - a kit bug must not hide the other cases' verdicts
        ctx.findings.note(Verdict.FAILED, f"kit error: {type(error).__name__}: {error}")
        kit.note(traceback.format_exc()[-2000:])
    finally:
        for undo in reversed(ctx.cleanup):
            try:
                undo()
            except CaseEnded as ended:
                kit.note(f"cleanup: {ended.reason}")
            except Exception as error:  # noqa: BLE001 - a failed cleanup is noted; the verdicts stand
                kit.note(f"cleanup failed: {type(error).__name__}: {error}")
    if not deployment.iut_alive() and not deployment.expected_exit:
        code = deployment.iut.popen.returncode if deployment.iut else None
        ctx.findings.note(
            Verdict.FAILED,
            f"the implementation exited (code {code}) during the case (P-7.1); "
            f"log tail: {deployment.iut.output()[-600:] if deployment.iut else ''}",
        )
    for participant in kit.participants.values():
        for entry in participant.since(marks[participant.agent_id]):
            if (
                case.role == "gesturer"
                and isinstance(entry.message, Replan)
                and entry.message.header.sender == ctx.iut_id
            ):
                ctx.findings.note(Verdict.FAILED, "the gesturer sent a Replan; only the observer sends it (P-5.17)")
                break
            if entry.error is not None and entry.key.startswith(kit.bus.keys.link(participant.agent_id)):
                ctx.findings.note(
                    Verdict.FAILED,
                    f"the implementation sent an undecodable message on {entry.key} "
                    f"({entry.error.code}: {entry.error.detail}) (P-1.1, P-1.5, P-2.3)",
                )
                break
    return CaseResult(
        case.case_id,
        case.title,
        case.statements,
        ctx.findings.verdict(),
        ctx.findings.reason() or "as specified",
        time.monotonic() - started,
        list(kit.transcript),
    )


def run(
    options: RunOptions, progress: Callable[[str], None] = lambda _line: None, log_dir: Path | None = None
) -> Report:
    """Run the selected cases; write nothing (see Report.write)."""
    cases = select(cases_of(options.role), options.cases)
    report = Report(options.name, options.role, options.agent_id)
    if not cases:
        report.notes.append(f"no case matches {options.cases!r}")
        return report
    deployment = Deployment(options, log_dir or options.report_dir / "logs" / _slug(options.name))
    try:
        deployment.start()
        report.notes.append(f"world: {deployment.scenario_path}; kit plays {', '.join(deployment.ids.values())}")
        report.notes.append(f"the implementation speaks protocol 1.{deployment.iut_minor} (AgentInfo, P-8.4)")
        for case in cases:
            if case.needs_spawn and not options.spawn:
                report.excluded[case.case_id] = "needs an implementation started by the kit (--spawn)"
                continue
            if case.opt_in and case.case_id not in (options.cases or "").split(","):
                report.excluded[case.case_id] = f"{case.opt_in} (run it with --cases {case.case_id})"
                continue
            needed = int(case.since.split(".")[1])
            if deployment.iut_minor < needed:
                report.excluded[case.case_id] = (
                    f"a protocol {case.since} requirement; the implementation speaks 1.{deployment.iut_minor}"
                    " (its AgentInfo's protocol_minor, P-8.4)"
                )
                continue
            if not deployment.iut_alive() and options.spawn and options.restart:
                progress(f"restarting the implementation before {case.case_id}")
                deployment.restart_iut()
                report.notes.append(f"the implementation was restarted before case {case.case_id}")
            result = run_case(case, deployment)
            report.results.append(result)
            progress(
                f"{options.role} {case.case_id} {result.verdict.value:13} {result.duration_s:6.1f} s  {case.title}"
                + ("" if result.verdict is Verdict.OK else f"  -- {result.reason[:300]}")
            )
    finally:
        deployment.stop()
    return report


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in text)[:60].strip("-") or "iut"
