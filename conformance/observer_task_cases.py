"""Observer cases of protocol 1.2's tasks (P-9.5): a ``place`` when the observer carries
nothing is rejected cleanly, and a ``bring`` without a point is invalid. The kit plays the
operator; no gesture is involved. An observer that carries something when the case starts
(an earlier case let it pick an object) is first asked to place it, which must empty its
gripper (the kit notes it), and then asked again."""

from __future__ import annotations

import json

from conformance.kit import Participant
from conformance.observer_dialogue import await_task_result, sent_since, task_results
from conformance.registry import case
from protocol.codec import encoding_for
from protocol.messages import ProtocolError, TaskRequest
from protocol.messages.geometry import Point2D

ROLE = "observer"
PLACE_RESULT_S = 600.0  # a place of a carried object may drive first (simulated seconds)


def _place(ctx, at: tuple[float, float] | None) -> str:
    operator: Participant = ctx.deployment.operator
    task_id = ctx.cid().replace("conf-", "task-")
    point = None if at is None else Point2D(x_m=at[0], y_m=at[1])
    operator.publish(
        ctx.kit.bus.keys.task(ctx.iut_id),
        TaskRequest(header=operator.header(), task_id=task_id, action="place", at=point),
    )
    return task_id


@case(
    ROLE,
    "13.1",
    "a place task when carrying nothing: one TaskResult rejected not_carrying, nothing asked",
    ["P-9.5", "P-9.1"],
    since="1.2",
)
def place_of_nothing(ctx):
    mark = ctx.peer.mark()
    task_id = _place(ctx, None)
    result = await_task_result(ctx, task_id, within_s=PLACE_RESULT_S)
    if result.outcome == "succeeded":  # it carried an object from an earlier case: now it does not
        ctx.informational("the observer carried an object from an earlier case and placed it; asking again")
        mark = ctx.peer.mark()
        task_id = _place(ctx, None)
        result = await_task_result(ctx, task_id, within_s=60.0)
    ctx.check(
        result.outcome == "rejected" and result.reason.startswith("not_carrying"),
        f"TaskResult {result.outcome!r} ({result.reason!r}); expected rejected, reason not_carrying... (P-9.5)",
    )
    ctx.check(
        (result.attempts, result.rounds, result.used_gesture) == (0, 0, False),
        f"a rejected place reports attempts {result.attempts}, rounds {result.rounds}, "
        f"used_gesture {result.used_gesture}; expected 0, 0, False (P-9.1)",
    )
    ctx.kit.run_for(3.0)
    ctx.check(len(task_results(ctx, task_id)) == 1, f"{len(task_results(ctx, task_id))} TaskResults for one task")
    asked = sent_since(ctx, mark, "ShowRequest")
    ctx.check(not asked, "a ShowRequest for a place of nothing (nothing needs anchoring, P-9.5)")


@case(
    ROLE,
    "13.2",
    "a bring task without a point is invalid: ProtocolError on the result key, no task runs",
    ["P-9.5", "P-7.2"],
    since="1.2",
)
def bring_without_point(ctx):
    operator: Participant = ctx.deployment.operator
    task_id = ctx.cid().replace("conf-", "task-")
    document = {
        "header": operator.header().model_dump(mode="json"),
        "kind": "TaskRequest",
        "task_id": task_id,
        "action": "bring",
        "symbol": "car",
    }
    mark = len(ctx.deployment.task_results)
    payload = json.dumps(document).encode("utf-8")
    operator.publish_raw(ctx.kit.bus.keys.task(ctx.iut_id), payload, encoding_for(TaskRequest), "bring without at")
    ctx.kit.step_until(lambda: len(ctx.deployment.task_results) > mark, "ProtocolError on the result key (P-7.2)", 60.0)
    answers = ctx.deployment.task_results[mark:]
    errors = [a for a in answers if isinstance(a, ProtocolError)]
    ctx.check(bool(errors), f"no ProtocolError for a bring without at; got {answers} (P-7.2, P-9.5)")
    ctx.check(not task_results(ctx, task_id), "a TaskResult for an invalid TaskRequest: it ran (P-7.2)")
