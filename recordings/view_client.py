"""A small client of the Foxglove WebSocket protocol (subprotocol ``foxglove.sdk.v1``).

What Foxglove itself does on "Open connection": read serverInfo and the channel
advertisements, subscribe, and decode the binary messageData frames (opcode 1: subscription
id u32, log time u64, payload) and time frames (opcode 2: time u64), all little-endian. Used
by `anchoring bench view` and the view's tests; written with the ``websockets`` library's
synchronous client, since no Python package ships a Foxglove client.
"""

from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass

from websockets.sync.client import connect
from websockets.typing import Subprotocol

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01
TIME = 0x02


@dataclass(frozen=True)
class MessageData:
    channel_id: int
    log_time_ns: int
    payload: bytes
    received_wall_ns: int


@dataclass(frozen=True)
class ServerTime:
    time_ns: int


class FoxgloveClient:
    """One connection; ``channels`` holds every advertised channel by id."""

    def __init__(self, url: str, timeout_s: float = 10.0) -> None:
        self._connection = connect(url, subprotocols=[Subprotocol(SUBPROTOCOL)], open_timeout=timeout_s, max_size=None)
        self.ws = self._connection.__enter__()
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}
        self.statuses: list[dict] = []
        self._subscriptions: dict[int, int] = {}
        self._next_subscription = 1

    def receive(self, timeout_s: float) -> MessageData | ServerTime | dict | None:
        """The next frame, decoded; None when nothing came within ``timeout_s``."""
        try:
            frame = self.ws.recv(timeout=timeout_s)
        except TimeoutError:
            return None
        if isinstance(frame, bytes):
            opcode = frame[0]
            if opcode == MESSAGE_DATA:
                subscription, log_time = struct.unpack_from("<IQ", frame, 1)
                return MessageData(self._subscriptions.get(subscription, -1), log_time, frame[13:], time.time_ns())
            if opcode == TIME:
                return ServerTime(struct.unpack_from("<Q", frame, 1)[0])
            return {"op": f"binary opcode {opcode}"}
        document = json.loads(frame)
        if document.get("op") == "serverInfo":
            self.server_info = document
        elif document.get("op") == "advertise":
            self.channels.update({c["id"]: c for c in document["channels"]})
        elif document.get("op") == "unadvertise":
            for channel_id in document.get("channelIds", []):
                self.channels.pop(channel_id, None)
        elif document.get("op") == "status":
            self.statuses.append(document)
        return document

    def wait_for_channels(self, condition, timeout_s: float) -> bool:
        """Read frames until ``condition(self.channels)`` holds or the time is up."""
        deadline = time.monotonic() + timeout_s
        while not condition(self.channels):
            if time.monotonic() >= deadline:
                return False
            self.receive(min(0.2, max(0.0, deadline - time.monotonic())))
        return True

    def subscribe(self, channel_ids) -> None:
        subscriptions = []
        for channel_id in channel_ids:
            self._subscriptions[self._next_subscription] = channel_id
            subscriptions.append({"id": self._next_subscription, "channelId": channel_id})
            self._next_subscription += 1
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def send_raw(self, frame: bytes | str) -> None:
        self.ws.send(frame)

    def close(self) -> None:
        self._connection.__exit__(None, None, None)

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
