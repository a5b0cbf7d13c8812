"""Log levels, one table for the agents, their policies and the shell: foxglove.Log's numbers."""

from __future__ import annotations

from protocol.messages.foxglove import LogLevel

__all__ = ["LogLevel", "log_level"]
# LogLevel is foxglove.Log's own enum (one table): a policy's LogLine carries one and the
# shell publishes it as it is.


def log_level(level: LogLevel | int | str) -> LogLevel:
    """A level given as a member, its number or its name (``"warning"``)."""
    if isinstance(level, str):
        return LogLevel[level.upper()]
    return LogLevel(level)
