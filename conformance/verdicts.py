"""Verdicts, per-case results and the transcript of one case. Pure (no transport).

A case starts OK and can only get worse: NON-STRICT (a SHOULD not met, or a MUST met in a way
the spec describes less precisely than it could, e.g. a different error code), INFORMATIONAL
(nothing wrong, something worth reading), UNIMPLEMENTED (an optional, MAY feature is absent),
FAILED (a MUST is broken). The worst of what a case noted is its verdict.
"""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass, field
from typing import Any


class Verdict(str, enum.Enum):
    OK = "OK"
    INFORMATIONAL = "INFORMATIONAL"
    UNIMPLEMENTED = "UNIMPLEMENTED"
    NON_STRICT = "NON-STRICT"
    FAILED = "FAILED"

    @property
    def rank(self) -> int:
        return _RANK[self]


_RANK = {Verdict.OK: 0, Verdict.INFORMATIONAL: 1, Verdict.UNIMPLEMENTED: 2, Verdict.NON_STRICT: 3, Verdict.FAILED: 4}


class CaseEnded(Exception):
    """Raised inside a case to end it at once with ``verdict`` (FAILED, UNIMPLEMENTED)."""

    def __init__(self, verdict: Verdict, reason: str) -> None:
        super().__init__(reason)
        self.verdict = verdict
        self.reason = reason


@dataclass
class TranscriptLine:
    """One message seen or sent by the kit during a case (or a note)."""

    sim_s: float
    direction: str  # "->" sent by the kit, "<-" received, "--" a note
    key: str
    kind: str
    text: str

    def as_dict(self) -> dict[str, Any]:
        return {
            "sim_s": round(self.sim_s, 3),
            "dir": self.direction,
            "key": self.key,
            "kind": self.kind,
            "text": self.text,
        }


def short_json(payload: bytes, limit: int = 400) -> str:
    """A payload as one line for the transcript, cut at ``limit`` characters."""
    if len(payload) > 4 * limit:
        return f"<{len(payload)} bytes> " + payload[:limit].decode("utf-8", "replace") + " ..."
    try:
        text = json.dumps(json.loads(payload), separators=(",", ":"))
    except (ValueError, UnicodeDecodeError):
        text = payload.decode("utf-8", "replace")
    return text if len(text) <= limit else text[:limit] + " ..."


@dataclass
class Findings:
    """What a running case has noted so far: the worst verdict and every reason."""

    notes: list[tuple[Verdict, str]] = field(default_factory=list)

    def note(self, verdict: Verdict, reason: str) -> None:
        self.notes.append((verdict, reason))

    def verdict(self) -> Verdict:
        return max((v for v, _ in self.notes), key=lambda v: v.rank, default=Verdict.OK)

    def reason(self) -> str:
        worst = self.verdict()
        ordered = [r for v, r in self.notes if v is worst] + [
            f"({v.value}) {r}" for v, r in self.notes if v is not worst
        ]
        return "; ".join(ordered)


@dataclass
class CaseResult:
    case_id: str
    title: str
    statements: tuple[str, ...]
    verdict: Verdict
    reason: str
    duration_s: float
    transcript: list[TranscriptLine] = field(default_factory=list)

    def as_dict(self, with_transcript: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {
            "title": self.title,
            "verdict": self.verdict.value,
            "reason": self.reason,
            "duration_s": round(self.duration_s, 3),
            "statements": list(self.statements),
        }
        if with_transcript:
            out["transcript"] = [line.as_dict() for line in self.transcript]
        return out
