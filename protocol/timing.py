"""The dialogue's deadlines and limits: the one source of the table in docs/protocol.md
(Section 5, "Deadlines", P-5.10), read by both agents' settings and by the conformance kit.

Every deadline is in simulation seconds and is run by one party, the one that waits: it starts
when the named message is sent (the waiting party's own message) or taken in (the other's),
and it expires strictly after ``seconds`` have passed. ``DEADLINES`` is the table row by row;
tests/protocol/test_timing.py checks that docs/protocol.md shows exactly this table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

SHOW_REPLY_S = 10.0
"""Step 1: the observer waits this long for the ShowReply (P-5.2)."""
READY_TO_POINT_S = 900.0
"""Steps 2 and 8: from ShowReply(accepted) or Replan to ReadyToPoint, both sides (P-5.3, P-5.8)."""
PLEASE_POINT_S = 900.0
"""Step 3: the gesturer waits this long at its pointing pose for the observer's next step."""
GESTURE_START_S = 30.0
"""Step 4: from PleasePoint to GestureStart (P-5.5)."""
POINTING_DONE_S = 60.0
"""Step 5: from GestureStart to PointingDone, hold included (P-5.5)."""
OBSERVATION_RESULT_S = 60.0
"""Step 6: the gesturer waits this long after PointingDone for the ObservationResult (P-5.6)."""
NEXT_STEP_S = 900.0
"""Step 7: after an ObservationResult, the gesturer waits this long for PleasePoint, Replan or
ConversationEnd (the observer may relocate meanwhile)."""

ATTEMPTS_PER_ROUND = 3
"""Gestures per round (P-5.7)."""
ROUNDS = 3
"""Rounds per conversation (P-5.8)."""

CLOCK_JUMP_LIMIT_S = 86_400.0
"""An agent refuses a Clock of its current epoch more than this far (simulation seconds) ahead of
the last one it took (P-4.16): no session runs a day, and an honest world that raced ahead of an
idle agent stays far below it (a stalled agent is dropped from the lockstep at its lease)."""

Party = Literal["gesturer", "observer"]


@dataclass(frozen=True)
class Deadline:
    """One row of the deadline table: ``runs`` waits, from ``starts``, for ``waits_for``."""

    step: str
    runs: Party
    starts: str
    waits_for: str
    seconds: float
    on_expiry: str
    statement: str


DEADLINES: tuple[Deadline, ...] = (
    Deadline(
        "1",
        "observer",
        "it sends ShowRequest",
        "ShowReply",
        SHOW_REPLY_S,
        "ConversationEnd(aborted); the task fails",
        "P-5.2",
    ),
    Deadline(
        "2",
        "observer",
        "it takes in ShowReply(accepted)",
        "ReadyToPoint(round 1)",
        READY_TO_POINT_S,
        "ConversationEnd(aborted)",
        "P-5.3",
    ),
    Deadline(
        "2",
        "gesturer",
        "it sends ShowReply(accepted)",
        "its own ReadyToPoint(round 1)",
        READY_TO_POINT_S,
        "ConversationEnd(failed)",
        "P-5.3",
    ),
    Deadline(
        "3",
        "gesturer",
        "it sends ReadyToPoint",
        "PleasePoint, Replan or ConversationEnd",
        PLEASE_POINT_S,
        "ConversationEnd(aborted)",
        "P-5.4",
    ),
    Deadline(
        "4",
        "observer",
        "it sends PleasePoint",
        "GestureStart",
        GESTURE_START_S,
        "the attempt failed with `timeout` (P-5.7 to P-5.9)",
        "P-5.6",
    ),
    Deadline(
        "4",
        "gesturer",
        "it takes in PleasePoint",
        "its own GestureStart",
        GESTURE_START_S,
        "(none: it MUST send GestureStart in time, P-5.5)",
        "P-5.5",
    ),
    Deadline(
        "5",
        "observer",
        "it takes in GestureStart",
        "PointingDone",
        POINTING_DONE_S,
        "the attempt failed with `timeout` (P-5.7 to P-5.9)",
        "P-5.6",
    ),
    Deadline(
        "5",
        "gesturer",
        "it sends GestureStart",
        "its own PointingDone (arm raised and held)",
        POINTING_DONE_S,
        "ConversationEnd(aborted)",
        "P-5.5",
    ),
    Deadline(
        "6",
        "gesturer",
        "it sends PointingDone",
        "ObservationResult",
        OBSERVATION_RESULT_S,
        "ConversationEnd(aborted)",
        "P-5.6",
    ),
    Deadline(
        "7",
        "gesturer",
        "it takes in ObservationResult(success = false)",
        "PleasePoint(attempt + 1), Replan or ConversationEnd",
        NEXT_STEP_S,
        "ConversationEnd(aborted)",
        "P-5.7",
    ),
    Deadline(
        "7",
        "gesturer",
        "it takes in ObservationResult(success = true)",
        "ConversationEnd",
        NEXT_STEP_S,
        "ConversationEnd(aborted)",
        "P-5.9",
    ),
    Deadline(
        "8",
        "observer",
        "it sends Replan",
        "ReadyToPoint(round + 1)",
        READY_TO_POINT_S,
        "ConversationEnd(aborted)",
        "P-5.8",
    ),
    Deadline(
        "8",
        "gesturer",
        "it takes in Replan",
        "its own ReadyToPoint(round + 1)",
        READY_TO_POINT_S,
        "ConversationEnd(failed)",
        "P-5.8",
    ),
)


def deadline_table_markdown() -> str:
    """DEADLINES as the Markdown table docs/protocol.md shows (checked by a test)."""
    lines = [
        "| step | timer run by | starts when | waits for | deadline (sim s) | on expiry | statement |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in DEADLINES:
        lines.append(
            f"| {row.step} | {row.runs} | {row.starts} | {row.waits_for} | {row.seconds:g} | {row.on_expiry} "
            f"| {row.statement} |"
        )
    return "\n".join(lines) + "\n"
