"""Typed errors of the world simulator. A command that raises one has changed nothing.

Each error has a stable ``code`` so the node can map it onto the protocol's error reply.
"""

from __future__ import annotations


class WorldError(Exception):
    """Base of every error a bad world command raises."""

    code = "world_error"


class UnknownAgentError(WorldError):
    code = "unknown_agent"


class UnknownObjectError(WorldError):
    code = "unknown_object"


class InvalidCommandError(WorldError):
    """Malformed numbers: NaN or infinite values, non-positive speeds or durations, bad sizes."""

    code = "invalid_command"


class OutsideWorkspaceError(WorldError):
    """A pose or waypoint outside the workspace (the walls are its boundary)."""

    code = "outside_workspace"


class JointLimitError(WorldError):
    """An unknown joint, a target beyond its position limits, or a speed beyond its maximum."""

    code = "joint_limit"


class CollisionError(WorldError):
    """A pose that would put a body inside another."""

    code = "collision"


class LayoutError(WorldError):
    """No valid object layout could be made (experimenter move or shuffle)."""

    code = "invalid_layout"
