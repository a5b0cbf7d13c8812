"""Recording subcommands: `record`, `info`, `validate`, `replay`, `analyze`, `evaluate`."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from protocol.bus_config import add_bus_arguments


def _bus(args: argparse.Namespace):
    from protocol.bus_config import bus_config_from_args
    from protocol.zenoh_bus import ZenohBus

    return ZenohBus(bus_config_from_args(args, os.environ))


def _record(args: argparse.Namespace) -> int:
    from protocol.shutdown import stop_on_signals
    from protocol.version import package_version
    from recordings.recorder_node import git_revision, run_recorder
    from recordings.session_writer import SessionWriter

    stop = stop_on_signals()
    out = Path(args.out)
    writer = SessionWriter.create(out, flush_period_s=args.flush_period_s)
    metadata = {
        "package_version": package_version(),
        "git_revision": git_revision(Path(__file__).resolve().parents[1]),
        "started_wall_ns": str(time.time_ns()),
    }
    if args.scenario:
        scenario_path = Path(args.scenario)
        metadata["scenario"] = str(scenario_path)
        writer.add_attachment(scenario_path.name, "application/yaml", scenario_path.read_bytes(), time.time_ns())
    writer.add_metadata("anchoring.session", metadata)
    with _bus(args) as bus:
        run_recorder(bus, writer, stop)
    print(f"recording written to {out}")
    return 0


def _read(path: str):
    from recordings.reader import read_recording

    if not Path(path).is_file():
        print(f"{path}: no such file", file=sys.stderr)
        return None
    recording = read_recording(path)
    if not recording.complete:
        print(
            f"{path}: truncated ({recording.error}); recovered {len(recording.messages)} messages, "
            f"{recording.recovered_bytes} of {recording.total_bytes} bytes",
            file=sys.stderr,
        )
    return recording


def _info(args: argparse.Namespace) -> int:
    from recordings.info import info_dict, info_text

    recording = _read(args.file)
    if recording is None:
        return 2
    print(
        json.dumps(info_dict(recording), indent=2) if args.json else info_text(recording),
        end="" if not args.json else "\n",
    )
    return 0


def _validate(args: argparse.Namespace) -> int:
    from recordings.validate import validate_recording

    recording = _read(args.file)
    if recording is None:
        return 2
    report = validate_recording(recording)
    for key, count in sorted(report.failures.items()):
        print(f"FAIL {key}: {count} message(s), e.g. {report.examples[key]}")
    for key, count in sorted(report.undecodable.items()):
        print(f"raw  {key}: {count} undecodable message(s), recorded raw and flagged")
    print(f"checked {report.checked} messages: {sum(report.failures.values())} failed schema validation")
    return 0 if report.ok else 1


def _replay(args: argparse.Namespace) -> int:
    import signal
    import threading

    from protocol.shutdown import stop_on_signals
    from recordings.replay import replay, select_messages

    recording = _read(args.file)
    if recording is None:
        return 2
    messages = select_messages(recording, args.keys, args.start_offset)
    stop = stop_on_signals()
    resume = None
    if args.start_paused:
        resume = threading.Event()
        signal.signal(signal.SIGUSR1, lambda *_: resume.set())
        print(f"paused: send SIGUSR1 to {os.getpid()} to start", file=sys.stderr, flush=True)
    rate = None if args.rate == "max" else float(args.rate)
    with _bus(args) as bus:
        stats = replay(messages, bus, stop, rate=rate, loop=args.loop, resume=resume)
    print(f"replayed {stats.published} messages ({stats.loops} full pass(es))")
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from recordings.analyze import analyze_recording, report_text

    recording = _read(args.file)
    if recording is None:
        return 2
    out = Path(args.out) if args.out else Path(args.file).with_suffix("").parent / (Path(args.file).stem + "-analysis")
    report = analyze_recording(recording, None if args.no_figures else out)
    if args.no_figures and args.out:
        out.mkdir(parents=True, exist_ok=True)
        (out / "report.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(report, indent=2) if args.json else report_text(report), end="\n" if args.json else "")
    if not args.no_figures or args.out:
        print(f"report: {out / 'report.json'}", file=sys.stderr)
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from recordings.evaluate import evaluate_recording, evaluation_text

    recording = _read(args.file)
    if recording is None:
        return 2
    report = evaluate_recording(recording, seed=args.seed, store_path=args.store)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(report, indent=2) if args.json else evaluation_text(report), end="\n" if args.json else "")
    return 0 if report["same_decisions"] else 1


def register(registry) -> None:
    record = registry.add("record", "record every message under the root to one MCAP file", _record)
    record.add_argument("--out", required=True, help="MCAP file to write")
    record.add_argument("--scenario", help="scenario file to attach and name in the metadata")
    record.add_argument("--flush-period-s", type=float, default=0.5, help="finish a chunk at least this often")
    add_bus_arguments(record)

    info = registry.add("info", "summarize a recording: duration, keys, rates (like ros2 bag info)", _info)
    info.add_argument("file", metavar="FILE")
    info.add_argument("--json", action="store_true")

    validate = registry.add("validate", "check every recorded message against its embedded JSON Schema", _validate)
    validate.add_argument("file", metavar="FILE")

    replay = registry.add("replay", "republish a recording on Zenoh with its recorded timing", _replay)
    replay.add_argument("file", metavar="FILE")
    replay.add_argument("--rate", default="1.0", help="speed factor, or 'max'")
    replay.add_argument("--keys", metavar="PATTERN", help="only keys matching this key expression")
    replay.add_argument("--start-offset", type=float, default=0.0, metavar="S", help="skip the first S seconds")
    replay.add_argument("--loop", action="store_true")
    replay.add_argument("--start-paused", action="store_true", help="wait for SIGUSR1 before publishing")
    add_bus_arguments(replay)

    analyze = registry.add(
        "analyze", "report and figures of one session: outcome from truth, times, predictions, messages", _analyze
    )
    analyze.add_argument("file", metavar="FILE")
    analyze.add_argument("--out", metavar="DIR", help="where report.json and the figures go (default: FILE-analysis/)")
    analyze.add_argument("--json", action="store_true", help="print the whole report as JSON")
    analyze.add_argument("--no-figures", action="store_true", help="skip the figures (report.json only with --out)")

    evaluate = registry.add(
        "evaluate",
        "re-run the observer's perception on a recording and compare with truth and "
        "with what it decided (exit 1 when a decision differs)",
        _evaluate,
    )
    evaluate.add_argument("file", metavar="FILE")
    evaluate.add_argument("--store", metavar="ANCHORS_JSON", help="an anchor store with models for detections")
    evaluate.add_argument("--seed", type=int, default=0, help="seed of the perception's randomness (RANSAC)")
    evaluate.add_argument("--out", metavar="FILE", help="also write the report as JSON")
    evaluate.add_argument("--json", action="store_true", help="print the whole report as JSON")
