"""Invariants of the gesturer policy over random observer behaviour (hypothesis).

Whatever the observers send, in whatever order, with duplicates, losses and long silences,
the policy must keep the protocol's promises: one conversation at a time (P-5.14), one reply
per request (P-5.2), a gesture only on PleasePoint with the hold before PointingDone (P-5.5),
never answering a ProtocolError (P-7.3), nothing sent to a lost peer (P-5.13), and never a
second raise while the arm is out.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agents.gesturer.policy import NS_PER_S
from agents.gesturer.policy_types import LinkReceived, MoveArm, PeerLost, Phase, SendLink
from protocol.messages import (
    ConversationEnd,
    ObservationResult,
    PleasePoint,
    ProtocolError,
    Replan,
    ShowRequest,
)
from tests.gesturer_agent.harness import GA, Harness

OBSERVERS = ("observer", "observer2")

message = st.one_of(
    st.builds(
        lambda s, c: (ShowRequest, {"symbol": s, "conversation_id": c}),
        st.sampled_from(["car", "cup", "zebra"]),
        st.sampled_from(["c1", "c2"]),
    ),
    st.builds(lambda r, a: (PleasePoint, {"round": r, "attempt": a}), st.integers(1, 3), st.integers(1, 4)),
    st.builds(
        lambda r, a, ok: (
            ObservationResult,
            {"round": r, "attempt": a, "success": ok, "failure_reason": None if ok else "ambiguous"},
        ),
        st.integers(1, 3),
        st.integers(1, 4),
        st.booleans(),
    ),
    st.builds(lambda r: (Replan, {"round": r}), st.integers(1, 4)),
    st.just((ConversationEnd, {"symbol": "car", "outcome": "failed"})),
    st.just((ProtocolError, {"code": "invalid", "detail": "test"})),
)
action = st.one_of(
    st.tuples(st.just("say"), st.sampled_from(OBSERVERS), message, st.booleans()),
    st.tuples(st.just("wait"), st.sampled_from([0.0, 0.3, 2.0, 8.0, 30.0, 120.0, 1000.0])),
    st.tuples(st.just("lost"), st.sampled_from(OBSERVERS)),
)


@settings(
    max_examples=300, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(st.lists(action, min_size=1, max_size=40))
def test_protocol_promises_hold_under_random_observers(actions):
    h = Harness()
    lost: set[str] = set()
    gestures: dict[tuple[str, int, int], int] = {}
    last_start_ns: dict[tuple[str, int, int], int] = {}
    seqs = dict.fromkeys(OBSERVERS, 0)
    awaiting_reply: dict[tuple[str, str], int] = {}  # (observer, conversation) -> reply deadline
    for act in actions:
        sent_before = len(h.sent)
        intents_before = len(h.intents)
        if act[0] == "say":
            _, sender, (cls, fields), repeat = act
            repeat = repeat and seqs[sender] > 0
            seq = seqs[sender] - 1 if repeat else seqs[sender]
            seqs[sender] = max(seqs[sender], seq + 1)
            msg = h.observer_message(cls, sender=sender, seq=seq, **fields)
            lost.discard(sender)
            if cls is ShowRequest and not repeat:
                awaiting_reply.setdefault((sender, msg.header.conversation_id), h.now_ns + 10 * NS_PER_S)
            if cls is ConversationEnd and not repeat:
                awaiting_reply.pop((sender, msg.header.conversation_id), None)
            h.feed(LinkReceived(msg))
            if cls is ProtocolError or repeat:
                assert len(h.sent) == sent_before  # P-7.3; a duplicate is not answered (P-5.11)
        elif act[0] == "wait":
            h.advance(act[1])
        else:
            lost.add(act[1])
            seqs[act[1]] = 0  # a lost observer comes back as a new process
            h.feed(PeerLost(act[1]))
            awaiting_reply = {k: v for k, v in awaiting_reply.items() if k[0] != act[1]}
        for receiver, m in h.sent[sent_before:]:
            assert m.header.sender == GA
            assert receiver not in lost  # P-5.13
            if m.kind == "ShowReply":
                deadline_ns = awaiting_reply.pop((receiver, m.header.conversation_id), None)
                assert deadline_ns is not None and m.header.stamp_ns <= deadline_ns  # P-5.2: within 10 s
            if m.kind == "GestureStart":
                key = (m.header.conversation_id, m.round, m.attempt)
                gestures[key] = gestures.get(key, 0) + 1
                assert gestures[key] == 1  # not acted on twice (P-5.11)
                last_start_ns[key] = m.header.stamp_ns
            if m.kind == "PointingDone":
                key = (m.header.conversation_id, m.round, m.attempt)
                assert key in last_start_ns  # P-5.5: only after its GestureStart
                assert m.header.stamp_ns - last_start_ns[key] >= h.policy.config.hold_s * NS_PER_S
        assert all(deadline_ns >= h.now_ns for deadline_ns in awaiting_reply.values())  # P-5.2
        new_kinds = [m.kind for _, m in h.sent[sent_before:]]
        assert new_kinds.count("ShowReply") <= (
            1 if act[0] == "say" and act[2][0] is ShowRequest else 1 if act[0] == "wait" else 0
        )
        assert (h.state.conversation is None) == (h.state.phase is Phase.IDLE)
        raises = [i for _, i in h.intents[intents_before:] if isinstance(i, MoveArm) and i.purpose == "point"]
        assert len(raises) <= 1
        assert all(isinstance(i, SendLink) or not isinstance(i, ProtocolError) for _, i in h.intents)
