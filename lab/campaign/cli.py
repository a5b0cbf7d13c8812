"""`anchoring campaign run|report|compare` and `anchoring bench campaign`.

Every bad argument (unknown family or planner, N < 1, an unwritable output folder, an
unreachable scheduler) is one line on stderr and exit status 2, before any session starts.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _fail(command: str, error: Exception) -> int:
    print(f"campaign {command}: {error}", file=sys.stderr)
    return 2


def _options(args: argparse.Namespace):
    from lab.campaign.runner import RunOptions, default_workers
    from lab.campaign.spec import SpecError

    workers = args.workers if args.workers is not None else default_workers()
    if workers < 1:
        raise SpecError(f"--workers: at least 1, got {workers}")
    if args.scheduler and args.workers is not None:
        raise SpecError("--workers: not with --scheduler (the cluster has its own workers)")
    if args.min_rtf <= 0:
        raise SpecError(f"--min-rtf: must be > 0, got {args.min_rtf}")
    if args.wall_base_s <= 0:
        raise SpecError(f"--wall-base-s: must be > 0, got {args.wall_base_s}")
    return RunOptions(
        out_dir=Path(args.out),
        workers=workers,
        scheduler=args.scheduler,
        resume=args.resume,
        wall_base_s=args.wall_base_s,
        wall_per_sim_s=1.0 / args.min_rtf,
    )


def _planner_pairs(spec) -> list[str]:
    return [f"{g}/{o}" for g in spec.gesturer_planners for o in spec.observer_planners]


def _run_and_report(args: argparse.Namespace, command: str) -> int:
    from anchoring.processes import sigterm_as_interrupt
    from lab.campaign.compare import write_comparison
    from lab.campaign.report import write_report
    from lab.campaign.rows import read_rows
    from lab.campaign.runner import check_out_dir, connect, run_campaign
    from lab.campaign.spec import SpecError, build_spec

    try:
        spec = build_spec(args.family, args.n, args.first_seed, args.gesturer_planner, args.observer_planner)
        options = _options(args)
        check_out_dir(options.out_dir, options.resume, spec.sessions())
        client, cluster = connect(options) if args.scheduler else (None, None)
    except SpecError as error:
        return _fail(command, error)
    (options.out_dir / "campaign.json").write_text(
        json.dumps(
            {
                "command": command,
                "families": spec.families,
                "n": spec.n,
                "first_seed": spec.first_seed,
                "planner_pairs": _planner_pairs(spec),
                "workers": None if options.scheduler else options.workers,
                "scheduler": options.scheduler,
                "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
            },
            indent=2,
        )
        + "\n",
        encoding="utf-8",
    )
    sessions = len(spec.sessions())
    where = options.scheduler or f"a local cluster of {options.workers} worker process(es)"
    print(f"[campaign] {sessions} sessions ({', '.join(spec.families)}, n={spec.n}) on {where}", file=sys.stderr)
    with sigterm_as_interrupt():
        try:
            result = run_campaign(spec, options, client)
        except SpecError as error:
            return _fail(command, error)
    rows = read_rows(options.out_dir / "rows")
    if rows:
        report = write_report(options.out_dir, rows)
        pairs = _planner_pairs(spec)
        if command == "compare" and len(pairs) > 1:
            write_comparison(options.out_dir, rows, pairs)
        overall = report["overall"]
        print(
            f"[campaign] {'interrupted' if result.interrupted else 'done'}: {result.finished} sessions run now, "
            f"{result.skipped} resumed, {result.wall_s:.0f} s; {overall['tasks']} tasks, success "
            f"{overall['success_rate']} [{overall['wilson_low']}, {overall['wilson_high']}]; "
            f"report in {options.out_dir / 'report.md'}",
            file=sys.stderr,
        )
    if cluster is not None:
        cluster.close()
    return 130 if result.interrupted else 0


def _run(args: argparse.Namespace) -> int:
    return _run_and_report(args, "run")


def _compare(args: argparse.Namespace) -> int:
    if args.gesturer_planner is None and args.observer_planner is None:
        return _fail("compare", ValueError("give --gesturer-planner and/or --observer-planner with several planners"))
    return _run_and_report(args, "compare")


def _report(args: argparse.Namespace) -> int:
    from lab.campaign.compare import write_comparison
    from lab.campaign.report import write_report
    from lab.campaign.rows import read_rows

    out = Path(args.directory)
    rows = read_rows(out / "rows")
    if not rows:
        return _fail("report", FileNotFoundError(f"no rows under {out / 'rows'}"))
    if args.reread:
        try:
            rows = _reread(out / "rows", rows)
        except (OSError, ValueError) as error:
            return _fail("report", error)
    report = write_report(out, rows)
    pairs = report["planner_pairs"]
    if len(pairs) > 1:
        reference = "expected-time/expected-time"
        ordered = ([reference] if reference in pairs else []) + [p for p in pairs if p != reference]
        write_comparison(out, rows, ordered)
    print(f"wrote {out / 'report.json'}, {out / 'report.md'} and plots/ from {len(rows)} rows", file=sys.stderr)
    return 0


def _reread(rows_dir: Path, rows: list[dict]) -> list[dict]:
    """Every session's rows derived again from its folder and written back in place."""
    from lab.campaign.rows import write_rows
    from lab.campaign.session_job import reread_session

    by_session: dict[str, list[dict]] = {}
    for row in rows:
        by_session.setdefault(row["session"], []).append(row)
    out: list[dict] = []
    for index, (name, old) in enumerate(sorted(by_session.items()), start=1):
        print(f"[{index}/{len(by_session)}] re-reading {name}", file=sys.stderr)
        new = reread_session(old[0])
        write_rows(rows_dir, name, new)
        out.extend(new)
    return out


def _bench(args: argparse.Namespace) -> int:
    from lab.campaign.bench import run_campaign_benchmark

    result = run_campaign_benchmark(args.n, Path(args.out), args.family)
    print(json.dumps(result, indent=None if args.json else 2))
    return 0


def _add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--family", required=True, help="family or families, comma-separated")
    parser.add_argument("--n", type=int, required=True, help="sessions per family (and planner pair)")
    parser.add_argument("--first-seed", type=int, default=0, help="seeds are FIRST..FIRST+N-1 (default 0)")
    parser.add_argument("--workers", type=int, help="worker processes of the local cluster (default: half the cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--gesturer-planner", help="expected-time, max-probability, stay (comma-separated)")
    parser.add_argument("--observer-planner", help="expected-time, nearest, stay (comma-separated)")
    parser.add_argument("--out", required=True, metavar="DIR", help="the campaign's folder")
    parser.add_argument("--resume", action="store_true", help="skip the sessions whose rows are already in DIR")
    parser.add_argument(
        "--wall-base-s", type=float, default=120.0, help="wall seconds a session has for start-up and stop (120)"
    )
    parser.add_argument(
        "--min-rtf",
        type=float,
        default=0.5,
        help="slowest real-time factor accepted: beyond base + sim / this the session is hung (0.5)",
    )


def register(registry) -> None:
    group = registry.add_group("campaign", "Monte-Carlo campaigns of whole sessions (lab/campaign)")
    run = group.add_parser("run", help="run N sessions per family, one row per task, and the report")
    _add_run_arguments(run)
    run.set_defaults(handler=_run)
    compare = group.add_parser("compare", help="the same seeds under each planner: paired differences")
    _add_run_arguments(compare)
    compare.set_defaults(handler=_compare)
    report = group.add_parser("report", help="rebuild report.json, report.md and plots from DIR's rows")
    report.add_argument("directory", metavar="DIR")
    report.add_argument(
        "--reread",
        action="store_true",
        help="derive every session's rows again from its folder (summary, scenario, recording) with the current"
        " extractor and classifier, and write them back",
    )
    report.set_defaults(handler=_report)

    bench = registry.add_bench(
        "campaign", "sessions per hour with 1 and 2 workers, start-up, session RTF, peak memory", _bench
    )
    bench.add_argument("--n", type=int, default=2, help="sessions per worker count (2)")
    bench.add_argument("--family", default="demo-like", help="family of the sessions (demo-like)")
    bench.add_argument("--out", default="out/bench-campaign", help="where the sessions go (out/bench-campaign)")
