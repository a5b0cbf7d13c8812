"""The pure lockstep rule (world_sim/lockstep.py)."""

from __future__ import annotations

from world_sim.lockstep import Lockstep, LockstepReport


def test_waits_for_every_present_participant():
    rule = Lockstep(candidates=frozenset({"a", "b"}))
    assert rule.blocking(0, 0) == []  # nobody present yet
    assert rule.appeared("a") and rule.appeared("b")
    assert not rule.appeared("a")  # already there
    assert not rule.appeared("recorder")  # not a candidate
    assert rule.blocking(0, 0) == ["a", "b"]
    rule.report(LockstepReport("a", 0, 0))
    assert rule.blocking(0, 0) == ["b"]
    rule.report(LockstepReport("b", 0, 0))
    assert rule.blocking(0, 0) == []
    assert rule.blocking(1, 50) == ["a", "b"]  # an ack is for one tick only


def test_idle_until_covers_ticks_before_its_time():
    rule = Lockstep(candidates=None)
    rule.appeared("a")
    rule.report(LockstepReport("a", 3, 0, idle=True, until_ns=500))
    assert rule.blocking(3, 150) == [] and rule.blocking(9, 450) == []
    assert rule.blocking(10, 500) == ["a"]  # the tick at until_ns is waited for
    rule.report(LockstepReport("a", 4, 0, idle=True, until_ns=None))
    assert rule.blocking(1000, 10**12) == []


def test_unread_wake_messages_block_even_an_idle_agent():
    rule = Lockstep(candidates=None)
    rule.appeared("a")
    rule.report(LockstepReport("a", 0, 0, idle=True))
    rule.wake("a", 3)
    rule.report(LockstepReport("a", 0, 2, idle=True))
    assert rule.blocking(0, 0) == ["a"]
    rule.report(LockstepReport("a", 0, 3, idle=True))
    assert rule.blocking(0, 0) == []


def test_stale_reports_do_not_replace_newer_ones():
    rule = Lockstep(candidates=None)
    rule.appeared("a")
    rule.report(LockstepReport("a", 5, 1))
    rule.report(LockstepReport("a", 4, 1))
    assert rule.reports["a"].tick == 5


def test_a_vanished_agent_stops_counting_and_rejoins_fresh():
    rule = Lockstep(candidates=None)
    rule.appeared("a")
    rule.report(LockstepReport("a", 0, 0))
    rule.disappeared("a")
    assert rule.blocking(7, 350) == []
    assert rule.appeared("a")
    assert rule.blocking(7, 350) == ["a"]


def test_disabled_never_waits():
    rule = Lockstep(candidates=None, enabled=False)
    rule.appeared("a")
    assert rule.blocking(0, 0) == [] and rule.participants == []


def test_a_restarted_agent_counts_its_wakes_from_zero():
    rule = Lockstep(candidates=None)
    rule.appeared("a")
    rule.wake("a", 5)
    rule.report(LockstepReport("a", 0, 5))
    assert rule.blocking(0, 0) == []
    rule.disappeared("a")
    rule.wake("a", 2)  # sent while it was gone
    rule.appeared("a")
    rule.report(LockstepReport("a", 0, 0))  # the new instance has read nothing yet
    assert rule.blocking(0, 0) == []


def test_an_ack_that_arrives_before_the_presence_counts():
    rule = Lockstep(candidates=None)
    rule.report(LockstepReport("a", 0, 0))
    rule.appeared("a")
    assert rule.blocking(0, 0) == []


def test_a_reconnected_agent_keeps_its_count_and_is_waited_for_again():
    """P-4.17 (issue 18, finding 4): after a reconnect the agent's running count is the truth,
    so the next wake it has not read blocks the world again instead of slipping through."""
    rule = Lockstep(candidates=None)
    rule.appeared("a")
    rule.wake("a", 40)
    rule.report(LockstepReport("a", 9, 40))
    rule.disappeared("a")  # its session dropped (SIGSTOP past the lease)
    rule.appeared("a")  # and came back: same process, same count
    rule.report(LockstepReport("a", 9, 40))
    assert rule.blocking(9, 450) == []
    rule.wake("a")  # a ShowRequest for it
    assert rule.blocking(9, 450) == ["a"]  # not allowed through on the old count (40 >= 1)
    rule.report(LockstepReport("a", 9, 41))
    assert rule.blocking(9, 450) == []
    rule.wake("a", 3)
    rule.report(LockstepReport("a", 10, 42))  # later reports are compared, never adopted
    assert rule.blocking(10, 500) == ["a"]
