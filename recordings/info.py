"""`anchoring info FILE`: what a recording holds, like `ros2 bag info` (duration, keys, rates)."""

from __future__ import annotations

from collections import defaultdict
from datetime import UTC, datetime

from recordings.reader import Recording


def info_dict(recording: Recording) -> dict:
    per_key: dict[str, dict] = defaultdict(
        lambda: {"count": 0, "schema": "", "undecodable": 0, "first": None, "last": None}
    )
    for message in recording.messages:
        entry = per_key[message.key]
        entry["count"] += 1
        entry["undecodable"] += message.undecodable
        entry["schema"] = entry["schema"] or message.schema_name
        entry["first"] = message.log_time_ns if entry["first"] is None else entry["first"]
        entry["last"] = message.log_time_ns
    start = min((m.log_time_ns for m in recording.messages), default=0)
    end = max((m.log_time_ns for m in recording.messages), default=0)
    keys = {}
    for key in sorted(per_key):
        entry = per_key[key]
        span_s = (entry["last"] - entry["first"]) / 1e9
        rate = (entry["count"] - 1) / span_s if entry["count"] > 1 and span_s > 0 else 0.0
        keys[key] = {
            "messages": entry["count"],
            "schema": entry["schema"],
            "rate_hz": round(rate, 2),
            "undecodable": entry["undecodable"],
        }
    return {
        "file": str(recording.path),
        "complete": recording.complete,
        "error": recording.error,
        "recovered_bytes": recording.recovered_bytes,
        "total_bytes": recording.total_bytes,
        "messages": len(recording.messages),
        "start_ns": start,
        "end_ns": end,
        "duration_s": round((end - start) / 1e9, 3),
        "keys": keys,
        "metadata": recording.metadata,
        "attachments": [name for name, _, _ in recording.attachments],
    }


def _iso(ns: int) -> str:
    return datetime.fromtimestamp(ns / 1e9, tz=UTC).isoformat(timespec="milliseconds") if ns else "-"


def info_text(recording: Recording) -> str:
    info = info_dict(recording)
    lines = [
        f"file:        {info['file']}",
        f"status:      {'complete' if info['complete'] else 'TRUNCATED: ' + str(info['error'])}"
        + ("" if info["complete"] else f" (recovered {info['recovered_bytes']} of {info['total_bytes']} bytes)"),
        f"duration:    {info['duration_s']} s",
        f"start:       {_iso(info['start_ns'])}",
        f"end:         {_iso(info['end_ns'])}",
        f"messages:    {info['messages']}",
        f"attachments: {', '.join(info['attachments']) or '-'}",
        "keys:",
    ]
    width = max((len(k) for k in info["keys"]), default=10)
    for key, entry in info["keys"].items():
        flag = f"  ({entry['undecodable']} undecodable)" if entry["undecodable"] else ""
        lines.append(
            f"  {key:<{width}}  {entry['messages']:>7} msgs  {entry['rate_hz']:>8.2f} Hz"
            f"  {entry['schema'] or '-'}{flag}"
        )
    for name, values in info["metadata"].items():
        lines.append(f"metadata {name}: " + ", ".join(f"{k}={v}" for k, v in sorted(values.items()) if k != "per_key"))
    return "\n".join(lines) + "\n"
