"""The doorbell's one queue (protocol/bus.py): order across inboxes, who converts, who wakes.

Threads here wait on conditions with deadlines (poll_until), never on sleeps.
"""

import queue
import subprocess
import sys
import threading
import time

import pytest

from protocol.bus import Doorbell, Inbox, poll_until, take_posted


def _arrivals(doorbell: Doorbell, *inboxes: Inbox[tuple[str, int]]) -> list:
    return [doorbell.feeder(inbox, lambda raw, _wall, arrival: (raw, arrival)) for inbox in inboxes]


def test_what_one_inbox_holds_was_posted_before_what_the_next_one_is_taken():
    """Drain A, then B: B holds everything posted before what A gave (the world's "reports
    first, wakes after" rule, world_sim/node.py), and arrivals follow the posting order."""
    doorbell = Doorbell()
    a: Inbox[tuple[str, int]] = Inbox(10_000, doorbell)
    b: Inbox[tuple[str, int]] = Inbox(10_000, doorbell)
    feed_a, feed_b = _arrivals(doorbell, a, b)
    done = threading.Event()

    def post() -> None:
        for i in range(2000):
            (feed_a if i % 3 else feed_b)(f"m{i}")
        done.set()

    thread = threading.Thread(target=post)
    thread.start()
    taken_a: list[tuple[str, int]] = []
    taken_b: list[tuple[str, int]] = []
    names_b: set[str] = set()
    while not done.is_set() or len(taken_a) + len(taken_b) < 2000:
        first = a.drain()
        then = b.drain()
        taken_a += first
        taken_b += then
        names_b.update(name for name, _ in then)
        if first:
            last_a = int(first[-1][0][1:])
            assert f"m{(last_a - 1) // 3 * 3}" in names_b  # B's last item posted before it
    thread.join()
    everything = sorted(taken_a + taken_b, key=lambda item: item[1])
    assert [name for name, _ in everything] == [f"m{i}" for i in range(2000)]


def test_the_conversion_runs_on_the_taking_thread_not_the_posting_one():
    doorbell = Doorbell()
    inbox: Inbox[int] = Inbox(10, doorbell)
    feed = doorbell.feeder(inbox, lambda _raw, _wall, _arrival: threading.get_ident())
    poster = threading.Thread(target=lambda: feed("sample"))
    poster.start()
    poster.join()
    assert inbox.get(timeout_s=5.0) == threading.get_ident()


def test_a_thread_waiting_on_one_inbox_is_woken_while_another_waits_on_the_queue():
    doorbell = Doorbell()
    mine: Inbox[str] = Inbox(10, doorbell)
    other: Inbox[str] = Inbox(10, doorbell)
    got: list[str | None] = []
    waiter = threading.Thread(target=lambda: doorbell.wait(doorbell.rings, 30.0))
    waiter.start()  # blocks on the queue: the one thread that moves what is posted
    assert poll_until(lambda: doorbell._pumping, 10.0)
    follower = threading.Thread(target=lambda: got.append(mine.get(timeout_s=30.0)))
    follower.start()
    assert poll_until(lambda: doorbell._followers == 1, 10.0)
    mine.put("for the follower")
    follower.join(timeout=30.0)
    assert got == ["for the follower"]
    other.put("ends the wait")
    waiter.join(timeout=30.0)
    assert not waiter.is_alive() and not follower.is_alive()


def test_counts_and_bounds_apply_as_posted_items_are_moved():
    doorbell = Doorbell()
    latest: Inbox[int] = Inbox(1, doorbell)
    for i in range(5):
        latest.put(i)
    assert (latest.received, latest.dropped, len(latest)) == (5, 4, 1)
    assert latest.drain() == [4]
    assert doorbell.rings == 5


def test_a_wait_that_times_out_returns_the_count_it_was_given():
    doorbell = Doorbell()
    seen = doorbell.rings
    assert doorbell.wait(seen, 0.01) == seen
    assert Inbox(1, doorbell).get(timeout_s=0.01) is None


def _late_takes(take, seconds: float) -> tuple[int, int, float]:
    """Timed takes of 1 us on an empty queue whose lock was just freed (a put, its item taken:
    the doorbell's pump), for ``seconds``, while a watchdog puts every 0.3 s (a take that waits
    for a put waits for it). Returns (takes, takes longer than 0.1 s, the longest in s)."""
    posted: queue.SimpleQueue[object] = queue.SimpleQueue()
    stop = threading.Event()

    def watchdog() -> None:
        while not stop.wait(0.3):
            posted.put("wakes a blocked get")

    thread = threading.Thread(target=watchdog, daemon=True)
    thread.start()
    takes = late = 0
    longest = 0.0
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            posted.put(0)
            posted.get_nowait()
            started = time.perf_counter()
            take(posted, 1e-6)
            took = time.perf_counter() - started
            takes += 1
            late += took > 0.1
            longest = max(longest, took)
    finally:
        stop.set()
        thread.join(5.0)
    return takes, late, longest


@pytest.mark.slow
def test_a_timed_take_ends_by_its_deadline_on_a_preempted_thread():
    """CPython 3.11/3.12's SimpleQueue.get(timeout) blocks until the next put when its thread is
    descheduled past the deadline as the get begins (protocol/bus.py, take_posted); two busy
    processes make that likely here (on the 2-core machine of issue 19, SimpleQueue.get itself in
    this loop: 1 or 2 takes per 3 s waited for the watchdog, take_posted 0). A take must never."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        takes, late, longest = _late_takes(take_posted, 3.0)
    finally:
        for hog in hogs:
            hog.kill()
        for hog in hogs:
            hog.wait(10.0)
    assert takes > 1000
    assert late == 0, f"{late} of {takes} takes of 1 us waited for a put (longest {longest:.3f} s)"


def test_a_wake_returns_a_waiting_loop_at_once_and_delivers_nothing():
    """What a node's stopper does after setting the stop flag (tests' runners): the loop, blocked
    in a long wait, returns now, finds no item, and the next wait blocks again."""
    doorbell = Doorbell()
    inbox: Inbox[str] = Inbox(10, doorbell)
    returned: list[float] = []
    seen = doorbell.rings

    def loop() -> None:
        started = time.monotonic()
        doorbell.wait(seen, 600.0)
        returned.append(time.monotonic() - started)

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    assert poll_until(lambda: doorbell._pumping, 10.0)  # blocked on the queue, as a node loop is
    doorbell.wake()
    thread.join(10.0)
    assert not thread.is_alive() and returned and returned[0] < 10.0
    assert inbox.drain() == [] and len(inbox) == 0 and inbox.received == 0
    assert doorbell.rings == seen + 1
    assert doorbell.wait(doorbell.rings, 0.05) == seen + 1  # nothing left posted: it waits again
