"""The Bus over Eclipse Zenoh: one session per process, opened after start, closed on exit.

Every subscription is its own Zenoh subscriber on exactly the key expression asked for, so a
process receives only the keys it reads (an agent never sees ``{r}/world/truth/**``, P-1.6, and
a router ACL can allow it its own keys only). Their callbacks are *direct*
(``zenoh.handlers.Callback(..., indirect=False)``): they run on Zenoh's receiving thread, in
the order the samples arrived on the session, and only post the zenoh.Sample to the bus's
doorbell (see protocol/bus.py); the node's thread copies it out (key, payload bytes once,
encoding) when it takes it. The callback is the doorbell queue's C ``put`` itself wherever it
can be (ZenohBus.subscribe): a Python function run by a thread Python did not start gets a
fresh thread state per call, and its first frame a fresh frame stack (strace: one mmap and one
munmap per sample), and that, not the work in it, was most of the callback's cost (issue 19: a
round trip through a Python callback took 1.6 times raw Zenoh's, through the C put 1.13 times,
both without the codec). zenoh-python's default (indirect) callbacks run each
subscriber on its own thread and lose the order of one sender's messages across keys
(measured: 2064 of 10 000 pairs published on two keys arrived the other way round; with direct
callbacks 0 of 10 000), and the lockstep needs that order (P-4.6, P-4.11). Queries are kept,
answered by the node's thread, then dropped explicitly, as zenoh-python asks (Query.drop), so
the querier is not left waiting.
"""

from __future__ import annotations

import contextlib
import itertools
import threading
from collections.abc import Callable
from pathlib import Path
from time import time_ns
from typing import Protocol, TypeVar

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
)
from protocol.bus_config import BusConfig, to_zenoh_json5
from protocol.codec import DecodeError, decode
from protocol.keys import Keys

# zenoh's stubs give several methods that return None no return type (insert_json5, put, reply,
# drop, undeclare, close): strict pyright calls those calls partially unknown, hence the
# `pyright: ignore[reportUnknownMemberType]` on them below.

_T = TypeVar("_T")


class _Declared(Protocol):
    """A subscriber, queryable or liveliness token: undeclared when its handle closes."""

    def undeclare(self) -> object: ...


class BusUnavailable(RuntimeError):
    """No session could be opened (in client mode: no router at the configured endpoints)."""


def zenoh_config(config: BusConfig) -> zenoh.Config:
    """A zenoh.Config from a BusConfig (a native JSON5 file first, our fields over it)."""
    if config.zenoh_config_file is not None:
        path = Path(config.zenoh_config_file)
        if not path.is_file():
            raise FileNotFoundError(f"Zenoh config file not found: {path}")
        native = zenoh.Config.from_file(str(path))
    else:
        native = zenoh.Config()
    for key, value in to_zenoh_json5(config).items():
        native.insert_json5(key, value)  # pyright: ignore[reportUnknownMemberType]
    return native


def _encoding_text(encoding: zenoh.Encoding | None) -> str | None:
    if encoding is None:
        return None
    text = str(encoding)
    return text or None


def _received(sample: zenoh.Sample, received_wall_ns: int, arrival: int) -> Received:
    """A sample as the Bus hands it on (on the node's thread: a zenoh.Sample owns its buffers,
    as those a FIFO channel keeps do, so it may be kept past the callback)."""
    return Received(
        str(sample.key_expr), sample.payload.to_bytes(), _encoding_text(sample.encoding), received_wall_ns, arrival
    )


def _presence_event(keys: Keys) -> Callable[[zenoh.Sample, int, int], PresenceEvent]:
    def event(sample: zenoh.Sample, received_wall_ns: int, arrival: int) -> PresenceEvent:
        key = str(sample.key_expr)
        return PresenceEvent(key, keys.agent_of(key), sample.kind == zenoh.SampleKind.PUT, received_wall_ns, arrival)

    return event


def _incoming_request(query: zenoh.Query, _received_wall_ns: int, _arrival: int) -> IncomingRequest:
    return _ZenohIncomingRequest(query)


def _direct(callback: Callable[[_T], None]) -> zenoh.handlers.Callback[_T]:
    """A callback Zenoh runs on its own receiving thread, in arrival order (see the module
    docstring); it must only queue the sample."""
    return zenoh.handlers.Callback(callback, indirect=False)


class _ZenohIncomingRequest(IncomingRequest):
    def __init__(self, query: zenoh.Query) -> None:
        self._query = query
        self.key = str(query.key_expr)
        self.payload = query.payload.to_bytes() if query.payload is not None else None
        self.encoding = _encoding_text(query.encoding)
        self._finished = False
        self._lock = threading.Lock()

    def reply_raw(self, payload: bytes, encoding: str) -> None:
        with self._lock:
            if self._finished:
                raise RuntimeError("reply after finish")
            self._query.reply(self._query.key_expr, payload, encoding=zenoh.Encoding(encoding))  # pyright: ignore[reportUnknownMemberType]

    def finish(self) -> None:
        with self._lock:
            if not self._finished:
                self._finished = True
                self._query.drop()  # pyright: ignore[reportUnknownMemberType]


LOCKSTEP_FAMILIES = frozenset({"clock", "lockstep", "link", "tasks", "state", "cmd"})


def congestion_control(keys: Keys, key: str) -> zenoh.CongestionControl:
    """P-1.9: what takes part in the lockstep waits for room rather than being dropped: a link
    message the world counted but its receiver never got stalls the clock for good (measured:
    the gesturer's ConversationEnd to the kit, lost on a loaded machine while the world ran
    free). So do truth events, one per pick, place or shuffle, the recording's only word on
    what was picked (occluders seed 8 of 25 Dec 2026: the pick's event, between two truth
    states that both arrived, was not recorded, and the campaign judged a right pick wrong).
    Sensor, truth-state and visualization streams, sent every tick, may drop."""
    if keys.family_of(key) in LOCKSTEP_FAMILIES or key == keys.truth_events():
        return zenoh.CongestionControl.BLOCK
    return zenoh.CongestionControl.DROP


class ZenohBus(Bus):
    """A Bus over one Zenoh session. Use as a context manager; ``close`` is idempotent."""

    def __init__(self, config: BusConfig | None = None) -> None:
        config = config or BusConfig()
        super().__init__(Keys(config.root))
        self.config = config
        try:
            self.session = zenoh.open(zenoh_config(config))
        except zenoh.ZError as error:
            where = f"connect {', '.join(config.connect)}" if config.connect else "no endpoint"
            raise BusUnavailable(
                f"cannot open a Zenoh session ({config.mode}, {where}): {str(error).split('  at ')[0].rstrip('!. ')}. "
                "Is a router running there (`anchoring router`)? Set the endpoint with --connect or "
                "ANCHORING_ZENOH_CONNECT."
            ) from None
        self._declared: list[_Declared] = []
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._encodings: dict[str, zenoh.Encoding] = {}
        self._lock = threading.Lock()
        self._closed = False
        self._routed: dict[int, tuple[zenoh.KeyExpr, Inbox[Received]]] = {}  # under doorbell.lock
        self._routes: dict[str, tuple[Inbox[Received], zenoh.Encoding, str | None]] = {}
        """key -> its routed inbox, as found, and the last encoding on that key with its text (a cache)"""
        self._handles = itertools.count()
        self.doorbell.route = self._route

    def publish_raw(self, key: str, payload: bytes, encoding: str | None) -> None:
        publisher = self._publishers.get(key)
        if publisher is None:
            with self._lock:
                publisher = self._publishers.get(key) or self.session.declare_publisher(
                    key, congestion_control=congestion_control(self.keys, key)
                )
                self._publishers[key] = publisher
        if encoding is None:
            publisher.put(payload)  # pyright: ignore[reportUnknownMemberType]
            return
        zenoh_encoding = self._encodings.get(encoding)
        if zenoh_encoding is None:
            zenoh_encoding = self._encodings.setdefault(encoding, zenoh.Encoding(encoding))
        publisher.put(payload, encoding=zenoh_encoding)  # pyright: ignore[reportUnknownMemberType]

    def subscribe(self, key_expr: str, capacity: int = 1024) -> Subscription:
        """A subscriber whose callback is the doorbell's ``post`` itself (a C function: no
        Python frame runs on Zenoh's thread, see _route), unless ``key_expr`` overlaps another
        such subscription of this bus; then a sample matching both comes once per subscriber
        and could not be told apart by its key, so this one posts with its inbox (a Python
        callback, Doorbell.feeder)."""
        inbox: Inbox[Received] = Inbox(capacity, self.doorbell)
        expr = zenoh.KeyExpr(key_expr)
        with self.doorbell.lock:
            routed = not any(expr.intersects(other) for other, _ in self._routed.values())
            handle = next(self._handles)
            if routed:
                self._routed[handle] = (expr, inbox)
        callback = self.doorbell.post if routed else self.doorbell.feeder(inbox, _received)
        subscriber = self.session.declare_subscriber(key_expr, _direct(callback))
        self._declared.append(subscriber)

        def close() -> None:
            self._undeclare(subscriber)
            with self.doorbell.lock:
                if self._routed.pop(handle, None) is not None:
                    self._routes = {key: kept for key, kept in self._routes.items() if kept[0] is not inbox}

        return Subscription(key_expr, inbox, close)

    def _route(self, sample: zenoh.Sample, arrival: int) -> tuple[Inbox[Received], Received] | None:
        """The inbox of a sample a routed subscription posted (under the doorbell's lock, on
        the taking thread): the one routed subscription whose expression matches its key (they
        do not overlap), and the sample copied out of Zenoh's buffer, stamped now."""
        key = str(sample.key_expr)
        route = self._routes.get(key)
        encoding = sample.encoding
        if route is None:
            concrete = zenoh.KeyExpr(key)
            inbox = next((kept for expr, kept in self._routed.values() if expr.intersects(concrete)), None)
            if inbox is None:
                return None  # its subscription was closed after Zenoh called it
            route = self._routes[key] = (inbox, encoding, _encoding_text(encoding))
        elif encoding != route[1]:  # a key's encoding rarely changes: comparing costs half of str()
            route = self._routes[key] = (route[0], encoding, _encoding_text(encoding))
        return route[0], Received(key, sample.payload.to_bytes(), route[2], time_ns(), arrival)

    def serve(self, key_expr: str, capacity: int = 64) -> RequestServer:
        inbox: Inbox[IncomingRequest] = Inbox(capacity, self.doorbell)
        queryable = self.session.declare_queryable(key_expr, self.doorbell.feeder(inbox, _incoming_request))
        self._declared.append(queryable)
        return RequestServer(key_expr, inbox, lambda: self._undeclare(queryable))

    def request_raw(self, key: str, payload: bytes | None, encoding: str | None, timeout_s: float) -> list[ReplyResult]:
        # None is zenoh's own default for payload and encoding: the same as leaving them out
        zenoh_encoding = zenoh.Encoding(encoding) if payload is not None and encoding is not None else None
        results: list[ReplyResult] = []
        for reply in self.session.get(key, payload=payload, encoding=zenoh_encoding, timeout=timeout_s):
            if reply.ok is not None:
                sample = reply.ok
                data = sample.payload.to_bytes()
                try:
                    message = decode(data, _encoding_text(sample.encoding))
                    results.append(ReplyResult(str(sample.key_expr), message, payload=data))
                except DecodeError as error:
                    results.append(ReplyResult(str(sample.key_expr), None, error, data))
            else:
                text = reply.err.payload.to_string() if reply.err is not None else "unknown error"
                if text == "Timeout":
                    continue  # as on every Bus: a timeout is the absence of further replies
                results.append(ReplyResult(key, None, DecodeError("internal", f"reply error: {text}"[:300])))
        return results

    def declare_presence(self, agent_id: str, key: str | None = None) -> PresenceToken:
        key = key or self.keys.presence(agent_id)
        token = self.session.liveliness().declare_token(key)
        self._declared.append(token)
        return PresenceToken(key, lambda: self._undeclare(token))

    def watch_presence(self, key_expr: str, capacity: int = 256) -> PresenceWatcher:
        inbox: Inbox[PresenceEvent] = Inbox(capacity, self.doorbell)
        feed = self.doorbell.feeder(inbox, _presence_event(self.keys))
        subscriber = self.session.liveliness().declare_subscriber(key_expr, _direct(feed), history=True)
        self._declared.append(subscriber)
        return PresenceWatcher(key_expr, inbox, lambda: self._undeclare(subscriber))

    def _undeclare(self, entity: _Declared) -> None:
        with self._lock:
            if entity not in self._declared:
                return
            self._declared.remove(entity)
        entity.undeclare()

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            declared, self._declared = self._declared, []
            publishers, self._publishers = list(self._publishers.values()), {}
        for entity in reversed(declared):
            with contextlib.suppress(Exception):  # best effort at shutdown; the session close follows
                entity.undeclare()
        for publisher in publishers:
            with contextlib.suppress(Exception):  # best effort at shutdown, as above
                publisher.undeclare()  # pyright: ignore[reportUnknownMemberType]
        self.session.close()  # pyright: ignore[reportUnknownMemberType]
