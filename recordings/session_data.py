"""A recorded session decoded once into what the analysis tools need: truth, dialogue, tasks.

Shared by `anchoring analyze` and `anchoring evaluate`. Works on whatever a (possibly
truncated) Recording holds: a message that does not decode is counted and skipped.
All times are kept in nanoseconds as recorded: ``stamp_ns`` is the message's simulation-time
stamp (the MCAP publish time), ``log_ns`` the recorder's wall-clock receive time.
"""

from __future__ import annotations

import bisect
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeGuard, TypeVar

import yaml

from protocol.codec import DecodeError, decode
from protocol.keys import Keys
from protocol.messages import (
    LINK_MODELS,
    Message,
    PerceptionInput,
    PlanSummary,
    TaskRequest,
    TaskResult,
    TruthEvent,
    TruthState,
    WireModel,
)
from recordings.reader import RecordedMessage, Recording
from recordings.session_writer import message_stamp_ns

DECODED_SCHEMAS = frozenset(
    {m.SCHEMA_NAME for m in LINK_MODELS}
    | {
        TaskRequest.SCHEMA_NAME,
        TaskResult.SCHEMA_NAME,
        TruthEvent.SCHEMA_NAME,
        TruthState.SCHEMA_NAME,
        PlanSummary.SCHEMA_NAME,
        PerceptionInput.SCHEMA_NAME,
        "foxglove.SceneUpdate",
        "foxglove.Grid",
    }
)
"""Schemas decoded up front; everything else is only counted (the clock, poses, lockstep...)."""


M = TypeVar("M", bound=WireModel, covariant=True)
"""The model a Decoded holds."""

Model = TypeVar("Model", bound=WireModel)


@dataclass(frozen=True)
class Decoded(Generic[M]):
    """One recorded message, decoded: its key, simulation stamp and recorder receive time."""

    key: str
    stamp_ns: int
    log_ns: int
    message: M


def holds(item: Decoded[WireModel], model: type[Model]) -> TypeGuard[Decoded[Model]]:
    """Whether ``item`` carries a ``model`` (narrows the item, which ``isinstance`` on
    ``item.message`` cannot)."""
    return isinstance(item.message, model)


def only(items: Iterable[Decoded[WireModel]], model: type[Model]) -> list[Decoded[Model]]:
    """The items that carry a ``model``, in order."""
    return [item for item in items if holds(item, model)]


@dataclass
class SessionData:
    recording: Recording
    keys: Keys
    truth: list[Decoded[TruthState]] = field(default_factory=list)
    truth_events: list[Decoded[TruthEvent]] = field(default_factory=list)
    link: list[Decoded[Message]] = field(default_factory=list)
    task_requests: list[Decoded[TaskRequest]] = field(default_factory=list)
    task_results: list[Decoded[TaskResult]] = field(default_factory=list)
    plans: list[Decoded[PlanSummary]] = field(default_factory=list)
    viz: list[Decoded[WireModel]] = field(default_factory=list)  # foxglove.SceneUpdate and foxglove.Grid
    perception_inputs: list[Decoded[PerceptionInput]] = field(default_factory=list)
    clock: list[tuple[int, int]] = field(default_factory=list)  # (sim ns, log ns) of each tick's first Clock
    decode_failures: Counter[str] = field(default_factory=Counter[str])
    scenario: dict[str, Any] | None = None

    # -- lookups ----------------------------------------------------------------------------------
    def truth_at(self, stamp_ns: int) -> TruthState | None:
        """The newest TruthState stamped at or before ``stamp_ns`` (the first one if none is)."""
        if not self.truth:
            return None
        stamps = [d.stamp_ns for d in self.truth]
        index = bisect.bisect_right(stamps, stamp_ns) - 1
        return self.truth[max(index, 0)].message

    def tick_log_ns(self, stamp_ns: int) -> int | None:
        """Wall time at which the recorder received the Clock of the tick at ``stamp_ns``
        (the first tick at or after it), or None past the last tick."""
        index = bisect.bisect_left(self.clock, (stamp_ns, -1))
        return self.clock[index][1] if index < len(self.clock) else None

    @property
    def sim_span_ns(self) -> tuple[int, int]:
        return (self.clock[0][0], self.clock[-1][0]) if self.clock else (0, 0)

    @property
    def wall_span_ns(self) -> tuple[int, int]:
        messages = self.recording.messages
        return (min(m.log_time_ns for m in messages), max(m.log_time_ns for m in messages)) if messages else (0, 0)

    def object_specs(self) -> dict[str, dict[str, Any]]:
        """symbol -> the scenario's object entry (colour, shape, size), when the scenario is attached."""
        return {
            o["symbol"]: o for o in (self.scenario or {}).get("objects", []) if isinstance(o, dict) and "symbol" in o
        }


def _scenario_from(recording: Recording) -> dict[str, Any] | None:
    for name, media_type, data in recording.attachments:
        if media_type == "application/yaml" or name.endswith((".yaml", ".yml")):
            try:
                document = yaml.safe_load(data.decode("utf-8"))
            except (yaml.YAMLError, UnicodeDecodeError):
                continue
            if isinstance(document, dict):
                return document
    return None


def _root_of(recording: Recording) -> str:
    """The deployment root: the part of the clock key before ``/world/clock``."""
    for message in recording.messages:
        if message.key.endswith("/world/clock"):
            return message.key[: -len("/world/clock")]
    return Keys().root


def load_session(recording: Recording, keys: Keys | None = None) -> SessionData:
    keys = keys or Keys(_root_of(recording))
    data = SessionData(recording=recording, keys=keys, scenario=_scenario_from(recording))
    seen_ticks: set[int] = set()
    for recorded in sorted(recording.messages, key=lambda m: (m.log_time_ns, m.sequence)):
        if recorded.key == keys.clock():
            if recorded.publish_time_ns not in seen_ticks:  # resends repeat a tick's Clock
                seen_ticks.add(recorded.publish_time_ns)
                data.clock.append((recorded.publish_time_ns, recorded.log_time_ns))
            continue
        if recorded.undecodable or recorded.schema_name not in DECODED_SCHEMAS:
            continue
        message = _decode(recorded, data)
        if message is None:
            continue
        stamp_ns = recorded.publish_time_ns
        if recorded.publish_time_ns == recorded.log_time_ns:  # recorded before stamps of composite messages
            stamp_ns = message_stamp_ns(message) or stamp_ns
        key, log_ns = recorded.key, recorded.log_time_ns
        if isinstance(message, TruthState):
            data.truth.append(Decoded(key, stamp_ns, log_ns, message))
        elif isinstance(message, TruthEvent):
            data.truth_events.append(Decoded(key, stamp_ns, log_ns, message))
        elif isinstance(message, TaskRequest):
            data.task_requests.append(Decoded(key, stamp_ns, log_ns, message))
        elif isinstance(message, TaskResult):
            data.task_results.append(Decoded(key, stamp_ns, log_ns, message))
        elif isinstance(message, PlanSummary):
            data.plans.append(Decoded(key, stamp_ns, log_ns, message))
        elif isinstance(message, PerceptionInput):
            data.perception_inputs.append(Decoded(key, stamp_ns, log_ns, message))
        elif isinstance(message, Message) and keys.family_of(recorded.key) == "link":
            data.link.append(Decoded(key, stamp_ns, log_ns, message))
        elif keys.family_of(recorded.key) == "viz":
            data.viz.append(Decoded(key, stamp_ns, log_ns, message))
    data.clock.sort()
    for items in (
        data.truth,
        data.truth_events,
        data.link,
        data.task_requests,
        data.task_results,
        data.plans,
        data.viz,
        data.perception_inputs,
    ):
        items.sort(key=lambda d: (d.stamp_ns, d.log_ns))
    return data


def _decode(recorded: RecordedMessage, data: SessionData) -> WireModel | None:
    try:
        return decode(recorded.data, recorded.encoding)
    except DecodeError:
        data.decode_failures[recorded.key] += 1
        return None
