"""When a world command is over, from its state messages (docs/protocol.md, Section 6)."""

from __future__ import annotations

from protocol.messages import JointState, MotionState

TERMINAL_MOTION: frozenset[str] = frozenset({"arrived", "blocked", "preempted", "rejected"})
"""MotionState statuses after which that FollowPath does nothing more ("accepted" and
"moving" come before)."""

TERMINAL_JOINTS: frozenset[str] = frozenset({"done", "rejected"})
"""JointState statuses that end a MoveJoints command."""


def motion_over(state: MotionState) -> bool:
    return state.status in TERMINAL_MOTION


def joints_over(state: JointState) -> bool:
    """A JointState that ends its command (one with no command id reports the arm only)."""
    return state.command_id is not None and state.status in TERMINAL_JOINTS
