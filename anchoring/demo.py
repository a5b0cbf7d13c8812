"""`anchoring demo`: one whole anchoring session, every part its own OS process on loopback.

A Zenoh router, the recorder, the world, the gesturer and the observer start as separate
processes (anchoring/session.py), with ``--view`` also the live view for Foxglove; the demo
plays the operator: it sends the scenario's tasks to the observer (pick up the car through
the gesture dialogue, let the experimenter shuffle the objects, pick it up again by its
stored model), prints the dialogue as it happens, judges from ground truth whether the right
object was picked, stops everything and prints a summary.
Exit status 0 only if every task succeeded with the right object and no process crashed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _say(text: str) -> None:
    print(f"[demo] {text}", flush=True)


def _human_summary(summary: dict) -> str:
    lines = [
        f"demo {'SUCCEEDED' if summary['success'] else 'FAILED'}: {len(summary['tasks'])} task(s), "
        f"{summary['wall_time_s']:.1f} s wall, {summary['sim_time_s']:.1f} s simulated"
    ]
    for task in summary["tasks"]:
        judged = {True: "right object", False: "WRONG object", None: "nothing picked"}[task["picked_correct"]]
        action = task.get("action", "pick_up").replace("_", " ")
        where = task.get("placed_at_m")
        placed = "" if where is None else f" (put {task['placed_symbol']!r} down at ({where[0]:.2f}, {where[1]:.2f}))"
        lines.append(
            f"  {action} {task['symbol']!r}{placed}: {'ok' if task['success'] else 'failed'}, "
            f"{'with' if task['used_gesture'] else 'without'} a gesture, {task['attempts']} attempt(s), "
            f"{task['rounds']} round(s), {task['sim_time_s']:.1f} s sim, {judged} (from truth)"
            + (f" - {task['reason']}" if task["reason"] else "")
        )
    for problem in summary["crashed"] + ([summary["error"]] if summary["error"] else []):
        lines.append(f"  problem: {problem}")
    lines.append(f"  recording: {summary['mcap']}")
    if summary.get("view"):
        lines.append(f"  live view: {summary['view']} (stopped with the session)")
    if summary.get("analysis"):
        lines.append(f"  analysis:  {summary['analysis']}")
    lines.append(f"  logs:      {summary['logs']}")
    return "\n".join(lines)


def _analyze(mcap: Path, out_dir: Path) -> str:
    """`anchoring analyze` on the session's recording; where its report went, or why not."""
    from recordings.analyze import analyze_recording
    from recordings.reader import read_recording

    _say("analyzing the recording (anchoring analyze)")
    try:
        analyze_recording(read_recording(mcap), out_dir)
    except Exception as error:  # noqa: BLE001 - the session's outcome stands; say why there is no analysis
        return f"failed: {type(error).__name__}: {error}"
    return str(out_dir / "report.json")


def demo_command(args: argparse.Namespace) -> int:
    from anchoring.processes import sigterm_as_interrupt
    from anchoring.session import SessionConfig, SessionRunner, write_summary
    from world_sim.scenario import ScenarioError

    session_dir = Path(args.out) / time.strftime("%Y%m%d-%H%M%S")
    try:
        runner = SessionRunner(
            SessionConfig(
                scenario_path=Path(args.scenario),
                rate=args.rate,
                out_dir=session_dir,
                observer_args=["--store", str(session_dir / "anchors.json")],
                view_port=args.view_port if args.view else None,
                secure=not args.no_auth,
            ),
            _say,
        )
    except (ScenarioError, OSError) as error:
        print(f"demo: {error}", file=sys.stderr)
        return 2
    _say(f"scenario {args.scenario}, rate {args.rate}; logs, recording and anchors in {session_dir}")
    with sigterm_as_interrupt():  # SIGTERM stops every process and closes the recording, as Ctrl-C does
        summary = runner.run()
    if not args.no_analysis and Path(summary["mcap"]).exists():
        summary["analysis"] = _analyze(Path(summary["mcap"]), session_dir / "analysis")
    text = write_summary(summary, Path(args.summary_json) if args.summary_json else session_dir / "summary.json")
    if args.json:
        print(text)
    else:
        print(_human_summary(summary), flush=True)
    return 0 if summary["success"] else 1


def register_demo(registry) -> None:
    parser = registry.add(
        "demo", "run a whole anchoring session: router, recorder, world, gesturer, observer", demo_command
    )
    parser.add_argument("--scenario", default="scenarios/demo.yaml", help="scenario file (scenarios/demo.yaml)")
    parser.add_argument(
        "--rate", default="max", help="real-time factor, e.g. 1, or 'max' (default: as fast as lockstep allows)"
    )
    parser.add_argument("--out", default="out/demo", help="a folder per session goes here (out/demo)")
    parser.add_argument("--summary-json", metavar="PATH", help="write the summary here (default: the session folder)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON instead of text")
    parser.add_argument("--no-analysis", action="store_true", help="skip `anchoring analyze` of the recording")
    parser.add_argument("--view", action="store_true", help="serve the session live to Foxglove (`anchoring view`)")
    parser.add_argument(
        "--no-auth", action="store_true", help="no authentication nor access control on the router (docs/security.md)"
    )
    parser.add_argument("--view-port", type=int, default=8765, help="the live view's WebSocket port (0: any free one)")
