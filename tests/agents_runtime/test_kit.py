"""The agents' shared kit, pure parts: the outbox and the seq filter, the wait for a message's
tick, log levels, terminal statuses."""

import pytest

from agents.runtime.logs import LogLevel, log_level
from agents.runtime.sequence import Outbox, SeqFilter, with_seq
from agents.runtime.status import joints_over, motion_over
from agents.runtime.ticks import TickWait
from protocol.messages import Header, JointState, MotionState, ShowRequest


def test_the_outbox_numbers_headers_and_policy_messages_with_one_counter():
    outbox = Outbox("observer")
    first = outbox.header(5, "c1")
    message = ShowRequest(header=Header(sender="observer", conversation_id="c1", seq=0, stamp_ns=7), symbol="car")
    stamped = outbox.stamped(message)
    assert (first.seq, first.stamp_ns, first.conversation_id) == (0, 5, "c1")
    assert stamped.header.seq == 1 and stamped.header.stamp_ns == 7 and stamped.symbol == "car"
    assert message.header.seq == 0  # the policy's message is left as it was
    assert with_seq(message, 9).header.seq == 9 and outbox.header(0).seq == 2


def test_the_seq_filter_drops_repeats_per_sender_and_forgets_a_lost_one():
    seqs = SeqFilter()
    taken, seqs = seqs.take("gesturer", 3)
    assert taken and seqs.last_of("gesturer") == 3
    for seq in (3, 2):
        again, same = seqs.take("gesturer", seq)
        assert not again and same == seqs
    other, seqs = seqs.take("operator", 0)
    assert other and seqs.last_of("gesturer") == 3
    seqs = seqs.forget("gesturer")
    back, seqs = seqs.take("gesturer", 0)  # a new process counts from 0 (P-2.2)
    assert back and seqs.last_of("operator") == 0


def test_the_tick_wait_releases_at_the_tick_and_refuses_what_a_later_clock_disproves():
    wait = TickWait()
    wait.hold("next-tick", stamp_ns=150, arrival=10)  # the world's state, just before its Clock
    wait.hold("bogus", stamp_ns=10**18, arrival=11)
    first = wait.release(now_ns=100, clock_arrival=9)  # the Clock we have came before both
    assert (first.due, first.refused) == ([], []) and wait.waiting
    second = wait.release(now_ns=150, clock_arrival=12)  # tick 150's Clock, after both
    assert (second.due, second.refused) == (["next-tick"], ["bogus"]) and not wait.waiting


def test_a_clock_resent_after_a_message_still_before_its_stamp_refuses_it():
    """P-4.15: no honest message is overtaken by a Clock before its stamp (one router, in order)."""
    wait = TickWait()
    wait.hold("forged", stamp_ns=120, arrival=5)
    assert wait.release(now_ns=100, clock_arrival=4).refused == []
    assert wait.release(now_ns=100, clock_arrival=6).refused == ["forged"]  # the world re-sent tick 100
    before_first = TickWait()
    before_first.hold("task", stamp_ns=0, arrival=1)
    nothing = before_first.release(now_ns=-1, clock_arrival=0)  # before the first Clock: judge nothing
    assert (nothing.due, nothing.refused) == ([], [])
    assert before_first.release(now_ns=0, clock_arrival=2).due == ["task"]


def test_the_tick_wait_in_order_keeps_batches_in_arrival_order():
    wait = TickWait(in_order=True)
    wait.hold("first", stamp_ns=200, arrival=1)
    wait.hold("second", stamp_ns=100, arrival=2)
    assert wait.release(now_ns=100, clock_arrival=0).due == []  # the second waits behind the first
    assert wait.release(now_ns=200, clock_arrival=3).due == ["first", "second"]
    wait.hold("bogus", stamp_ns=900, arrival=4)
    wait.hold("third", stamp_ns=200, arrival=5)
    assert wait.release(now_ns=200, clock_arrival=6).due == ["third"]  # a refused item blocks nothing


def test_log_levels_by_member_number_or_name():
    assert log_level("warning") is LogLevel.WARNING and log_level(1) is LogLevel.DEBUG
    assert log_level(LogLevel.ERROR) == 4
    with pytest.raises(KeyError):
        log_level("loud")


def test_terminal_statuses():
    header = Header(sender="world", seq=0, stamp_ns=0)
    motion = MotionState(header=header, command_id=1, status="moving", progress=0.5, distance_remaining_m=1.0)
    assert not motion_over(motion)
    assert motion_over(motion.model_copy(update={"status": "blocked"}))
    joints = JointState(header=header, joint_names=[], positions_rad=[], command_id=None, status="done")
    assert not joints_over(joints)  # no command: the arm's state only
    assert joints_over(joints.model_copy(update={"command_id": 3}))


def test_the_tick_wait_gives_up_everything_when_no_clock_will_come():
    wait = TickWait(in_order=True)
    wait.hold("a", stamp_ns=200, arrival=1)
    wait.hold("b", stamp_ns=300, arrival=2)
    assert wait.flush() == ["a", "b"] and not wait.waiting
