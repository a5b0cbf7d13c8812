"""The Bus interface every process talks through, and the inboxes it fills.

Transports (Zenoh, or the in-process MemoryBus for tests) deliver on their own threads; all
they do there is post the raw sample to the bus's doorbell, one queue per bus, in the order
the samples came. The node's own thread waits on the doorbell, and whichever thread waits or
drains moves what was posted into the bounded inboxes (converting it to a Received there, not
on the transport's thread), then decodes and calls its pure core. So no domain code ever runs
on a transport thread, and a slow node drops old sensor samples instead of stalling the
transport (bounded queues count what they drop).

Why one queue (a C ``queue.SimpleQueue``) rather than a lock and a condition per inbox: a
transport callback holds the GIL, and every Python-level step in it delays the node thread
it has just woken (issue 19: callback and queue wake-up were most of the bus's overhead over
raw Zenoh). One C ``put`` is the only thing a callback does; the node blocks in one C ``get``.
"""

from __future__ import annotations

import itertools
import queue
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, Self, TypeVar, cast

from protocol.codec import DecodeError, decode, encode
from protocol.keys import Keys
from protocol.messages import Family, ProtocolError, WireModel

T = TypeVar("T")
R = TypeVar("R")

_Posted = tuple["Inbox[Any]", Callable[[Any, int, int], Any] | None, Any, int]
"""A posted item for one inbox: (inbox, convert or None, the raw sample or the item, wall clock
ns at posting). ``convert(raw, wall_ns, arrival)`` makes the inbox item on the taking thread."""

Route = Callable[[Any, int], "tuple[Inbox[Any], Any] | None"]
"""How a transport finds the inbox of a sample it posted bare: ``(raw, arrival) -> (inbox,
item)``, None when no inbox wants it any more (its subscription was closed since)."""


class Doorbell:
    """Rung by transports whenever any inbox of the bus receives something.

    Everything posted goes through one FIFO (``post`` from any thread) and is moved into its
    inbox, in posting order, by one thread at a time: the one blocked in the queue's ``get``
    (``_pumping``), or, when nobody is, whoever drains, waits or reads a count. So the items
    in the inboxes are always a prefix of what was posted (a node that drains one inbox and
    then another sees everything that came before what it took first), and ``arrival``
    numbers follow the posting order, across keys.

    What was posted waits in the FIFO until a thread takes (a node's loop takes at least
    once per poll period); the inboxes' bounds apply as it is moved.
    """

    def __init__(self) -> None:
        self._posted: queue.SimpleQueue[object] = queue.SimpleQueue()
        self.post: Callable[[object], None] = self._posted.put
        """Hand one item to the bus from any thread: a ``_Posted`` tuple, or a raw sample the
        ``route`` finds the inbox for. A C function: a transport may run it as its callback
        as it is, with no Python frame on the transport's thread (see protocol/zenoh_bus.py)."""
        self.route: Route = _unroutable
        self.lock = threading.Lock()
        """Guards the items and counts of every inbox of this bus, and the fields below."""
        self._delivered = threading.Condition(self.lock)
        self._rings = 0
        self._pumping = False  # a thread waits in self._posted.get, outside the lock
        self._followers = 0  # threads waiting for that thread's deliveries
        self._arrivals = itertools.count(1)

    def feeder(self, inbox: Inbox[T], convert: Callable[[R, int, int], T]) -> Callable[[R], None]:
        """A callback a transport runs per raw sample ``R`` for ``inbox``: one post, stamped
        with the wall clock, and converted by ``convert`` on the taking thread."""
        post, clock = self._posted.put, time.time_ns

        def feed(raw: R) -> None:
            post((inbox, convert, raw, clock()))

        return feed

    def settle_locked(self) -> None:
        """With ``lock`` held: move what was posted into the inboxes, unless the thread blocked
        on the queue holds an item (it moves everything when it has the lock again)."""
        if not self._pumping and self._posted.qsize():
            self._pump_locked()

    def _pump_locked(self) -> None:
        posted = self._posted
        count = posted.qsize()
        if not count:  # the common case of a drain or a wait: one C call, no loop set up
            return
        # What is there now and no more: a sender posting as fast as this moves (a world at
        # full rate into a recorder's bus) would otherwise keep the taker here for good, never
        # back to its stop flag. Only the pumping thread takes from the queue, nobody pumps now.
        deliver, take = self._deliver_locked, posted.get_nowait
        for _ in range(count):
            deliver(take())
        if self._followers:
            self._delivered.notify_all()

    def wake(self) -> None:
        """Return a thread blocked in ``wait`` (a node loop's ``wait_for_input``) now, as an
        arriving item would, with nothing delivered: call it after setting a node's stop flag
        from another thread, so the loop sees the flag at once. A put is also what ends a take
        CPython left blocked past its timeout (``take_posted``). Not from a signal handler: run
        inside that thread's interrupted get, the put may leave the queue's lock state wrong."""
        self._posted.put(_WAKE)

    def _deliver_locked(self, entry: object) -> None:
        if type(entry) is tuple:
            inbox, convert, raw, wall = cast("_Posted", entry)
            inbox.store_locked(raw if convert is None else convert(raw, wall, next(self._arrivals)))
        elif entry is _WAKE:
            pass  # only the ring below, which a waiter compares; no inbox gets anything
        else:
            routed = self.route(entry, next(self._arrivals))
            if routed is None:
                return
            routed[0].store_locked(routed[1])
        self._rings += 1

    def await_locked(self, ready: Callable[[], bool], timeout_s: float | None) -> bool:
        """With ``lock`` held: move posted items until ``ready()`` or the timeout (None: no
        limit); True if ready. The lock is let go only while blocked."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            self.settle_locked()
            if ready():
                return True
            remaining = None if deadline is None else deadline - time.monotonic()
            if remaining is not None and remaining <= 0:
                return False
            if self._pumping:  # another thread blocks on the queue: it delivers and notifies
                self._followers += 1
                try:
                    self._delivered.wait(remaining)
                finally:
                    self._followers -= 1
                continue
            self._pumping = True
            self.lock.release()
            try:
                entry = take_posted(self._posted, remaining)
            finally:
                self.lock.acquire()
                self._pumping = False
            if entry is not None:
                self._deliver_locked(entry)
            self._pump_locked()
            if self._followers:
                self._delivered.notify_all()  # what came, or the place on the queue is free

    def wait(self, seen: int, timeout_s: float) -> int:
        """Block until the ring count passes ``seen`` or the timeout; return the count."""
        with self.lock:
            self.await_locked(lambda: self._rings != seen, timeout_s)
            return self._rings

    @property
    def rings(self) -> int:
        """How many items went into this bus's inboxes so far, and wakes (what is still posted not counted)."""
        with self.lock:
            return self._rings


def take_posted(posted: queue.SimpleQueue[object], timeout_s: float | None) -> object | None:
    """The next item of ``posted``, waiting at most ``timeout_s`` seconds (None: no limit); None
    if nothing came in that time.

    A ``get_nowait`` comes first, and not for speed: CPython 3.11 and 3.12's
    ``SimpleQueue.get(timeout=t)`` can block past ``t`` until the next put, for good if none
    comes. When the queue's internal lock is free as the get begins (as it is after a put whose
    item was taken, which is what the doorbell's pump does), the get takes that lock at once and
    then re-reads its deadline; if its thread was descheduled for more than ``t`` + 1 us in
    between, the remaining time is negative, and a negative timeout to the lock's acquire means
    "wait forever" (3.13's rewrite returns Empty there). On a loaded machine that is how node
    threads missed their stop once every sender had gone quiet (issue 19 item 5: py-spy showed a
    get of 51 us still blocked 258 s later; tests/protocol/test_doorbell.py reproduces it). A
    get_nowait that finds nothing leaves that lock held, so the timed get that follows starts
    with a timed acquire of the whole ``t``, and a put that wakes it has appended its item
    before: the get returns it without re-reading the deadline. Only the one thread that pumps
    takes from the queue, so nothing frees the lock in between. Left: a signal handled during
    the wait makes the get re-read its deadline, and if that has passed by then, the get waits
    for the next put (a stop handler that only sets an event takes microseconds).
    """
    try:
        return posted.get_nowait()
    except queue.Empty:
        pass
    try:
        return posted.get(timeout=timeout_s)
    except queue.Empty:
        return None


_WAKE = object()
"""What ``Doorbell.wake`` posts: counted as a ring, delivered nowhere."""


def _unroutable(raw: object, _arrival: int) -> tuple[Inbox[Any], Any] | None:
    raise TypeError(f"a bare {type(raw).__name__} was posted to a doorbell without a route")


class Inbox(Generic[T]):
    """A bounded thread-safe FIFO. When full, the oldest item is dropped and counted.

    ``capacity=1`` gives latest-wins, what sensor streams want. Its items and counts are
    guarded by its doorbell's lock (one per bus).
    """

    def __init__(self, capacity: int, doorbell: Doorbell | None = None) -> None:
        if capacity < 1:
            raise ValueError("capacity must be at least 1")
        self.capacity = capacity
        self._items: deque[T] = deque()
        self._doorbell = doorbell if doorbell is not None else Doorbell()
        self._dropped = 0
        self._received = 0

    def put(self, item: T) -> None:
        """Deliver ``item`` as it is (from any thread; the MemoryBus's sender, a test)."""
        self._doorbell.post((self, None, item, 0))

    def store_locked(self, item: T) -> None:
        """With the doorbell's lock held (the doorbell's delivery): append, dropping the oldest."""
        if len(self._items) >= self.capacity:
            self._items.popleft()
            self._dropped += 1
        self._items.append(item)
        self._received += 1

    def get(self, timeout_s: float | None = None) -> T | None:
        """The oldest item, waiting up to ``timeout_s`` (None: forever); None on timeout."""
        bell = self._doorbell
        with bell.lock:
            if not bell.await_locked(lambda: bool(self._items), timeout_s):
                return None
            return self._items.popleft()

    def drain(self) -> list[T]:
        bell = self._doorbell
        with bell.lock:
            bell.settle_locked()
            if not self._items:
                return []
            items = list(self._items)
            self._items.clear()
            return items

    def _counted(self) -> tuple[int, int, int]:
        bell = self._doorbell
        with bell.lock:
            bell.settle_locked()
            return len(self._items), self._dropped, self._received

    @property
    def dropped(self) -> int:
        """Items dropped so far (the oldest, when full), everything posted until now moved first."""
        return self._counted()[1]

    @property
    def received(self) -> int:
        """Items received so far, dropped ones included (everything posted until now moved first)."""
        return self._counted()[2]

    def __len__(self) -> int:
        return self._counted()[0]


@dataclass(frozen=True, init=False)
class Received:
    """One raw sample as the transport delivered it; decode it on the node's thread."""

    key: str
    payload: bytes
    encoding: str | None
    received_wall_ns: int
    arrival: int = 0  # the session's count of samples so far (Zenoh: arrival order across keys); 0 if uncounted
    _decoded: ClassVar[tuple[str | Family | None, WireModel | DecodeError] | None] = None
    """The outcome of the last ``decode`` of this sample, set on the instance by ``decode``
    (a class default, not a field: the transport's callback builds one per sample)."""

    def __init__(self, key: str, payload: bytes, encoding: str | None, received_wall_ns: int, arrival: int = 0) -> None:
        # one dict update, not the frozen dataclass's five object.__setattr__ calls: one
        # Received is built per sample (1.0 us against 1.5 us; the bus's hot path, issue 19)
        self.__dict__.update(
            key=key, payload=payload, encoding=encoding, received_wall_ns=received_wall_ns, arrival=arrival
        )

    def decode(self, family: str | Family | None = None) -> WireModel:
        """The message, or DecodeError (and nothing else).

        Parsed once: the outcome is kept, so a receiver that first reads a sample's stamp and
        then handles it (agents/runtime/payload.py) does not parse it twice.
        """
        cached = self._decoded
        if cached is None or cached[0] != family:
            try:
                outcome: WireModel | DecodeError = decode(self.payload, self.encoding, family)
            except DecodeError as error:
                outcome = error
            # a cache, not state: the sample stays as it came (its dict, not the frozen setattr)
            self.__dict__["_decoded"] = (family, outcome)
        else:
            outcome = cached[1]
        if isinstance(outcome, DecodeError):
            raise outcome.with_traceback(None)
        return outcome


@dataclass(frozen=True)
class ReplyResult:
    """One reply to a request: a decoded message, or the error (typed, or transport-level)."""

    key: str
    message: WireModel | None
    error: DecodeError | None = None
    payload: bytes = b""  # the reply as it came (a conformance check may need the raw JSON)

    @property
    def ok(self) -> bool:
        return self.message is not None and not isinstance(self.message, ProtocolError)


@dataclass(frozen=True)
class PresenceEvent:
    """A liveliness token appeared (``alive``) or disappeared."""

    key: str
    agent_id: str | None
    alive: bool
    received_wall_ns: int
    arrival: int = 0
    """The session's count of samples and events so far, shared with :class:`Received`, so a
    node can tell a report its peer sent before its token went from one sent after (0: uncounted)."""


class IncomingRequest(ABC):
    """A request waiting for the node to answer; ``finish`` must follow the replies."""

    key: str
    payload: bytes | None
    encoding: str | None

    def decode(self, family: str | Family | None = None) -> WireModel | None:
        """The request payload as a message; None for an empty payload; DecodeError if bad."""
        if not self.payload:
            return None
        return decode(self.payload, self.encoding, family)

    def reply(self, message: WireModel) -> None:
        payload, encoding = encode(message)
        self.reply_raw(payload, encoding)

    @abstractmethod
    def reply_raw(self, payload: bytes, encoding: str) -> None: ...

    @abstractmethod
    def finish(self) -> None:
        """No more replies: the requester's get completes without waiting for its timeout."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.finish()


class Closeable(ABC):
    @abstractmethod
    def close(self) -> None: ...


@dataclass
class Subscription:
    """A declared subscriber and its inbox of Received samples."""

    key_expr: str
    inbox: Inbox[Received]
    _close: Callable[[], None]

    def drain(self) -> list[Received]:
        return self.inbox.drain()

    def get(self, timeout_s: float | None = None) -> Received | None:
        return self.inbox.get(timeout_s)

    def close(self) -> None:
        self._close()


@dataclass
class RequestServer:
    """A declared queryable and its inbox of IncomingRequest."""

    key_expr: str
    inbox: Inbox[IncomingRequest]
    _close: Callable[[], None]

    def drain(self) -> list[IncomingRequest]:
        return self.inbox.drain()

    def get(self, timeout_s: float | None = None) -> IncomingRequest | None:
        return self.inbox.get(timeout_s)

    def close(self) -> None:
        self._close()


@dataclass
class PresenceWatcher:
    """Liveliness events for a key expression; ``alive`` is the set of keys present now."""

    key_expr: str
    inbox: Inbox[PresenceEvent]
    _close: Callable[[], None]

    def drain(self) -> list[PresenceEvent]:
        return self.inbox.drain()

    def get(self, timeout_s: float | None = None) -> PresenceEvent | None:
        return self.inbox.get(timeout_s)

    def close(self) -> None:
        self._close()


@dataclass
class PresenceToken:
    key: str
    _close: Callable[[], None]

    def close(self) -> None:
        self._close()


class Bus(ABC):
    """Publish/subscribe, request/reply and presence over some transport, with typed messages."""

    def __init__(self, keys: Keys) -> None:
        self.keys = keys
        self.doorbell = Doorbell()

    # -- publish / subscribe -------------------------------------------------------------------
    def publish(self, key: str, message: WireModel) -> None:
        payload, encoding = encode(message)
        self.publish_raw(key, payload, encoding)

    @abstractmethod
    def publish_raw(self, key: str, payload: bytes, encoding: str | None) -> None:
        """Publish bytes as they are (replay, and malformed-input tests)."""

    @abstractmethod
    def subscribe(self, key_expr: str, capacity: int = 1024) -> Subscription:
        """Samples on keys matching ``key_expr`` go to a bounded inbox (capacity 1: latest wins)."""

    # -- request / reply -----------------------------------------------------------------------
    @abstractmethod
    def serve(self, key_expr: str, capacity: int = 64) -> RequestServer:
        """Requests on keys matching ``key_expr`` go to an inbox; the node answers them."""

    def request(self, key: str, message: WireModel | None, timeout_s: float) -> list[ReplyResult]:
        """Send a request and wait for every server to finish, at most ``timeout_s`` seconds."""
        if message is None:
            return self.request_raw(key, None, None, timeout_s)
        payload, encoding = encode(message)
        return self.request_raw(key, payload, encoding, timeout_s)

    @abstractmethod
    def request_raw(
        self, key: str, payload: bytes | None, encoding: str | None, timeout_s: float
    ) -> list[ReplyResult]: ...

    # -- presence ------------------------------------------------------------------------------
    @abstractmethod
    def declare_presence(self, agent_id: str, key: str | None = None) -> PresenceToken:
        """A liveliness token on ``keys.presence(agent_id)`` (or on ``key``, the world's own),
        gone when closed or when the process dies."""

    @abstractmethod
    def watch_presence(self, key_expr: str, capacity: int = 256) -> PresenceWatcher:
        """Appear/disappear events for tokens matching ``key_expr``, present ones included."""

    # -- waiting -------------------------------------------------------------------------------
    def wait_for_input(self, timeout_s: float, seen: int | None = None) -> int:
        """Block until any inbox of this bus receives something after ring ``seen``.

        Returns the ring count to pass as ``seen`` next time, so nothing is missed
        between a drain and the next wait.
        """
        return self.doorbell.wait(self.doorbell.rings if seen is None else seen, timeout_s)

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def wall_ns() -> int:
    """Receive time stamps: wall clock, for the recorder's log time and latency metrics only."""
    return time.time_ns()


def poll_until(condition: Callable[[], bool], timeout_s: float, interval_s: float = 0.005) -> bool:
    """Poll ``condition`` until it holds or the wall-clock deadline passes (tests, tools)."""
    deadline = time.monotonic() + timeout_s
    while True:
        if condition():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(interval_s)
