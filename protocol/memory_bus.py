"""An in-process Bus for unit tests: several MemoryBus instances on one MemoryNetwork.

Same semantics as the Zenoh bus where tests can see them: key-expression matching (Zenoh's
own rules, through zenoh.KeyExpr, without opening a session), bounded inboxes filled on the
sender's thread, requests that complete when every matching server has finished or the
timeout passes, liveliness tokens with history, and a ``kill`` that drops a bus's tokens
as a crashed process would.
"""

from __future__ import annotations

import itertools
import threading
import time

import zenoh

from protocol.bus import (
    Bus,
    Inbox,
    IncomingRequest,
    PresenceEvent,
    PresenceToken,
    PresenceWatcher,
    Received,
    ReplyResult,
    RequestServer,
    Subscription,
    wall_ns,
)
from protocol.codec import DecodeError, decode
from protocol.keys import Keys


def _intersects(a: str, b: str) -> bool:
    return zenoh.KeyExpr(a).intersects(zenoh.KeyExpr(b))


class _PendingRequest:
    def __init__(self, servers: int) -> None:
        self.replies: list[ReplyResult] = []
        self.remaining = servers
        self.condition = threading.Condition()


class _MemoryIncomingRequest(IncomingRequest):
    def __init__(self, key: str, payload: bytes | None, encoding: str | None, pending: _PendingRequest) -> None:
        self.key = key
        self.payload = payload
        self.encoding = encoding
        self._pending = pending
        self._finished = False

    def reply_raw(self, payload: bytes, encoding: str) -> None:
        if self._finished:
            raise RuntimeError("reply after finish")
        try:
            result = ReplyResult(self.key, decode(payload, encoding), payload=bytes(payload))
        except DecodeError as error:
            result = ReplyResult(self.key, None, error, bytes(payload))
        with self._pending.condition:
            self._pending.replies.append(result)

    def finish(self) -> None:
        if self._finished:
            return
        self._finished = True
        with self._pending.condition:
            self._pending.remaining -= 1
            self._pending.condition.notify_all()


class MemoryNetwork:
    """The shared medium of several MemoryBus instances (one per simulated process)."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._ids = itertools.count()
        self._arrivals = itertools.count(1)
        self.subscribers: dict[int, tuple[str, Inbox[Received]]] = {}
        self.servers: dict[int, tuple[str, Inbox[IncomingRequest]]] = {}
        self.tokens: dict[int, tuple[str, int]] = {}
        self.watchers: dict[int, tuple[str, Inbox[PresenceEvent], Keys]] = {}

    def next_id(self) -> int:
        return next(self._ids)

    def next_arrival(self) -> int:
        """The next sample's place in the one delivery order of this network (as a Zenoh
        session counts its samples' arrival across keys); call under ``lock``."""
        return next(self._arrivals)

    @property
    def lock(self) -> threading.RLock:
        return self._lock


class MemoryBus(Bus):
    """One participant on a MemoryNetwork. Thread-safe; run each node on its own thread."""

    def __init__(self, network: MemoryNetwork | None = None, keys: Keys | None = None) -> None:
        super().__init__(keys or Keys())
        self.network = network or MemoryNetwork()
        self._bus_id = self.network.next_id()
        self._owned: list[tuple[str, int]] = []
        self._closed = False

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("bus is closed")

    def publish_raw(self, key: str, payload: bytes, encoding: str | None) -> None:
        self._check_open()
        zenoh.KeyExpr(key)  # a malformed key is an error here as on Zenoh
        with self.network.lock:  # numbered and delivered in one order, as one router forwards
            sample = Received(key, bytes(payload), encoding, wall_ns(), self.network.next_arrival())
            targets = [inbox for expr, inbox in self.network.subscribers.values() if _intersects(expr, key)]
            for inbox in targets:
                inbox.put(sample)

    def subscribe(self, key_expr: str, capacity: int = 1024) -> Subscription:
        self._check_open()
        zenoh.KeyExpr(key_expr)
        inbox: Inbox[Received] = Inbox(capacity, self.doorbell)
        handle = self.network.next_id()
        with self.network.lock:
            self.network.subscribers[handle] = (key_expr, inbox)
        self._owned.append(("subscribers", handle))
        return Subscription(key_expr, inbox, lambda: self._remove("subscribers", handle))

    def serve(self, key_expr: str, capacity: int = 64) -> RequestServer:
        self._check_open()
        zenoh.KeyExpr(key_expr)
        inbox: Inbox[IncomingRequest] = Inbox(capacity, self.doorbell)
        handle = self.network.next_id()
        with self.network.lock:
            self.network.servers[handle] = (key_expr, inbox)
        self._owned.append(("servers", handle))
        return RequestServer(key_expr, inbox, lambda: self._remove("servers", handle))

    def request_raw(self, key: str, payload: bytes | None, encoding: str | None, timeout_s: float) -> list[ReplyResult]:
        self._check_open()
        with self.network.lock:
            targets = [inbox for expr, inbox in self.network.servers.values() if _intersects(expr, key)]
        pending = _PendingRequest(len(targets))
        for inbox in targets:
            inbox.put(_MemoryIncomingRequest(key, payload, encoding, pending))
        deadline = time.monotonic() + timeout_s
        with pending.condition:
            pending.condition.wait_for(lambda: pending.remaining <= 0, timeout=max(0.0, deadline - time.monotonic()))
            return list(pending.replies)

    def declare_presence(self, agent_id: str, key: str | None = None) -> PresenceToken:
        self._check_open()
        key = key or self.keys.presence(agent_id)
        handle = self.network.next_id()
        with self.network.lock:
            self.network.tokens[handle] = (key, self._bus_id)
            watchers = list(self.network.watchers.values())
            arrival = self.network.next_arrival()
        self._owned.append(("tokens", handle))
        for expr, inbox, keys in watchers:
            if _intersects(expr, key):
                inbox.put(PresenceEvent(key, keys.agent_of(key), True, wall_ns(), arrival))
        return PresenceToken(key, lambda: self._remove("tokens", handle))

    def watch_presence(self, key_expr: str, capacity: int = 256) -> PresenceWatcher:
        self._check_open()
        inbox: Inbox[PresenceEvent] = Inbox(capacity, self.doorbell)
        handle = self.network.next_id()
        with self.network.lock:
            self.network.watchers[handle] = (key_expr, inbox, self.keys)
            present = [key for key, _ in self.network.tokens.values() if _intersects(key_expr, key)]
            arrival = self.network.next_arrival()
        for key in present:
            inbox.put(PresenceEvent(key, self.keys.agent_of(key), True, wall_ns(), arrival))
        self._owned.append(("watchers", handle))
        return PresenceWatcher(key_expr, inbox, lambda: self._remove("watchers", handle))

    def _remove(self, table: str, handle: int) -> None:
        with self.network.lock:
            entry = getattr(self.network, table).pop(handle, None)
            watchers = list(self.network.watchers.values()) if table == "tokens" else []
            arrival = self.network.next_arrival()
        if table == "tokens" and entry is not None:
            key = entry[0]
            for expr, inbox, keys in watchers:
                if _intersects(expr, key):
                    inbox.put(PresenceEvent(key, keys.agent_of(key), False, wall_ns(), arrival))

    def kill(self) -> None:
        """Vanish as a crashed process does: every declaration of this bus is dropped."""
        self.close()

    def close(self) -> None:
        if self._closed:
            return
        for table, handle in reversed(self._owned):
            self._remove(table, handle)
        self._owned.clear()
        self._closed = True
