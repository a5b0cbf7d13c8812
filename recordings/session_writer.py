"""Write one session to MCAP: a channel per key, JSON messages under their JSON Schemas.

Follows the mcap library's own conventions: schemas are registered lazily, the first time
a message of that schema name is written; message encoding ``json``, schema encoding
``jsonschema``; log time = receive time, publish time = the message's own stamp. Chunks are
finished at least every ``flush_period_s`` of wall time, so a killed recorder loses at most
about that much. A payload that does not decode is still written, raw, as an attachment
named ``anchoring.undecodable:<key>`` (media type: its Zenoh encoding, or
application/octet-stream), log time = receive time: no channel carries bytes that are not
JSON, as MCAP has no registered message encoding for them, and Foxglove loads every channel.
Nothing is dropped; the reader returns those payloads as messages of their key again.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

from protocol.bus import Received
from protocol.codec import DecodeError, decode
from protocol.messages import Message
from protocol.schemas import schema_documents

UNDECODABLE_FLAG = "anchoring.undecodable"
"""Channel metadata of recordings written before undecodable payloads became attachments."""
UNDECODABLE_ATTACHMENT_PREFIX = "anchoring.undecodable:"
RAW_MEDIA_TYPE = "application/octet-stream"
ENCODING_KEY = "anchoring.encoding"
PROFILE = "anchoring"


def message_stamp_ns(message: object) -> int | None:
    """The simulation-time stamp a message carries: its header, or a Foxglove timestamp."""
    if isinstance(message, Message):
        return message.header.stamp_ns
    timestamp = getattr(message, "timestamp", None)
    if timestamp is not None and hasattr(timestamp, "to_ns"):
        return timestamp.to_ns()
    # foxglove.SceneUpdate and foxglove.FrameTransforms carry their stamps on their parts.
    for part in (
        *getattr(message, "entities", ()),
        *getattr(message, "deletions", ()),
        *getattr(message, "transforms", ()),
    ):
        return part.timestamp.to_ns()
    return None


@dataclass
class WriteStats:
    messages: int = 0
    bytes: int = 0
    undecodable: int = 0
    per_key: Counter = field(default_factory=Counter)


class SessionWriter:
    """An open MCAP file for one session. ``close`` writes the summary and footer."""

    def __init__(
        self, stream: BinaryIO, chunk_size_bytes: int = 256 * 1024, flush_period_s: float = 0.5, clock=time.monotonic
    ) -> None:
        self._stream = stream
        self._writer = Writer(stream, chunk_size=chunk_size_bytes, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="anchoring")
        self._schema_texts = schema_documents()
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._sequence = 0
        self._flush_period_s = flush_period_s
        self._clock = clock
        self._last_flush = clock()
        self.stats = WriteStats()
        self._closed = False

    @classmethod
    def create(cls, path: Path, **kwargs) -> SessionWriter:
        path.parent.mkdir(parents=True, exist_ok=True)
        return cls(open(path, "wb"), **kwargs)

    def _schema_id(self, schema_name: str) -> int:
        if schema_name not in self._schemas:
            data = self._schema_texts[f"{schema_name}.json"].encode("utf-8")
            self._schemas[schema_name] = self._writer.register_schema(schema_name, "jsonschema", data)
        return self._schemas[schema_name]

    def _channel_id(self, key: str, schema_name: str, encoding: str | None) -> int:
        channel_key = (key, schema_name)
        if channel_key not in self._channels:
            self._channels[channel_key] = self._writer.register_channel(
                topic=key,
                message_encoding="json",
                schema_id=self._schema_id(schema_name),
                metadata={ENCODING_KEY: encoding or ""},
            )
        return self._channels[channel_key]

    def write(self, sample: Received) -> None:
        """Record one received sample, decodable or not."""
        try:
            message = decode(sample.payload, sample.encoding)
        except DecodeError:
            message = None
        if message is None:
            self._writer.add_attachment(
                create_time=sample.received_wall_ns,
                log_time=sample.received_wall_ns,
                name=UNDECODABLE_ATTACHMENT_PREFIX + sample.key,
                media_type=sample.encoding or RAW_MEDIA_TYPE,
                data=sample.payload,
            )
        else:
            stamp = message_stamp_ns(message)
            self._writer.add_message(
                channel_id=self._channel_id(sample.key, message.SCHEMA_NAME, sample.encoding),
                log_time=sample.received_wall_ns,
                data=sample.payload,
                publish_time=stamp if stamp is not None else sample.received_wall_ns,
                sequence=self._sequence,
            )
        undecodable = message is None
        self._sequence += 1
        self.stats.messages += 1
        self.stats.bytes += len(sample.payload)
        self.stats.undecodable += undecodable
        self.stats.per_key[sample.key] += 1
        self.maybe_flush()

    def maybe_flush(self) -> None:
        """Finish the current chunk if it has been open for ``flush_period_s``."""
        now = self._clock()
        if now - self._last_flush >= self._flush_period_s:
            self._writer.flush()
            self._last_flush = now

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.add_metadata(name, {k: str(v) for k, v in values.items()})

    def add_attachment(self, name: str, media_type: str, data: bytes, wall_ns: int) -> None:
        self._writer.add_attachment(create_time=wall_ns, log_time=wall_ns, name=name, media_type=media_type, data=data)

    def close(self, stats_metadata: bool = True) -> None:
        if self._closed:
            return
        self._closed = True
        if stats_metadata:
            self.add_metadata(
                "anchoring.recorder.stats",
                {
                    "messages": str(self.stats.messages),
                    "bytes": str(self.stats.bytes),
                    "undecodable": str(self.stats.undecodable),
                    "per_key": json.dumps(dict(self.stats.per_key)),
                },
            )
        self._writer.finish()
        self._stream.close()
