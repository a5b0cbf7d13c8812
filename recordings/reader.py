"""Read a session's MCAP file, complete or truncated (a recorder killed mid-session).

Always a sequential read with the mcap library's StreamReader, so a file without summary
or footer yields everything up to its last complete chunk; ``complete`` and ``error`` say
whether the file ended properly and, if not, why, and ``recovered_bytes`` how far it got.
Undecodable payloads (attachments ``anchoring.undecodable:<key>``, or in older files a
channel flagged ``anchoring.undecodable``) come back as messages of their key, flagged.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from recordings.session_writer import ENCODING_KEY, RAW_MEDIA_TYPE, UNDECODABLE_ATTACHMENT_PREFIX, UNDECODABLE_FLAG


@dataclass(frozen=True)
class RecordedMessage:
    """One recorded sample: where it came from, when, and its bytes as they were on the wire."""

    key: str
    schema_name: str
    encoding: str | None
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    undecodable: bool


@dataclass
class Recording:
    path: Path
    messages: list[RecordedMessage] = field(default_factory=list)
    schemas: dict[str, bytes] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: list[tuple[str, str, bytes]] = field(default_factory=list)
    complete: bool = False
    error: str | None = None
    recovered_bytes: int = 0
    total_bytes: int = 0


def read_recording(path: str | Path) -> Recording:
    """Everything readable in the file; never raises for a damaged file (see ``error``)."""
    path = Path(path)
    recording = Recording(path=path, total_bytes=path.stat().st_size)
    schemas_by_id: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    raw: list[RecordedMessage] = []
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, record_size_limit=256 * 2**20).records:
                if isinstance(record, Schema):
                    schemas_by_id[record.id] = record
                    recording.schemas[record.name] = record.data
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is None:
                        continue
                    schema = schemas_by_id.get(channel.schema_id)
                    recording.messages.append(
                        RecordedMessage(
                            key=channel.topic,
                            schema_name=schema.name if schema else "",
                            encoding=channel.metadata.get(ENCODING_KEY) or None,
                            log_time_ns=record.log_time,
                            publish_time_ns=record.publish_time,
                            sequence=record.sequence,
                            data=bytes(record.data),
                            undecodable=channel.metadata.get(UNDECODABLE_FLAG) == "true",
                        )
                    )
                elif isinstance(record, Metadata):
                    recording.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Attachment) and record.name.startswith(UNDECODABLE_ATTACHMENT_PREFIX):
                    raw.append(
                        RecordedMessage(
                            key=record.name.removeprefix(UNDECODABLE_ATTACHMENT_PREFIX),
                            schema_name="",
                            encoding=None if record.media_type == RAW_MEDIA_TYPE else record.media_type,
                            log_time_ns=record.log_time,
                            publish_time_ns=record.log_time,
                            sequence=-1,
                            data=bytes(record.data),
                            undecodable=True,
                        )
                    )
                elif isinstance(record, Attachment):
                    recording.attachments.append((record.name, record.media_type, bytes(record.data)))
                elif isinstance(record, Footer):
                    recording.complete = True
                recording.recovered_bytes = stream.tell()
        except Exception as error:  # noqa: BLE001 - a damaged file is reported, not raised
            recording.error = f"{type(error).__name__}: {error}"
    if recording.complete:
        recording.recovered_bytes = recording.total_bytes
    if raw:
        recording.messages = list(heapq.merge(recording.messages, raw, key=lambda m: m.log_time_ns))
    return recording
