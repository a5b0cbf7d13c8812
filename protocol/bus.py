"""The Bus interface every process talks through, and the inboxes it fills.

Transports (Zenoh, or the in-process MemoryBus for tests) deliver on their own threads; they
only put raw samples into bounded inboxes and ring the bus's doorbell. The node's own thread
waits on the doorbell, drains the inboxes, decodes, and calls its pure core. So no domain code
ever runs on a transport thread, and a slow node drops old sensor samples instead of stalling
the transport (bounded queues count what they drop).
"""

from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Generic, Self, TypeVar

from protocol.codec import DecodeError, decode, encode
from protocol.keys import Keys
from protocol.messages import Family, ProtocolError, WireModel

T = TypeVar("T")


class Doorbell:
    """Rung by transports whenever any inbox of the bus receives something."""

    def __init__(self) -> None:
        self._condition = threading.Condition(threading.Lock())  # not the default RLock: rung per sample
        self._rings = 0

    def ring(self) -> None:
        with self._condition:
            self._rings += 1
            self._condition.notify_all()

    def wait(self, seen: int, timeout_s: float) -> int:
        """Block until the ring count passes ``seen`` or the timeout; return the count."""
        with self._condition:
            self._condition.wait_for(lambda: self._rings != seen, timeout=timeout_s)
            return self._rings

    @property
    def rings(self) -> int:
        with self._condition:
            return self._rings


class Inbox(Generic[T]):
    """A bounded thread-safe FIFO. When full, the oldest item is dropped and counted.

    ``capacity=1`` gives latest-wins, what sensor streams want.
    """

    def __init__(self, capacity: int, doorbell: Doorbell | None = None) -> None:
        if capacity < 1:
            raise ValueError("capacity must be at least 1")
        self.capacity = capacity
        self._items: deque[T] = deque()
        self._condition = threading.Condition(threading.Lock())  # not the default RLock: taken per sample
        self._doorbell = doorbell
        self.dropped = 0
        self.received = 0

    def put(self, item: T) -> None:
        with self._condition:
            if len(self._items) >= self.capacity:
                self._items.popleft()
                self.dropped += 1
            self._items.append(item)
            self.received += 1
            self._condition.notify_all()
        if self._doorbell is not None:
            self._doorbell.ring()

    def get(self, timeout_s: float | None = None) -> T | None:
        """The oldest item, waiting up to ``timeout_s`` (None: forever); None on timeout."""
        with self._condition:
            if not self._condition.wait_for(lambda: bool(self._items), timeout=timeout_s):
                return None
            return self._items.popleft()

    def drain(self) -> list[T]:
        with self._condition:
            items = list(self._items)
            self._items.clear()
            return items

    def __len__(self) -> int:
        with self._condition:
            return len(self._items)


@dataclass(frozen=True)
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
            cached = (family, outcome)
            object.__setattr__(self, "_decoded", cached)  # a cache, not state: the sample stays as it came
        if isinstance(cached[1], DecodeError):
            raise cached[1].with_traceback(None)
        return cached[1]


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
