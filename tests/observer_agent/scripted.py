"""A scripted gesturer and a scripted observer node around the pure observer policy.

The observer's link messages and the gesturer's answers travel over a MemoryBus through the
real codec (so every message the policy builds is a valid wire message after ``stamped``).
Local results (drive, perception, detection, pick) come from per-test scripts. Everything is
ordered by simulation time in one event queue: deterministic, no threads, no sleeps.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np

from agents.observer import policy_io as io
from agents.observer.anchor_model import ModelPayload
from agents.observer.policy import step
from agents.observer.policy_state import DialogueLimits, ObserverState, initial_state
from protocol.keys import Keys
from protocol.memory_bus import MemoryBus, MemoryNetwork
from protocol.messages import (
    GestureStart,
    Header,
    PleasePoint,
    PointingDone,
    ReadyToPoint,
    Replan,
    ShowReply,
    ShowRequest,
    TaskRequest,
)
from protocol.messages.geometry import Point2D

NS = 1_000_000_000
OA, GA, OPERATOR = "observer", "gesturer", "operator"
CAR_XY = (1.5, -0.5)


def car_model() -> ModelPayload:
    histogram = np.zeros((8, 8))
    histogram[5, 2] = 1.0
    return ModelPayload({"histogram": histogram}, {"bins": 8})


@dataclass
class GesturerScript:
    """How the scripted gesturer behaves. Delays in simulation seconds."""

    refuse: str | None = None  # a RefusalReason, or None to accept
    silent: bool = False  # never answer anything (ShowReply timeout)
    ready_delay_s: float = 40.0
    gesture_delay_s: float = 2.0
    hold_s: float = 3.0
    ignore_please_point: set[tuple[int, int]] = field(default_factory=set)  # no GestureStart
    no_pointing_done: set[tuple[int, int]] = field(default_factory=set)  # GestureStart only
    duplicate_everything: bool = False  # every message sent twice with the same seq
    lost_after: str | None = None  # message kind after which its token disappears


class ScriptedGesturer:
    """Answers the observer per its script (docs/protocol.md Section 5, gesturer side)."""

    def __init__(self, script: GesturerScript) -> None:
        self.script = script
        self.seq = 0
        self.received: list = []
        self.conversation_id = ""
        self.symbol = "car"
        self._stamped: dict[int, object] = {}

    def message(self, cls, **fields):
        """A message whose seq and stamp are set when it is published (``stamp``)."""
        return cls(header=Header(sender=GA, conversation_id=self.conversation_id, seq=0, stamp_ns=0), **fields)

    def stamp(self, message, now_ns: int, duplicate: bool):
        """Number ``message`` at publication; a duplicate repeats its original's seq."""
        if duplicate:
            return self._stamped[id(message)]
        header = message.header.model_copy(update={"seq": self.seq, "stamp_ns": now_ns})
        self.seq += 1
        stamped = message.model_copy(update={"header": header})
        self._stamped[id(message)] = stamped
        return stamped

    def on_message(self, message) -> list[tuple[float, object, bool]]:
        """(delay_s, message or "lost", is_duplicate) to publish in answer."""
        self.received.append(message)
        script = self.script
        if script.silent:
            return []
        out: list[tuple[float, object, bool]] = []
        if isinstance(message, ShowRequest):
            self.conversation_id, self.symbol = message.header.conversation_id, message.symbol
            if script.refuse:
                out.append((1.0, self.message(ShowReply, symbol=message.symbol, accepted=False, reason=script.refuse)))
            else:
                out.append((1.0, self.message(ShowReply, symbol=message.symbol, accepted=True)))
                out.append(
                    (script.ready_delay_s, self.message(ReadyToPoint, symbol=message.symbol, arm="right", round=1))
                )
        elif isinstance(message, PleasePoint):
            key = (message.round, message.attempt)
            if key not in script.ignore_please_point:
                out.append(
                    (
                        script.gesture_delay_s,
                        self.message(
                            GestureStart,
                            symbol=self.symbol,
                            arm="right",
                            round=message.round,
                            attempt=message.attempt,
                            hold_s=script.hold_s,
                        ),
                    )
                )
                if key not in script.no_pointing_done:
                    out.append(
                        (
                            script.gesture_delay_s + 1.0,
                            self.message(
                                PointingDone, symbol=self.symbol, round=message.round, attempt=message.attempt
                            ),
                        )
                    )
        elif isinstance(message, Replan):
            out.append(
                (script.ready_delay_s, self.message(ReadyToPoint, symbol=self.symbol, arm="left", round=message.round))
            )
        if script.lost_after == message.kind:
            return [(0.5, "lost", False)]
        out = [(delay, answer, False) for delay, answer in out]
        if script.duplicate_everything:
            out = [entry for item in out for entry in (item, (item[0] + 0.1, item[1], True))]
        return out


@dataclass
class NodeScript:
    """The observer's local results. ``perception``: per gesture observed, True for success
    or a failure reason; exhausted means success. ``detection``/``pick`` likewise."""

    perception: list = field(default_factory=list)
    detection: list = field(default_factory=list)
    pick: list = field(default_factory=list)
    drive_s: float = 20.0
    drive_ok: list = field(default_factory=list)
    detect_s: float = 1.0
    pick_s: float = 15.0
    put_down: list = field(default_factory=list)  # True, or the world's reason for refusing
    put_down_s: float = 10.0


class Run:
    """The policy, a scripted gesturer and a scripted node on one simulated timeline."""

    def __init__(
        self,
        gesturer: GesturerScript | None = None,
        node: NodeScript | None = None,
        anchored: frozenset[str] = frozenset(),
        limits: DialogueLimits | None = None,
        gesturers: dict | None = None,
    ) -> None:
        self.state: ObserverState = initial_state(OA, limits, anchored, {GA: None} if gesturers is None else gesturers)
        self.gesturer = ScriptedGesturer(gesturer or GesturerScript())
        self.node = node or NodeScript()
        self.now_ns = 0
        self._queue: list = []
        self._order = 0
        self.oa_seq = 0
        self.operator_seq = 0
        self.intents: list = []
        self.results: list = []
        self.stored: list[io.StoreModel] = []
        network = MemoryNetwork()
        keys = Keys()
        self.keys = keys
        self.oa_bus, self.ga_bus = MemoryBus(network, keys), MemoryBus(network, keys)
        self.oa_inbox = self.oa_bus.subscribe(keys.link(OA))
        self.ga_inbox = self.ga_bus.subscribe(keys.link(GA))
        self.ga_lost = False

    # -- scheduling
    def at(self, delay_s: float, event) -> None:
        heapq.heappush(self._queue, (self.now_ns + int(delay_s * NS), self._order, event))
        self._order += 1

    def task(
        self,
        symbol: str | None = "car",
        task_id: str = "t1",
        delay_s: float = 0.0,
        action: str = "pick_up",
        at: tuple[float, float] | None = None,
    ) -> None:
        request = TaskRequest(
            header=Header(sender=OPERATOR, seq=self.operator_seq, stamp_ns=self.now_ns),
            task_id=task_id,
            action=action,
            symbol=symbol,
            at=None if at is None else Point2D(x_m=at[0], y_m=at[1]),
        )
        self.operator_seq += 1
        self.at(delay_s, io.TaskRequested(request))

    def feed(self, event) -> list:
        """Step the policy with ``event`` now and carry out its intents."""
        self.state, intents = step(self.state, event, self.now_ns)
        self.intents.extend(intents)
        for intent in intents:
            self._execute(intent)
        return intents

    def run(self, until_results: int = 1, max_events: int = 10_000) -> None:
        for _ in range(max_events):
            if len(self.results) >= until_results:
                return
            deadline = self.state.deadline_ns
            if self._queue and (deadline is None or self._queue[0][0] <= deadline):
                time_ns, _, event = heapq.heappop(self._queue)
                self.now_ns = max(self.now_ns, time_ns)
                self._dispatch(event)
            elif deadline is not None:
                self.now_ns = max(self.now_ns, deadline)
                self.feed(io.TimerFired())
            else:
                return
        raise AssertionError("scripted run did not settle")

    def run_one(self) -> None:
        """Deliver the next scheduled event (ignoring deadlines): for stepping into a phase."""
        time_ns, _, event = heapq.heappop(self._queue)
        self.now_ns = max(self.now_ns, time_ns)
        self._dispatch(event)

    def _dispatch(self, event) -> None:
        if isinstance(event, tuple) and event[0] == "ga-publish":
            if not self.ga_lost:
                self.ga_bus.publish(self.keys.link(OA), self.gesturer.stamp(event[1], self.now_ns, event[2]))
                for received in self.oa_inbox.drain():
                    self.feed(io.LinkReceived(received.decode("link")))
        elif event == "ga-lost":
            self.ga_lost = True
            self.feed(io.PeerLost(GA))
        else:
            self.feed(event)

    # -- intents
    def _execute(self, intent) -> None:
        node = self.node
        if isinstance(intent, io.SendLink):
            assert intent.message.header.seq == 0
            message = intent.stamped(self.oa_seq)
            self.oa_seq += 1
            assert not self.ga_lost, f"sent {message.kind} to a lost gesturer"
            self.oa_bus.publish(self.keys.link(intent.to_agent_id), message)
            for received in self.ga_inbox.drain():
                for delay_s, answer, duplicate in self.gesturer.on_message(received.decode("link")):
                    self.at(delay_s, "ga-lost" if answer == "lost" else ("ga-publish", answer, duplicate))
        elif isinstance(intent, io.SendTaskResult):
            self.results.append(intent.stamped(self.oa_seq).model_copy())
            self.oa_seq += 1
        elif isinstance(intent, io.PlanObservation):
            ok = node.drive_ok.pop(0) if node.drive_ok else True
            spot = io.UnseenSpot((0.5 * intent.round, 0.0), (-1.0, 0.0)) if ok else None  # one spot a round
            self.at(node.drive_s, io.ObservationPoseReached(intent.request_id, ok, "" if ok else "blocked", spot))
        elif isinstance(intent, io.ObserveGesture):
            outcome = node.perception.pop(0) if node.perception else True
            if outcome is True:
                event = io.GestureObserved(intent.request_id, True, model=car_model(), object_xy_m=CAR_XY)
            else:
                event = io.GestureObserved(intent.request_id, False, failure_reason=outcome)
            self.at(intent.hold_s / 2, event)
        elif isinstance(intent, io.DetectByModel):
            found = node.detection.pop(0) if node.detection else True
            self.at(
                node.detect_s,
                io.DetectionDone(intent.request_id, found, CAR_XY if found else None, 0 if found else None),
            )
        elif isinstance(intent, io.PickUp):
            ok = node.pick.pop(0) if node.pick else True
            self.at(
                node.pick_s,
                io.PickDone(intent.request_id, ok, "body-7" if ok else None, "" if ok else "nothing in reach"),
            )
        elif isinstance(intent, io.PutDown):
            outcome = node.put_down.pop(0) if node.put_down else True
            where = intent.at_xy_m or (0.5, 0.5)
            event = (
                io.PutDownDone(intent.request_id, True, where)
                if outcome is True
                else io.PutDownDone(intent.request_id, False, reason=outcome)
            )
            self.at(node.put_down_s, event)
        elif isinstance(intent, io.StoreModel):
            self.stored.append(intent)

    # -- views
    def sent(self, kind: str | None = None) -> list:
        """Link messages the observer sent (after stamping), in order."""
        return [m for m in self.gesturer.received if kind is None or m.kind == kind]

    def of_type(self, cls) -> list:
        return [intent for intent in self.intents if isinstance(intent, cls)]
