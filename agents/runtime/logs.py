"""Log levels, one table for the agents, their policies and the shell: foxglove.Log's numbers."""

from __future__ import annotations

from enum import IntEnum


class LogLevel(IntEnum):
    """foxglove.Log levels; a policy's LogLine carries one, the shell publishes its number."""

    DEBUG = 1
    INFO = 2
    WARNING = 3
    ERROR = 4
    FATAL = 5


def log_level(level: LogLevel | int | str) -> LogLevel:
    """A level given as a member, its number or its name (``"warning"``)."""
    if isinstance(level, str):
        return LogLevel[level.upper()]
    return LogLevel(level)
