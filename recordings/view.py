"""The live view: bus samples to a Foxglove WebSocket server (foxglove-sdk), as a recording opens.

One Foxglove channel per key and schema, message encoding ``json``, schema encoding
``jsonschema`` with the same flat schema the recorder embeds, topic = the key, so a layout made
for a recording works on the live view and back. Foxglove's WebSocket player refuses a second
channel on a topic (an MCAP file may have several), so on a key that carries several schemas
(a link key: one per dialogue message) the first schema of its family is named by the key and
each other one ``<key>#<schema name>``. A client subscribes to a channel only once it is
advertised, so a channel created by its first message would lose that message: for those
keys every schema's channel is created up front, when the key is first seen or, for the
link and task keys, as soon as the agent's presence appears (``prepare_agent``).

Time is simulation time: every ``anchoring.Clock`` sets the server's time (the WebSocket
protocol's Time capability) and is the log time of what follows it; before the first Clock
the log time is 0.

The bridge forwards payloads as they are, without validating them (that is the recorder's and
`anchoring validate`'s job): a payload whose encoding names no known schema, or that is not a
JSON object, is not bridged and is counted. It never blocks its caller: the SDK keeps a
bounded backlog per client and drops the oldest message when a client cannot keep up.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

from protocol.codec import DecodeError, decode, schema_name_from_encoding
from protocol.keys import Keys
from protocol.messages import FAMILIES, Clock
from protocol.schemas import schema_documents

if TYPE_CHECKING:
    import foxglove  # imported when a bridge starts (its deprecated re-exports warn)

DEFAULT_VIEW_PORT = 8765
CLIENT_BACKLOG_MESSAGES = 1024
"""Per client, what the server buffers before it drops the oldest (foxglove-sdk's default)."""
SEVERAL_SCHEMAS_PER_KEY = frozenset({"link", "tasks", "state", "lockstep"})
"""Families whose every key carries several schemas (a viz key carries one, of many possible)."""


@dataclass
class BridgeStats:
    bridged: int = 0
    not_bridged: int = 0
    channels: int = 0


class FoxgloveBridge:
    """A Foxglove WebSocket server and the channels of everything fed to it. ``close`` stops it."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = DEFAULT_VIEW_PORT,
        name: str = "anchoring",
        backlog: int = CLIENT_BACKLOG_MESSAGES,
        keys: Keys | None = None,
    ) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # foxglove's own deprecated re-exports
            import foxglove
            from foxglove.websocket import Capability

        self._foxglove = foxglove
        self._context = foxglove.Context()
        self.server = foxglove.start_server(
            name=name,
            host=host,
            port=port,
            capabilities=[Capability.Time],
            context=self._context,
            message_backlog_size=backlog,
        )
        self._schemas = {name.removesuffix(".json"): text.encode("utf-8") for name, text in schema_documents().items()}
        self._channels: dict[tuple[str, str], foxglove.Channel] = {}
        self._keys = keys or Keys()
        self._lock = threading.Lock()
        self.sim_time_ns = 0
        self.stats = BridgeStats()

    @property
    def port(self) -> int:
        return self.server.port

    def _schemas_of(self, key: str, schema_name: str) -> list[str]:
        """The schemas whose channels a key gets, the one named by the key first."""
        family = self._keys.family_of(key)
        if family not in SEVERAL_SCHEMAS_PER_KEY:
            return [schema_name]
        names = [m.SCHEMA_NAME for m in FAMILIES[family].models]
        return names if schema_name in names else [*names, schema_name]

    def _create(self, key: str, schema_name: str, bare: bool) -> foxglove.Channel:
        schema = self._foxglove.Schema(name=schema_name, encoding="jsonschema", data=self._schemas[schema_name])
        topic = key if bare else f"{key}#{schema_name}"
        channel = self._foxglove.Channel(topic, schema=schema, message_encoding="json", context=self._context)
        self._channels[(key, schema_name)] = channel
        self.stats.channels += 1
        return channel

    def _channel(self, key: str, schema_name: str) -> foxglove.Channel:
        channel = self._channels.get((key, schema_name))
        if channel is None:
            named = self._schemas_of(key, schema_name)
            prepared = any((key, name) in self._channels for name in named)
            for index, name in enumerate(named):
                if (key, name) not in self._channels:
                    self._create(key, name, bare=index == 0 and not prepared)
            channel = self._channels[(key, schema_name)]
        return channel

    def prepare_agent(self, agent_id: str) -> None:
        """Create the channels of an agent's link and task keys before their first message."""
        with self._lock:
            for key in (self._keys.link(agent_id), self._keys.task(agent_id), self._keys.task_result(agent_id)):
                family_first = self._schemas_of(key, "")[0]
                self._channel(key, family_first)

    def feed(self, key: str, payload: bytes, encoding: str | None) -> bool:
        """Bridge one sample; False (and counted) when it is not bridged."""
        schema_name = schema_name_from_encoding(encoding)
        if schema_name not in self._schemas or payload[:64].lstrip()[:1] != b"{":
            self.stats.not_bridged += 1
            return False
        with self._lock:
            if schema_name == Clock.SCHEMA_NAME:
                self._advance_clock(payload, encoding)
            self._channel(key, schema_name).log(payload, log_time=self.sim_time_ns)
            self.stats.bridged += 1
        return True

    def _advance_clock(self, payload: bytes, encoding: str | None) -> None:
        try:
            clock = decode(payload, encoding, "clock")
        except DecodeError:
            return
        if isinstance(clock, Clock) and clock.sim_time_ns >= self.sim_time_ns:
            self.sim_time_ns = clock.sim_time_ns
            self.server.broadcast_time(clock.sim_time_ns)

    def close(self) -> None:
        with self._lock:
            channels, self._channels = list(self._channels.values()), {}
        for channel in channels:
            channel.close()
        self.server.stop()

    def __enter__(self) -> FoxgloveBridge:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
