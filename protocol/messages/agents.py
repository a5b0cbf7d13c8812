"""Presence and introspection: what an agent is, speaks and knows."""

from typing import Annotated, ClassVar, Literal

from pydantic import Field

from protocol.messages.base import AgentId, Message, Symbol

Role = Literal["gesturer", "observer", "world", "recorder", "operator", "tool"]

ProtocolMinor = Annotated[int, Field(ge=0, le=1000)]


class InfoRequest(Message):
    """Query payload for an agent's info queryable (the payload may also be empty).
    ``protocol_minor``: the minor version the requester speaks (1.1: 1); absent from a 1.0
    request, and then the reply carries no ``protocol_minor`` either (P-8.4)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.InfoRequest"
    kind: Literal["InfoRequest"] = "InfoRequest"
    protocol_minor: ProtocolMinor | None = Field(default=None, exclude_if=lambda value: value is None)


class AgentInfo(Message):
    """Reply of the info queryable. ``symbols``: those a gesturer can show, an observer has anchored.
    ``protocol_minor``: the minor version the agent speaks, given only to a requester that sent
    its own (P-8.4); absent means 0 (protocol 1.0)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.AgentInfo"
    kind: Literal["AgentInfo"] = "AgentInfo"
    agent_id: AgentId
    role: Role
    protocol_version: int
    supported_versions: list[int]
    symbols: list[Symbol] = []
    busy: bool = False
    implementation: str = Field(default="", description="free text: name and version of the implementation")
    protocol_minor: ProtocolMinor | None = Field(default=None, exclude_if=lambda value: value is None)
