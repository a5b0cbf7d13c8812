"""What every activity of the observer is made of: its inputs, its requests, one step.

An activity carries out one intent of the policy (PlanObservation, ObserveGesture,
DetectByModel, PickUp) as a pure state machine, ticked like a py_trees behaviour: the node
calls ``activity.step(event, situation)`` with what just happened, and the activity answers
with a ``Step``: its next state (None once it is over), the requests the node must carry out
now, in order, the obstacle memory as the step left it, and, when it is over, the answer to
the policy (the event echoing the intent's ``request_id``). The node does every bit of I/O
(camera frames, FollowPath, pick requests, publishing); an activity never blocks, reads a
clock or draws from a generator it was not given.

Requests that the world answers at once (``Capture``, ``Pick``) end a step: the node feeds
their answer (``Captured``/``CaptureFailed``, ``PickAnswered``) back as the next event within
the same pass, so simulation time stands still meanwhile (P-4.8). A ``Move`` (FollowPath)
is answered by its terminal MotionState, ``MotionEnded``, at a later tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from agents.observer import policy_io as io
from agents.observer.approach import DriveParams
from agents.observer.obstacles import ObstacleMemory
from agents.observer.perception.frames import RgbdFrame
from agents.observer.perception.object_model import ObjectModel
from agents.observer.perception.params import PerceptionParams
from agents.observer.perception.pipeline import perceive
from agents.observer.perception.segmentation import Cluster
from agents.observer.telemetry import CloudSeen, Record
from agents.planning.detection_gp import DetectionModel
from agents.planning.fov import FovTable
from agents.runtime.logs import LogLevel
from protocol.messages import CameraFrame, PickResult, PlaceResult, PointingDone
from protocol.messages.geometry import PlanarPose, Point2D


class SeenClusters(Protocol):
    """What a view's perception hands the obstacle memory (a Segmentation, a GestureObservation,
    an ObjectSearch): its object candidates and what is too large to be an object."""

    @property
    def objects(self) -> tuple[Cluster, ...]: ...

    @property
    def large(self) -> tuple[Cluster, ...]: ...


@dataclass(frozen=True)
class ActivityParams:
    """How the activities go about their work (not what the policy decides).

    ``max_looks``: turn-and-look steps before one drive; ``max_recoveries``: blocked drives it
    backs away from and plans again before giving up; ``back_away_m`` (at least
    ``min_back_away_m``, less at the workspace edge): how far it backs up from what it touched;
    ``scan_views`` and ``scan_step_rad``: the views of a detection by the stored models, turning
    in place between them; ``look_heading_tolerance_rad``: a first leg this close to the current
    heading needs no turn to look along it; ``ray_look_min_turn_rad``: a smaller turn towards
    where the pointing ray meets the floor would show the same view; ``max_pick_surveys``: looks
    at the gripper's cone from farther away before a pick, while part of it is unseen;
    ``ray_doubt_rad``: a candidate selected farther than this off the ray, while where the ray
    meets the floor is out of view, is checked by a look along the ray (the pointing error's
    median is 3-4 deg; occluders seeds 4 and 5 selected an object 6.6 and 10.4 deg off the
    ray, the target lying farther along it, outside the view); ``decisive_probability``: after
    an ambiguous attempt of the round, a gesture from the same pointing pose picks only with at
    least this probability, or the attempt is ambiguous too. That pose's own error is shared
    by its gestures, so a pick that just clears the selection's minimum there is little better
    than a coin's toss: mixed seed 94 and clutter seed 92 took the wrong object so, with P 0.62
    and 0.66 after attempts ambiguous at P 0.52-0.54. A round whose attempts stay ambiguous
    ends, and the next one points from elsewhere."""

    max_looks: int = 3
    max_recoveries: int = 2
    back_away_m: float = 0.25
    min_back_away_m: float = 0.05
    scan_views: int = 7
    scan_step_rad: float = math.radians(50.0)
    max_pick_surveys: int = 2
    look_heading_tolerance_rad: float = math.radians(10.0)
    ray_look_min_turn_rad: float = math.radians(10.0)
    ray_doubt_rad: float = math.radians(5.0)
    decisive_probability: float = 0.8


@dataclass(frozen=True)
class Resources:
    """What the activities plan and perceive with, loaded once at start-up (load_resources)."""

    perception: PerceptionParams
    detection_model: DetectionModel
    fov_table: FovTable
    drive: DriveParams = field(default_factory=DriveParams)
    params: ActivityParams = field(default_factory=ActivityParams)


@dataclass(frozen=True)
class Situation:
    """What an activity may know at one step, given by the node.

    ``poses``: the latest positioning poses of the tracked robots (``tracked_ids``, this one
    first); ``rng(purpose)``: the generator perception draws from for that purpose (floor
    RANSAC); ``models_of(symbol)``: the stored colour models of a symbol; ``wall_s``: a wall
    clock, only to report what planning cost (PlanSummary), never to decide anything."""

    now_ns: int
    agent_id: str
    tracked_ids: tuple[str, ...]
    poses: Mapping[str, PlanarPose]
    obstacles: ObstacleMemory
    resources: Resources
    linear_speed_m_s: float
    angular_speed_rad_s: float
    rng: Callable[[str], np.random.Generator]
    models_of: Callable[[str], list[ObjectModel]]
    wall_s: Callable[[], float]

    @property
    def me(self) -> PlanarPose | None:
        return self.poses.get(self.agent_id)

    def pose_of(self, agent_id: str) -> PlanarPose | None:
        return self.poses.get(agent_id)

    @property
    def gesturer(self) -> PlanarPose | None:
        """The first tracked peer with a pose (the observer watches one gesturer at a time)."""
        for agent in self.tracked_ids:
            if agent != self.agent_id and agent in self.poses:
                return self.poses[agent]
        return None


# -- events an activity is stepped with ----------------------------------------------------------
@dataclass(frozen=True)
class Begin:
    """The activity was just made from its intent."""


@dataclass(frozen=True)
class Captured:
    """The frame a ``Capture`` asked for: decoded, and as it came on the wire."""

    frame: RgbdFrame
    wire: CameraFrame


@dataclass(frozen=True)
class CaptureFailed:
    reason: str


@dataclass(frozen=True)
class MotionEnded:
    """The terminal MotionState of the activity's last ``Move``."""

    status: str
    reason: str = ""
    contact: Point2D | None = None


@dataclass(frozen=True)
class Pointed:
    """A PointingDone arrived on the link (the activity checks whose and of which attempt)."""

    message: PointingDone


@dataclass(frozen=True)
class PickAnswered:
    result: PickResult


@dataclass(frozen=True)
class PlaceAnswered:
    result: PlaceResult


Event = Begin | Captured | CaptureFailed | MotionEnded | Pointed | PickAnswered | PlaceAnswered


# -- what an activity asks the node to do ---------------------------------------------------------
@dataclass(frozen=True)
class Capture:
    """One RGB-D frame of the own camera now; answered with Captured or CaptureFailed."""


@dataclass(frozen=True)
class Move:
    """A FollowPath (pre-empting any running one) at the observer's speeds; answered with
    MotionEnded when it is over. ``in_base_frame``: the waypoints (x forward, y left, m) and
    the final yaw are relative to where the base stands when the world takes it (protocol 1.3):
    a short straight move away from what the base touches, exactly straight, where a waypoint
    in the world frame, placed from a noisy positioning pose, begins with a turn of that noise
    that can sweep a corner into it."""

    waypoints_xy_m: tuple[tuple[float, float], ...]
    final_yaw_rad: float | None
    reverse: bool = False
    in_base_frame: bool = False


@dataclass(frozen=True)
class Stop:
    """Pre-empt the running FollowPath with an empty one; nothing is awaited."""


@dataclass(frozen=True)
class Pick:
    """Ask the world to pick the object in reach; answered with PickAnswered."""


@dataclass(frozen=True)
class Place:
    """Ask the world to put the carried object down at ``at_xy_m`` (world, metres; None: in
    front); answered with PlaceAnswered."""

    at_xy_m: tuple[float, float] | None


@dataclass(frozen=True)
class Say:
    """A line for the observer's log."""

    level: LogLevel
    text: str


@dataclass(frozen=True)
class Show:
    """Telemetry: what was seen or planned, for the viz keys (agents/observer/telemetry.py)."""

    record: Record


Request = Capture | Move | Stop | Pick | Place | Say | Show


@dataclass(frozen=True)
class Step:
    """One step's result: the next state (None: over, then ``answer`` is the policy's event),
    the requests to carry out in order, the obstacle memory after the step."""

    activity: Activity | None
    requests: tuple[Request, ...]
    obstacles: ObstacleMemory
    answer: io.Event | None = None


class Activity(Protocol):
    @property
    def request_id(self) -> int:
        """The policy's request this activity carries out (read-only: activities are frozen)."""
        ...

    @property
    def awaits_motion(self) -> bool:
        """True while a Move of this activity is under way (so interrupting it means Stop)."""
        ...

    def step(self, event: Event, situation: Situation) -> Step: ...


# -- a step being built ------------------------------------------------------------------------------
class Acts:
    """The requests and the memory of one step while it is being decided (sub-activities of a
    step share one). ``situation`` is what the step started from."""

    def __init__(self, situation: Situation) -> None:
        self.situation = situation
        self.requests: list[Request] = []
        self.obstacles = situation.obstacles

    @property
    def resources(self) -> Resources:
        return self.situation.resources

    @property
    def params(self) -> ActivityParams:
        return self.situation.resources.params

    def say(self, level: LogLevel, text: str) -> None:
        self.requests.append(Say(level, text))

    def show(self, record: Record) -> None:
        self.requests.append(Show(record))

    def move(
        self,
        waypoints_xy_m: Sequence[tuple[float, float]],
        final_yaw_rad: float | None,
        reverse: bool = False,
        in_base_frame: bool = False,
    ) -> None:
        points = tuple((float(x), float(y)) for x, y in waypoints_xy_m)
        yaw = None if final_yaw_rad is None else float(final_yaw_rad)
        self.requests.append(Move(points, yaw, reverse, in_base_frame))

    def straight(self, distance_m: float) -> None:
        """Drive straight ``distance_m`` along the base's own heading (negative: back up),
        in its base frame (``Move.in_base_frame``)."""
        self.move(((float(distance_m), 0.0),), None, reverse=distance_m < 0.0, in_base_frame=True)

    def capture(self) -> None:
        self.requests.append(Capture())

    def pick(self) -> None:
        self.requests.append(Pick())

    def place(self, at_xy_m: tuple[float, float] | None) -> None:
        self.requests.append(Place(at_xy_m))

    def remember(self, seen: SeenClusters, frame: RgbdFrame) -> None:
        params = self.resources.perception
        self.obstacles = self.obstacles.seen(
            seen.objects,
            seen.large,
            frame,
            self.resources.drive.min_object_radius_m,
            (params.min_range_m, params.max_range_m),
            self.resources.drive.obstacle_cell_m,
        )

    def touched(self, contact: Point2D | None) -> None:
        me = self.situation.me
        if me is None:
            return
        self.obstacles, line = self.obstacles.touched(me, contact, self.resources.drive)
        self.say(LogLevel.WARNING, line)

    def look(self, frame: RgbdFrame, ga: PlanarPose | None, purpose: str = "look") -> None:
        """Segment a frame taken to see the way: remember its objects, show its cloud."""
        segmentation = perceive(frame, ga, self.resources.perception, self.situation.rng(purpose))
        self.remember(segmentation, frame)
        cloud = segmentation.above_floor
        self.show(CloudSeen(cloud.points_m, cloud.rgb))

    def step(self, activity: Activity | None, answer: io.Event | None = None) -> Step:
        return Step(activity, tuple(self.requests), self.obstacles, answer)
