"""A scripted world and observer around the pure gesturer policy, in simulation time.

The fake world answers the policy's intents after fixed simulation delays (capture 0.5 s,
turn 1 s, drive 5 s, arm moves their commanded duration); the test plays the observer by
feeding link messages. Nothing here reads a wall clock.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable

import numpy as np

from agents.gesturer.perception.floor_obstacles import FloorView
from agents.gesturer.policy import NS_PER_S, GesturerPolicy
from agents.gesturer.policy_types import (
    ArmFinished,
    CaptureAndLocate,
    Drive,
    Event,
    Intent,
    LinkReceived,
    Located,
    MotionFinished,
    MoveArm,
    PlanComputed,
    PlannedPose,
    PlanPointingPose,
    PolicyConfig,
    SendLink,
    Sighting,
    Tick,
    TurnInPlace,
)
from protocol.messages import Header, Message
from protocol.messages.geometry import PlanarPose

GA = "gesturer"
OA = "observer"
OBJECTS_XYZ_M = np.array([[2.0, 0.6, 0.05], [2.0, -0.6, 0.05], [3.0, 0.0, 0.05]])
GOAL = PlanarPose(x_m=1.0, y_m=0.1, yaw_rad=0.3)


def config(**changes) -> PolicyConfig:
    from tests.described import gesturer_body

    return PolicyConfig(agent_id=GA, known_symbols=frozenset({"car", "cup"}), **{"body": gesturer_body(), **changes})


class Harness:
    """Runs the policy against a scripted world; ``sent`` collects (receiver, message)."""

    def __init__(
        self,
        policy_config: PolicyConfig | None = None,
        locate: Callable[[CaptureAndLocate, int], Sighting | None] | None = None,
    ) -> None:
        self.policy = GesturerPolicy(policy_config or config())
        self.state = self.policy.initial_state()
        self.now_ns = 0
        self.base = PlanarPose(x_m=0.0, y_m=0.0, yaw_rad=0.0)
        self.robots_xy_m: tuple[tuple[float, float], ...] = ()  # the other robots every look reports
        self.floor_of: Callable[[CaptureAndLocate], FloorView | None] = lambda intent: None  # each look's floor
        self.sent: list[tuple[str, Message]] = []
        self.intents: list[tuple[int, Intent]] = []
        self.locates: list[CaptureAndLocate] = []
        self.locate = locate or (lambda intent, n: Sighting(OBJECTS_XYZ_M, 0))
        self.plan_calls: list[PlanPointingPose] = []
        self.plan_answer: Callable[[PlanPointingPose], PlanComputed] = lambda intent: PlanComputed(
            intent.request_id, PlannedPose(((GOAL.x_m, GOAL.y_m),), GOAL, 0.8, 12.0)
        )
        self.auto_arm = True
        self._queue: list[tuple[int, int, Event]] = []
        self._order = itertools.count()
        self._seq = {OA: itertools.count()}

    # -- feeding --------------------------------------------------------------------------------
    def feed(self, event: Event) -> tuple[Intent, ...]:
        self.state, intents = self.policy.step(self.state, event, self.now_ns)
        for intent in intents:
            self.intents.append((self.now_ns, intent))
            self._execute(intent)
        return intents

    def _later(self, delay_s: float, event: Event) -> None:
        heapq.heappush(self._queue, (self.now_ns + round(delay_s * NS_PER_S), next(self._order), event))

    def _execute(self, intent: Intent) -> None:
        if isinstance(intent, SendLink):
            message = intent.stamped(0)
            assert message.header.sender == GA and message.header.stamp_ns == self.now_ns
            self.sent.append((intent.receiver_id, message))
        elif isinstance(intent, CaptureAndLocate):
            self.locates.append(intent)
            sighting = self.locate(intent, len(self.locates))
            floor = self.floor_of(intent)
            self._later(0.5, Located(intent.request_id, self.base, sighting, robots_xy_m=self.robots_xy_m, floor=floor))
        elif isinstance(intent, TurnInPlace):
            self.base = PlanarPose(x_m=self.base.x_m, y_m=self.base.y_m, yaw_rad=intent.final_yaw_rad)
            self._later(1.0, MotionFinished(intent.command_id, "arrived"))
        elif isinstance(intent, PlanPointingPose):
            self.plan_calls.append(intent)
            self._later(0.0, self.plan_answer(intent))
        elif isinstance(intent, Drive):
            x_m, y_m = intent.waypoints_xy_m[-1] if intent.waypoints_xy_m else (self.base.x_m, self.base.y_m)
            self.base = PlanarPose(x_m=x_m, y_m=y_m, yaw_rad=intent.final_yaw_rad)
            self._later(5.0, MotionFinished(intent.command_id, "arrived"))
        elif isinstance(intent, MoveArm) and self.auto_arm:
            self._later(intent.duration_s, ArmFinished(intent.command_id, "done"))

    # -- time -----------------------------------------------------------------------------------
    def advance(self, seconds: float) -> None:
        """Run scripted answers and policy wake-ups up to now + ``seconds``, then Tick there."""
        end_ns = self.now_ns + round(seconds * NS_PER_S)
        while True:
            wake = self.policy.next_wake_ns(self.state)
            head = self._queue[0][0] if self._queue else None
            candidates = [t for t in (wake, head) if t is not None and t <= end_ns]
            if not candidates:
                break
            t = min(candidates)
            self.now_ns = max(self.now_ns, t)
            if head is not None and head == t:
                _, _, event = heapq.heappop(self._queue)
                self.feed(event)
            else:
                self.feed(Tick())
        self.now_ns = end_ns
        self.feed(Tick())

    # -- the scripted observer ------------------------------------------------------------------
    def observer_message(
        self, cls: type[Message], sender: str = OA, conversation_id: str = "c1", seq: int | None = None, **fields
    ) -> Message:
        counter = self._seq.setdefault(sender, itertools.count())
        header = Header(
            sender=sender,
            conversation_id=conversation_id,
            seq=next(counter) if seq is None else seq,
            stamp_ns=self.now_ns,
        )
        return cls(header=header, **fields)

    def say(self, cls: type[Message], **kwargs) -> tuple[Intent, ...]:
        return self.feed(LinkReceived(self.observer_message(cls, **kwargs)))

    def kinds(self, receiver: str | None = None) -> list[str]:
        return [m.kind for r, m in self.sent if receiver is None or r == receiver]

    def last(self, kind: str) -> Message:
        return [m for _, m in self.sent if m.kind == kind][-1]

    def of_type(self, cls: type) -> list:
        return [i for _, i in self.intents if isinstance(i, cls)]
