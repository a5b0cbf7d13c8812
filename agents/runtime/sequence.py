"""Sequence numbers (P-2.2, P-5.11): the outbox that numbers what an agent sends, and the filter
that drops what it has taken in already. Pure: no bus, no clock.

Every message of a sender carries the next ``header.seq`` of one counter over every key, its
lockstep reports included; the pure policies build their messages with ``seq = 0`` and the
shell's outbox stamps the real one when it publishes (``Outbox.stamped``). A receiver takes a
message from a sender only when its seq is above the last one taken from that sender
(``SeqFilter``); a sender that comes back (a new process) counts from 0 again, so its entry is
forgotten when its presence goes (``SeqFilter.forget``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

from protocol.messages import Header
from protocol.messages.base import Message

M = TypeVar("M", bound=Message)


def with_seq(message: M, seq: int) -> M:
    """``message`` with ``header.seq`` set, everything else as it was."""
    return message.model_copy(update={"header": message.header.model_copy(update={"seq": seq})})


@dataclass
class Outbox:
    """One sender's counter: each header or stamped message takes the next seq."""

    sender: str
    next_seq: int = 0

    def take_seq(self) -> int:
        seq = self.next_seq
        self.next_seq += 1
        return seq

    def header(self, stamp_ns: int, conversation_id: str = "") -> Header:
        """The next header, stamped ``stamp_ns`` (simulation time)."""
        return Header(sender=self.sender, conversation_id=conversation_id, seq=self.take_seq(), stamp_ns=stamp_ns)

    def stamped(self, message: M) -> M:
        """A policy's message (built with seq 0) with the next seq."""
        return with_seq(message, self.take_seq())


@dataclass(frozen=True)
class SeqFilter:
    """Per sender, the last ``header.seq`` taken in (P-5.11). Frozen: a policy keeps it in its
    state and ``take``/``forget`` return new filters."""

    last: tuple[tuple[str, int], ...] = ()

    def last_of(self, sender: str) -> int | None:
        return dict(self.last).get(sender)

    def take(self, sender: str, seq: int) -> tuple[bool, SeqFilter]:
        """(True, the filter with ``seq`` taken) for a new message; (False, this filter) for a
        duplicate: a seq not above the last one taken from that sender."""
        last = self.last_of(sender)
        if last is not None and seq <= last:
            return False, self
        return True, SeqFilter(tuple(sorted((dict(self.last) | {sender: seq}).items())))

    def forget(self, sender: str) -> SeqFilter:
        """The sender is gone; if it comes back it is a new process counting from 0 (P-2.2)."""
        return SeqFilter(tuple((s, q) for s, q in self.last if s != sender))
