"""Measure the observer's heading promise (docs/observer.md, "What the intents do"): when a
gesture starts, the gesturer is in the observer's view, its bearing at most 15 deg off the
observer's heading (the final heading is beta turned back towards the GA by at most 15 deg),
well inside the camera's half field of view.

From truth in session recordings: at every GestureStart the observer's and the gesturer's
poses, the gesturer's bearing off the observer's heading and their distance. Usage:
``.venv/bin/python tools/observer_heading.py DIR_OR_MCAP ...`` (a campaign's sessions folder
is searched for ``*.mcap``); prints one line per gesture and a summary, ``--json`` the rows.
The camera's half field of view comes from the ``--half-fov-deg`` flag (default 28.5, the
simulated observer's 57 deg).
"""

from __future__ import annotations

import argparse
import bisect
import json
import math
import sys
from pathlib import Path

import numpy as np

from protocol.messages import GestureStart
from recordings.analyze import robot_tracks
from recordings.reader import read_recording
from recordings.session_data import load_session


def _pose_at(track: list[tuple[int, float, float, float]], stamp_ns: int) -> tuple[float, float, float] | None:
    """The last truth pose at or before ``stamp_ns``."""
    stamps = [t[0] for t in track]
    index = bisect.bisect_right(stamps, stamp_ns) - 1
    return None if index < 0 else track[index][1:]


def gesture_rows(path: Path) -> list[dict]:
    """One row per GestureStart of the recording: bearing offset (deg) and distance (m)."""
    data = load_session(read_recording(path))
    tracks = robot_tracks(data)
    rows = []
    for item in data.link:
        message = item.message
        if not isinstance(message, GestureStart):
            continue
        ga = _pose_at(tracks.get(message.header.sender, []), item.stamp_ns)
        oa = _pose_at(tracks.get("observer", []), item.stamp_ns)
        if ga is None or oa is None:
            continue
        bearing = math.atan2(ga[1] - oa[1], ga[0] - oa[0])
        offset = math.degrees(math.remainder(bearing - oa[2], math.tau))
        rows.append(
            {
                "recording": path.name,
                "round": message.round,
                "attempt": message.attempt,
                "offset_deg": round(offset, 2),
                "distance_m": round(math.dist(ga[:2], oa[:2]), 3),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("paths", nargs="+", type=Path)
    parser.add_argument("--half-fov-deg", type=float, default=28.5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    files = [f for p in args.paths for f in (sorted(p.rglob("*.mcap")) if p.is_dir() else [p])]
    missing = [str(f) for f in files if not f.exists()]
    if missing or not files:
        print(f"error: no recordings at {', '.join(missing) or args.paths}", file=sys.stderr)
        return 2
    rows = [row for f in files for row in gesture_rows(f)]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    if not rows:
        print(f"{len(files)} recordings, no GestureStart")
        return 0
    offsets = np.abs([r["offset_deg"] for r in rows])
    distances = np.array([r["distance_m"] for r in rows])
    within_15 = int(np.sum(offsets <= 15.0))
    in_view = int(np.sum(offsets <= args.half_fov_deg))
    print(
        f"{len(rows)} gestures in {len(files)} recordings: |offset| median {np.median(offsets):.1f} deg, "
        f"p90 {np.percentile(offsets, 90):.1f}, max {offsets.max():.1f}; <= 15 deg: {within_15}/{len(rows)}; "
        f"in the {2 * args.half_fov_deg:.0f} deg view: {in_view}/{len(rows)}; distance median "
        f"{np.median(distances):.2f} m, min {distances.min():.2f} m"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
