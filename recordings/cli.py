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


def _open_view(args: argparse.Namespace):
    """The FoxgloveBridge on --host/--port, or None after one clear line (port taken...)."""
    from protocol.bus_config import bus_config_from_args
    from protocol.keys import Keys
    from recordings.view import FoxgloveBridge

    try:
        keys = Keys(bus_config_from_args(args, os.environ).root)
        return FoxgloveBridge(host=args.host, port=args.port, keys=keys)
    except Exception as error:  # noqa: BLE001 - the SDK raises its own types; say what failed in one line
        print(f"view: cannot serve on {args.host}:{args.port}: {error}", file=sys.stderr)
        return None


def _view(args: argparse.Namespace) -> int:
    from protocol.shutdown import stop_on_signals
    from protocol.zenoh_bus import BusUnavailable
    from recordings.view_node import run_view

    stop = stop_on_signals()
    bridge = _open_view(args)
    if bridge is None:
        return 1
    try:
        with _bus(args) as bus:
            run_view(bus, bridge, stop, host=args.host)
    except BusUnavailable as error:
        print(f"view: {error}", file=sys.stderr)
        return 1
    finally:
        bridge.close()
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
    if args.no_bus and not args.view:
        print("replay: --no-bus without --view would do nothing", file=sys.stderr)
        return 2
    bridge = _open_view(args) if args.view else None
    if args.view and bridge is None:
        return 1
    if bridge is not None:
        print(f"view ready: ws://{args.host}:{bridge.port} (Foxglove: Open connection, Foxglove WebSocket)", flush=True)
    try:
        if args.no_bus:
            stats = replay(messages, None, stop, rate=rate, loop=args.loop, resume=resume, view=bridge)
        else:
            with _bus(args) as bus:
                stats = replay(messages, bus, stop, rate=rate, loop=args.loop, resume=resume, view=bridge)
    finally:
        if bridge is not None:
            bridge.close()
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


def _layout(args: argparse.Namespace) -> int:
    from recordings.foxglove_layout import layout_text

    text = layout_text(args.root)
    if args.write:
        Path(args.write).write_text(text, encoding="utf-8")
        print(f"wrote the Foxglove layout to {args.write}")
    else:
        print(text, end="")
    return 0


def _add_view_arguments(parser: argparse.ArgumentParser) -> None:
    from recordings.view import DEFAULT_VIEW_PORT

    parser.add_argument("--port", type=int, default=DEFAULT_VIEW_PORT, help="WebSocket port (0: any free one)")
    parser.add_argument("--host", default="127.0.0.1", help="address to serve on (0.0.0.0 in a container)")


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
    replay.add_argument("--view", action="store_true", help="also serve it to Foxglove, as `anchoring view` does")
    replay.add_argument("--no-bus", action="store_true", help="with --view: serve only, publish nothing on Zenoh")
    _add_view_arguments(replay)
    add_bus_arguments(replay)

    view = registry.add(
        "view",
        "serve the running session live to Foxglove (a Foxglove WebSocket server bridging every key)",
        _view,
    )
    _add_view_arguments(view)
    add_bus_arguments(view)

    layout = registry.add("layout", "print or write the project's Foxglove layout (docs/foxglove-layout.json)", _layout)
    layout.add_argument("--write", metavar="FILE", help="write it to FILE instead of printing it")
    layout.add_argument("--root", default="anchoring", help="key-expression root of the topics (anchoring)")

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
