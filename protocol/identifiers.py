"""The identifiers of the protocol, in one place (docs/protocol.md, P-1.2 and P-1.3).

An *identifier* (agent id, object symbol) is one key-expression chunk: a lower-case letter,
then up to 63 lower-case letters, digits, ``_`` or ``-``. Agent ids may not be one of the
family names directly under the root. Conversation and task ids are wider (upper case too),
since they never appear in a key. Every model, key builder, setting and scenario field that
holds one of these uses the patterns below, so they cannot drift apart.
"""

from __future__ import annotations

import re

IDENTIFIER_PATTERN = r"^[a-z][a-z0-9_\-]{0,63}$"
"""Agent ids and symbols (P-1.3): one key-expression chunk."""

CONVERSATION_ID_PATTERN = r"^[A-Za-z0-9_\-]{0,64}$"
"""``header.conversation_id``: empty outside a conversation (P-2.2)."""

TASK_ID_PATTERN = r"^[A-Za-z0-9_\-]{1,64}$"
"""``TaskRequest.task_id`` (P-9.1)."""

ROOT_PATTERN = r"^[A-Za-z0-9_\-]+(/[A-Za-z0-9_\-]+)*$"
"""The key root of a deployment (P-1.2)."""

RESERVED_AGENT_IDS: frozenset[str] = frozenset({"world", "agents", "link", "tasks", "truth", "bench"})
"""Chunks that name key families under the root, so no agent may be called so (P-1.3)."""

WORLD_SENDER = "world"
"""``header.sender`` of everything the world publishes; a Clock from anyone else is refused (P-4.16)."""

IDENTIFIER = re.compile(IDENTIFIER_PATTERN)
ROOT = re.compile(ROOT_PATTERN)


def is_identifier(text: object) -> bool:
    """Whether ``text`` is a string that matches IDENTIFIER_PATTERN."""
    return isinstance(text, str) and IDENTIFIER.match(text) is not None


def check_agent_id(agent_id: str) -> str:
    """Return ``agent_id`` if it can name an agent in a key expression, else raise ValueError."""
    if not is_identifier(agent_id):
        raise ValueError(f"agent id {agent_id!r}: lower-case letters, digits, '_' or '-', starting with a letter")
    if agent_id in RESERVED_AGENT_IDS:
        raise ValueError(f"agent id {agent_id!r} is reserved (one of {sorted(RESERVED_AGENT_IDS)})")
    return agent_id
