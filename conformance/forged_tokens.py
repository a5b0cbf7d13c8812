"""Case 12.3 for both roles: liveliness tokens declared by someone else under the kit peer's
and the world's name, with an IdleUntil under the peer's name, then dropped, end nothing;
a Clock of a new epoch after the forged world token went is still refused (P-3.5, P-4.16).

The forger is its own Zenoh session, as any process that reaches the router is. Its tokens
duplicate ones that are there, so by P-3.5 nobody may take their coming or going as the peer's
or the world's; its IdleUntil repeats the peer's own holding report, so the kit keeps its
time. (A forged IdleUntil that lets time run, or a token that outlives the real one, is
stopped only by access control, P-1.11: docs/security.md.)"""

from __future__ import annotations

from conformance.common import survives
from conformance.gesturer_cases import _stamped_reply_is_now, end, ready, show
from conformance.observer_dialogue import accept, first_please_point, task_and_show, task_results
from conformance.registry import case
from protocol.bus_config import BusConfig
from protocol.messages import Clock, Header, IdleUntil
from protocol.zenoh_bus import ZenohBus

TITLE = "tokens of the peer and the world forged and dropped by someone else end nothing; a new epoch is refused"
STATEMENTS = ["P-3.5", "P-3.2", "P-3.4", "P-4.16"]
FORGED_EPOCH = "e" * 16


def forge_and_drop(ctx) -> None:
    """The forgery, from a session of its own; simulated time runs a little after each step."""
    keys = ctx.kit.bus.keys
    peer = ctx.peer
    forger = ZenohBus(BusConfig(mode="client", connect=[ctx.deployment.endpoint]))
    try:
        tokens = [forger.declare_presence(peer.agent_id), forger.declare_presence("world", keys.world_presence())]
        holding = IdleUntil(
            header=Header(sender=peer.agent_id, seq=0, stamp_ns=peer.now_ns),
            tick=peer.shell.tick,
            until_ns=peer.now_ns,
            wake_seen=peer.reported_wake,
        )
        forger.publish(keys.lockstep(peer.agent_id), holding)
        ctx.kit.note(
            f"a forger declared {peer.agent_id}'s and the world's tokens and sent IdleUntil as {peer.agent_id}"
        )
        ctx.kit.run_for(0.5)
        for token in tokens:
            token.close()
        ctx.kit.note("the forger dropped both tokens")
        ctx.kit.run_for(1.0)
        period_ns = peer.shell.tick_period_ns
        clock = Clock(
            header=Header(sender="world", conversation_id=FORGED_EPOCH, seq=0, stamp_ns=0),
            tick=0,
            sim_time_ns=0,
            tick_period_ns=period_ns,
        )
        forger.publish(keys.clock(), clock)
        ctx.kit.note("the forger published a Clock of a new epoch at tick 0")
        ctx.kit.run_for(1.0)
    finally:
        forger.close()


@case("gesturer", "12.3", TITLE, STATEMENTS, since="1.1")
def forged_tokens_gesturer(ctx):
    cid, _reply = show(ctx)
    mark = ctx.peer.mark()
    forge_and_drop(ctx)
    ended = [e for e in ctx.peer.since(mark) if e.kind == "ConversationEnd" and e.conversation_id == cid]
    ctx.check(not ended, "the conversation was ended when forged tokens of the peer and the world went (P-3.5)")
    ready(ctx, cid)  # the dialogue goes on
    survives(ctx, ctx.peer)
    end(ctx, cid)
    _stamped_reply_is_now(ctx, "a new epoch sent after a forged world token went")


@case("observer", "12.3", TITLE, STATEMENTS, since="1.1")
def forged_tokens_observer(ctx):
    symbol, task_id, request, cid = task_and_show(ctx)
    accept(ctx, request, drive=False)
    forge_and_drop(ctx)
    ctx.check(
        not task_results(ctx, task_id),
        "the task ended when forged tokens of the gesturer and the world went (P-3.5, P-3.4)",
    )
    first_please_point(ctx, cid, symbol)  # the dialogue goes on
    survives(ctx, ctx.peer)
    _stamped_reply_is_now(ctx, "a new epoch sent after a forged world token went")
