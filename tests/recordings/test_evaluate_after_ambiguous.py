"""`anchoring evaluate` applies the observer's rule for a round with an ambiguous attempt
(docs/observer.md, ObserveGesture): which decisions came after one (``_after_ambiguous``)."""

from __future__ import annotations

from protocol.messages import Header, ObservationResult
from recordings.evaluate import _after_ambiguous
from recordings.session_data import Decoded


def _result(stamp_ns: int, conversation: str, round_: int, attempt: int, failure: str | None, sender="observer"):
    header = Header(sender=sender, conversation_id=conversation, seq=stamp_ns, stamp_ns=stamp_ns)
    message = ObservationResult(
        header=header, round=round_, attempt=attempt, success=failure is None, failure_reason=failure
    )
    return Decoded("anchoring/link/gesturer", stamp_ns, stamp_ns, message)


RESULTS = [
    _result(10, "observer-1", 1, 1, "ambiguous"),
    _result(20, "observer-1", 1, 2, "ambiguous"),  # answers a decision stamped 15-20
    _result(30, "observer-1", 2, 1, None),  # a new round: no ambiguous attempt in it before
    _result(40, "observer-2", 1, 1, "no_gesture_seen"),
    _result(50, "observer-2", 1, 2, None),
    _result(60, "observer-3", 1, 1, "ambiguous", sender="other-observer"),
    _result(70, "observer-4", 1, 1, None),
]


def test_a_decision_after_an_ambiguous_attempt_of_its_round_and_conversation_is_one():
    assert not _after_ambiguous(RESULTS, 5, "observer")  # answered by the first ambiguous result
    assert _after_ambiguous(RESULTS, 15, "observer")
    assert _after_ambiguous(RESULTS, 20, "observer")  # stamped with its own answer


def test_another_round_another_conversation_another_sender_or_no_answer_is_not():
    assert not _after_ambiguous(RESULTS, 25, "observer")
    assert not _after_ambiguous(RESULTS, 45, "observer")  # its round had no_gesture_seen only
    assert not _after_ambiguous(RESULTS, 65, "observer")  # the ambiguous one was another sender's
    assert not _after_ambiguous(RESULTS, 80, "observer")  # no answer recorded
