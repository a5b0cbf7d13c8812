"""Presence and introspection: what an agent is, speaks and knows."""

from typing import ClassVar, Literal

from pydantic import Field

from protocol.messages.base import AgentId, Message, Symbol

Role = Literal["gesturer", "observer", "world", "recorder", "operator", "tool"]


class InfoRequest(Message):
    """Query payload for an agent's info queryable (the payload may also be empty)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.InfoRequest"
    kind: Literal["InfoRequest"] = "InfoRequest"


class AgentInfo(Message):
    """Reply of the info queryable. ``symbols``: those a gesturer can show, an observer has anchored."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.AgentInfo"
    kind: Literal["AgentInfo"] = "AgentInfo"
    agent_id: AgentId
    role: Role
    protocol_version: int
    supported_versions: list[int]
    symbols: list[Symbol] = []
    busy: bool = False
    implementation: str = Field("", description="free text: name and version of the implementation")
