"""Compare two recordings of the same scenario and seed: are they the same session?

Used to check that a restructuring changed no behaviour (issue 19): record the demo before
and after, then ``.venv/bin/python tools/compare_recordings.py BEFORE.mcap AFTER.mcap``;
exit 0 when every message up to the last TaskResult is the same, 1 otherwise (the first
differences are printed).

Two runs of the same code already differ in a few fields that record the machine, not the
session, so these are left out of the comparison (each for the reason given):

- the metadata's versions and wall times (``package_version``, ``git_revision``,
  ``started_wall_ns``): the recording's own provenance;
- the lockstep reports (``world/lockstep/*``) and every ``header.seq``: how many IdleUntil
  an agent sends depends on how its wake messages were batched on arrival, and seq counts
  every message of the sender (P-2.2), lockstep included;
- wall-clock planning costs (``plan_time_ms``, "(N ms)" in log lines) and the session
  folder's path in log lines;
- a Clock re-sent byte for byte (the world re-sends the current tick's Clock when a tick
  takes long in wall time, e.g. on a loaded machine): a copy right after its original;
- everything stamped after the last TaskResult: the shutdown tail, as long as the demo
  takes to stop its processes.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections import defaultdict
from pathlib import Path

from recordings.reader import read_recording

IGNORED_METADATA = frozenset({"package_version", "git_revision", "started_wall_ns"})
WALL_MS = re.compile(r"\(\d+ ms\)")
SESSION_PATH = re.compile(r"(?<!\S)/\S*?/\d{8}-\d{6}/")


def _normalized(value):
    """``value`` without its seq numbers and wall-clock costs; a log line (foxglove.Log's
    ``message``) without its wall-clock costs and session paths."""
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if key == "plan_time_ms":
                continue
            if key == "header" and isinstance(item, dict):
                item = {k: v for k, v in item.items() if k != "seq"}
            if key == "message" and isinstance(item, str) and "level" in value:
                item = SESSION_PATH.sub("<session>/", WALL_MS.sub("(N ms)", item))
            out[key] = _normalized(item)
        return out
    if isinstance(value, list):
        return [_normalized(item) for item in value]
    return value


def _content(data: bytes):
    """A message's normalized JSON document; bytes that are not JSON (recorded as they came)
    are compared as they are."""
    try:
        return _normalized(json.loads(data))
    except (ValueError, UnicodeDecodeError):
        return {"undecodable_bytes": data.hex()}


def session_messages(path: Path) -> tuple[dict[str, list], dict[str, dict[str, str]], int]:
    """Per key, the normalized messages up to the last TaskResult; the metadata; the cut-off (ns)."""
    recording = read_recording(path)
    if not recording.complete:
        raise SystemExit(f"compare_recordings: {path} is incomplete: {recording.error}")
    results = [m.publish_time_ns for m in recording.messages if m.schema_name == "anchoring.TaskResult"]
    cutoff_ns = max(results, default=max((m.publish_time_ns for m in recording.messages), default=0))
    by_key: dict[str, list] = defaultdict(list)
    for message in recording.messages:
        if message.publish_time_ns > cutoff_ns or "/world/lockstep/" in message.key:
            continue
        item = (message.publish_time_ns, _content(message.data))
        if message.key.endswith("/world/clock") and by_key[message.key] and by_key[message.key][-1] == item:
            continue
        by_key[message.key].append(item)
    metadata = {
        name: {k: v for k, v in fields.items() if k not in IGNORED_METADATA}
        for name, fields in recording.metadata.items()
        if name == "anchoring.session"
    }
    return by_key, metadata, cutoff_ns


def compare(before: Path, after: Path, show: int = 5) -> list[str]:
    """The differences, as lines (empty: the same session)."""
    return _differences(*session_messages(before), *session_messages(after), show=show)


def _differences(a, meta_a, cut_a, b, meta_b, cut_b, show: int = 5) -> list[str]:
    problems = []
    if cut_a != cut_b:
        problems.append(f"last TaskResult at {cut_a} ns against {cut_b} ns")
    if meta_a != meta_b:
        problems.append(f"session metadata differs: {meta_a} against {meta_b}")
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key, []), b.get(key, [])
        if x == y:
            continue
        problems.append(f"{key}: {len(x)} against {len(y)} messages")
        shown = 0
        for index, (p, q) in enumerate(zip(x, y)):
            if p != q and shown < show:
                problems.append(f"  #{index}: {json.dumps(p)[:400]}")
                problems.append(f"      vs {json.dumps(q)[:400]}")
                shown += 1
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    args = parser.parse_args(argv)
    for path in (args.before, args.after):
        if not path.is_file():
            print(f"compare_recordings: {path} not found", file=sys.stderr)
            return 2
    a, meta_a, cutoff = session_messages(args.before)
    problems = _differences(a, meta_a, cutoff, *session_messages(args.after))
    count = sum(len(v) for v in a.values())
    if problems:
        print("\n".join(problems))
        print(f"DIFFERENT: {len([p for p in problems if not p.startswith(' ')])} difference(s)")
        return 1
    print(f"same session: {count} messages on {len(a)} keys up to {cutoff / 1e9:.2f} s sim are identical")
    return 0


if __name__ == "__main__":
    sys.exit(main())
