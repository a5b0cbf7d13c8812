"""Cases for an implementation of the observer (OA). The kit plays the operator that sends
tasks and the gesturer (``peer``) that answers, drives its robot and really moves its arm in
the world (conformance/gesturer_play.py), so the observer under test watches real gestures.

Presence, introspection and the handling of malformed input check the same statements as
the gesturer's cases, so those case functions are registered again for this role; the
dialogue cases (groups 2 and 5 to 10) are the observer's own (observer_dialogue_cases.py), and
so are the 1.2 task cases (group 13, observer_task_cases.py)."""

from __future__ import annotations

from conformance import gesturer_cases as shared
from conformance import (
    observer_dialogue_cases,  # noqa: F401 - registers the dialogue cases
    observer_task_cases,
)
from conformance.common import info
from conformance.registry import case, registered
from protocol.messages import AgentInfo

ROLE = "observer"
TASK_CASES = (observer_task_cases.place_of_nothing, observer_task_cases.bring_without_point)  # 13.x, 1.2

_SHARED = (  # (case id, the gesturer case function): role-independent checks
    ("1.3", shared.info_malformed),
    ("1.4", shared.presence),
    ("1.5", shared.minor_version),
    ("3.1", shared.not_json),
    ("3.2", shared.not_object),
    ("3.3", shared.unknown_schema),
    ("3.4", shared.wrong_family),
    ("3.5", shared.missing_field),
    ("3.6", shared.extra_field),
    ("3.7", shared.wrong_type),
    ("3.8", shared.no_coercion),
    ("3.9", shared.non_finite),
    ("3.10", shared.kind_contradicts),
    ("3.14", shared.error_not_answered),
    ("4.1", shared.unsupported_version),
    ("4.2", shared.version_first),
    ("11.1", shared.sigterm),
    ("12.1", shared.future_stamp),
    ("12.2", shared.forged_clock),
)


def _register_shared() -> None:
    for case_id, function in _SHARED:
        original = registered("gesturer", case_id)
        case(ROLE, case_id, original.title, original.statements, original.needs_spawn, since=original.since)(function)


@case(ROLE, "1.1", "info queryable answers an empty request with AgentInfo (role observer)", ["P-3.3", "P-8.2"])
def info_empty(ctx):
    replies = info(ctx, None, None)
    infos = [r.message for r in replies if isinstance(r.message, AgentInfo)]
    ctx.check(
        len(replies) == 1 and len(infos) == 1, f"{len(replies)} replies, {len(infos)} AgentInfo; expected one AgentInfo"
    )
    if infos:
        message = infos[0]
        ctx.check(message.role == "observer", f"role {message.role!r}, expected 'observer'")
        ctx.check(message.agent_id == ctx.iut_id, f"agent_id {message.agent_id!r}, expected {ctx.iut_id!r}")
        ctx.check(1 in message.supported_versions, f"supported_versions {message.supported_versions} lacks 1 (P-8.2)")


_register_shared()
