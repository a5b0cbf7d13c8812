"""The Bus over Eclipse Zenoh: one session per process, opened after start, closed on exit.

Every subscription is its own Zenoh subscriber on exactly the key expression asked for, so a
process receives only the keys it reads (an agent never sees ``{r}/world/truth/**``, P-1.6, and
a router ACL can allow it its own keys only). Their callbacks are *direct*
(``zenoh.handlers.Callback(..., indirect=False)``): they run on Zenoh's receiving thread, in
the order the samples arrived on the session, and only copy the sample into an inbox and ring
the doorbell (see protocol/bus.py). zenoh-python's default (indirect) callbacks run each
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
    wall_ns,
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


def _received(sample: zenoh.Sample, arrival: int) -> Received:
    # copied out here: zenoh's sample buffers are not ours to keep past the callback
    return Received(
        str(sample.key_expr), sample.payload.to_bytes(), _encoding_text(sample.encoding), wall_ns(), arrival
    )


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


def _congestion_control(family: str | None) -> zenoh.CongestionControl:
    """P-1.9: what takes part in the lockstep waits for room rather than being dropped: a link
    message the world counted but its receiver never got stalls the clock for good (measured:
    the gesturer's ConversationEnd to the kit, lost on a loaded machine while the world ran
    free). Sensor, truth and visualization streams may drop."""
    return zenoh.CongestionControl.BLOCK if family in LOCKSTEP_FAMILIES else zenoh.CongestionControl.DROP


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
        self._arrivals = itertools.count(1)  # next() is atomic under the GIL; callbacks run one at a time

    def publish_raw(self, key: str, payload: bytes, encoding: str | None) -> None:
        publisher = self._publishers.get(key)
        if publisher is None:
            with self._lock:
                publisher = self._publishers.get(key) or self.session.declare_publisher(
                    key, congestion_control=_congestion_control(self.keys.family_of(key))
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
        inbox: Inbox[Received] = Inbox(capacity, self.doorbell)

        def on_sample(sample: zenoh.Sample) -> None:
            inbox.put(_received(sample, next(self._arrivals)))

        subscriber = self.session.declare_subscriber(key_expr, _direct(on_sample))
        self._declared.append(subscriber)
        return Subscription(key_expr, inbox, lambda: self._undeclare(subscriber))

    def serve(self, key_expr: str, capacity: int = 64) -> RequestServer:
        inbox: Inbox[IncomingRequest] = Inbox(capacity, self.doorbell)

        def on_query(query: zenoh.Query) -> None:
            inbox.put(_ZenohIncomingRequest(query))

        queryable = self.session.declare_queryable(key_expr, on_query)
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
        keys = self.keys

        def on_token(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            alive = sample.kind == zenoh.SampleKind.PUT
            inbox.put(PresenceEvent(key, keys.agent_of(key), alive, wall_ns(), next(self._arrivals)))

        subscriber = self.session.liveliness().declare_subscriber(key_expr, _direct(on_token), history=True)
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
