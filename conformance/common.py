"""Helpers the cases of both roles share: matching, expecting, silence, raw payloads."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from conformance.kit import NS_PER_S, Inbound, Participant
from protocol.messages import AgentInfo, InfoRequest, Message, ProtocolError

TICK_SLACK_S = 0.5  # a reply may carry the stamp of a tick or so after the request's
ERROR_WITHIN_S = 10.0  # a ProtocolError is expected about at once; ten simulated seconds is generous
SILENCE_S = 3.0  # how long the kit listens to show that nothing comes


def ns(seconds: float) -> int:
    return round(seconds * NS_PER_S)


def of_kind(
    kind: str,
    sender: str | None = None,
    conversation_id: str | None = None,
    where: Callable[[Any], bool] = lambda _m: True,
) -> Callable[[Inbound], bool]:
    def match(entry: Inbound) -> bool:
        m = entry.message
        return (
            isinstance(m, Message)
            and getattr(m, "kind", None) == kind
            and (sender is None or m.header.sender == sender)
            and (conversation_id is None or m.header.conversation_id == conversation_id)
            and where(m)
        )

    return match


def _await(
    ctx, peer: Participant, match: Callable[[Inbound], bool], what: str, within_s: float, since: int, wall_s: float
) -> Inbound | None:
    """The first unconsumed matching entry within ``within_s`` simulated seconds from now
    (plus a tick of slack), marked consumed; None when none came."""
    start_ns = peer.now_ns
    found: list[Inbound] = []

    def arrived() -> bool:
        entry = peer.find(match, since)
        if entry is not None:
            found.append(entry)
        return entry is not None

    if not ctx.kit.wait_for(arrived, what, wall_s, start_ns + ns(within_s + TICK_SLACK_S)):
        return None
    peer.consumed.add(found[0].index)
    return found[0]


def expect(
    ctx,
    peer: Participant,
    match: Callable[[Inbound], bool],
    what: str,
    within_s: float,
    since: int = 0,
    wall_s: float = 120.0,
) -> Any:
    """The first unconsumed message that matches, arriving within ``within_s`` simulated seconds
    from now (plus a tick of slack); FAILED otherwise."""
    entry = _await(ctx, peer, match, what, within_s, since, wall_s)
    if entry is None:
        ctx.fail(f"no {what} within {within_s:g} s of simulation time")
    assert entry is not None  # ctx.fail raised
    return entry.message


def maybe(
    ctx,
    peer: Participant,
    match: Callable[[Inbound], bool],
    what: str,
    within_s: float,
    since: int = 0,
    wall_s: float = 120.0,
) -> Any | None:
    """Like expect, but None instead of FAILED when nothing comes."""
    entry = _await(ctx, peer, match, what, within_s, since, wall_s)
    return None if entry is None else entry.message


def expect_error(
    ctx,
    peer: Participant,
    since: int,
    codes: tuple[str, ...],
    what: str,
    field_hint: str | None = None,
    statement: str = "P-7.2",
) -> ProtocolError:
    """A ProtocolError to ``peer`` after ``since``: none is FAILED; another code or a field_path
    that does not point at the offending field is NON-STRICT (the error did come)."""
    error = expect(
        ctx,
        peer,
        of_kind("ProtocolError", ctx.iut_id),
        f"ProtocolError for {what} ({statement})",
        ERROR_WITHIN_S,
        since,
    )
    if error.code not in codes:
        ctx.non_strict(f"ProtocolError code {error.code!r} for {what}; expected {' or '.join(codes)} ({statement})")
    if field_hint is not None and field_hint not in error.field_path:
        ctx.non_strict(f"field_path {error.field_path!r} does not point at {field_hint!r} (P-7.2)")
    return error


def silence(
    ctx, peer: Participant, since: int, match: Callable[[Inbound], bool] | None = None, sim_s: float = SILENCE_S
) -> list[Inbound]:
    """Let ``sim_s`` pass; what arrived for ``peer`` since ``since`` (that matches) is returned."""
    ctx.kit.run_for(sim_s)
    return [e for e in peer.since(since) if e.index not in peer.consumed and (match is None or match(e))]


def from_iut(ctx) -> Callable[[Inbound], bool]:
    return lambda e: (isinstance(e.message, Message) and e.message.header.sender == ctx.iut_id) or e.error is not None


def document(peer: Participant, kind: str, conversation_id: str = "", **fields: Any) -> dict[str, Any]:
    """A message as a JSON document with the peer's next header, to be broken on purpose."""
    return {"header": peer.header(conversation_id).model_dump(mode="json"), "kind": kind, **fields}


def send_document(
    ctx, peer: Participant, to_agent: str, doc: Any, encoding: str | None = "auto", note: str = ""
) -> None:
    payload = doc if isinstance(doc, bytes) else json.dumps(doc).encode("utf-8")
    if encoding == "auto":
        encoding = f"application/json;anchoring.{doc.get('kind', 'Unknown')}" if isinstance(doc, dict) else None
    peer.publish_raw(ctx.kit.bus.keys.link(to_agent), payload, encoding, note)


def info(ctx, payload: bytes | None = None, encoding: str | None = None, note: str = "") -> list:
    return ctx.kit.request(ctx.kit.bus.keys.info(ctx.iut_id), payload, encoding, 10.0, note)


def info_request(ctx, peer: Participant) -> tuple[bytes, str]:
    message = InfoRequest(header=peer.header())
    return message.model_dump_json().encode(), "application/json;anchoring.InfoRequest"


def agent_info(ctx, peer: Participant) -> AgentInfo:
    """The IUT's AgentInfo (FAILED when there is not exactly one)."""
    replies = info(ctx, *info_request(ctx, peer))
    infos = [r.message for r in replies if isinstance(r.message, AgentInfo)]
    ctx.check(
        len(replies) == 1 and len(infos) == 1,
        f"the info queryable answered {len(replies)} replies, {len(infos)} AgentInfo; expected one AgentInfo (P-3.3)",
    )
    return infos[0]


def survives(ctx, peer: Participant) -> None:
    """Still running and still serving its info queryable (P-7.1)."""
    ctx.check(ctx.deployment.iut_alive(), "the implementation exited (P-7.1)")
    agent_info(ctx, peer)
