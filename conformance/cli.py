"""`anchoring conformance`: run the kit against a gesturer or observer implementation."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _conformance(args: argparse.Namespace) -> int:
    from anchoring.processes import sigterm_as_interrupt
    from conformance.deployment import DEMO_SCENARIO, RunOptions
    from conformance.registry import cases_of
    from conformance.runner import run

    if args.list:
        for case in cases_of(args.role):
            print(f"{case.case_id:>5}  {case.since:>4}  {', '.join(case.statements):28}  {case.title}")
        return 0
    from protocol.identifiers import check_agent_id

    agent_id = args.agent_id or args.role  # the role's usual id: "gesturer" or "observer"
    try:
        check_agent_id(agent_id)
    except ValueError as error:
        print(f"conformance: --agent-id: {error}", file=sys.stderr)
        return 2
    options = RunOptions(
        role=args.role,
        agent_id=agent_id,
        spawn=args.spawn,
        connect=args.connect,
        cases=args.cases,
        report_dir=Path(args.report),
        scenario=Path(args.scenario or DEMO_SCENARIO),
        implementation=args.name,
        wall_scale=args.wall_scale,
    )
    with sigterm_as_interrupt():
        report = run(options, progress=lambda line: print(line, file=sys.stderr, flush=True))
    index, page = report.write(options.report_dir)
    counts = ", ".join(f"{k} {v}" for k, v in report.counts().items() if v)
    print(
        f"conformance {options.role} {options.name}: {counts or 'no cases run'}; "
        f"excluded {len(report.excluded)}; report {index} and {page}",
        file=sys.stderr,
    )
    return 1 if report.failed or not report.results else 0


def register(registry) -> None:
    parser = registry.add(
        "conformance",
        "run the protocol conformance kit against a gesturer or observer (docs/conformance.md)",
        _conformance,
    )
    parser.add_argument(
        "--role", required=True, choices=["gesturer", "observer"], help="the role of the implementation"
    )
    parser.add_argument("--agent-id", help="the implementation's agent id (default: the role, gesturer or observer)")
    parser.add_argument(
        "--spawn",
        metavar="COMMAND",
        help="start the implementation with this command (placeholders {endpoint}, {agent_id}, "
        "{scenario}, {store}, {python}, {peer_id}); otherwise it must already be running",
    )
    parser.add_argument(
        "--connect",
        metavar="ENDPOINT",
        help="use the router at this endpoint (default: the kit starts its own on a free port)",
    )
    parser.add_argument("--cases", metavar="PATTERNS", help="comma-separated case ids or patterns, e.g. 1.*,3.2")
    parser.add_argument("--report", default="out/conformance", metavar="DIR", help="report directory (out/conformance)")
    parser.add_argument("--scenario", help="scenario YAML for the world (default scenarios/demo.yaml)")
    parser.add_argument("--name", help="the implementation's name in the report (default: from the command)")
    parser.add_argument("--wall-scale", type=float, default=1.0, help="multiply every wall-clock bound (slow machines)")
    parser.add_argument("--list", action="store_true", help="list the cases of --role and exit")
