"""Kinematic execution of path and joint commands: pure functions of elapsed simulation time.

A path is executed as the robots in the paper move: turn in place to face the next waypoint
at the commanded angular speed, drive straight to it at the commanded linear speed, and at the
end optionally turn to a final heading. The pose at any elapsed time is a closed-form function
of the segments, so the arrival time is exactly what the speeds predict (rounded up to the
next tick by the caller). Joint trajectories interpolate linearly from the start positions to
the targets over the commanded duration, so their speed is constant and easy to bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from protocol.messages.geometry import PlanarPose


def wrap_angle(angle_rad: float) -> float:
    """The same angle in (-pi, pi]."""
    wrapped = math.remainder(angle_rad, math.tau)
    return math.pi if wrapped == -math.pi else wrapped


@dataclass(frozen=True)
class Pose:
    """A floor pose in the world frame: metres and radians (yaw counter-clockwise from +x).

    The simulator's internal kinematic state, deliberately a plain dataclass and not the wire's
    ``protocol.messages.geometry.PlanarPose``: ``Segment.pose_at`` builds one per body per tick
    and needs no validation. It never crosses the bus; ``to_wire`` converts at the boundary.
    """

    x_m: float
    y_m: float
    yaw_rad: float

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.x_m, self.y_m, self.yaw_rad)

    def to_wire(self) -> PlanarPose:
        """The same pose as the protocol's PlanarPose (the one planar pose at the boundary)."""
        return PlanarPose(x_m=self.x_m, y_m=self.y_m, yaw_rad=self.yaw_rad)


@dataclass(frozen=True)
class Segment:
    """One primitive of a path: a turn in place or a straight drive, with its duration."""

    kind: Literal["turn", "drive"]
    start: Pose
    end: Pose
    duration_s: float
    length_m: float  # driven distance (0 for a turn)

    def pose_at(self, t_s: float) -> Pose:
        """Pose after ``t_s`` seconds into this segment (clamped to its duration)."""
        if self.duration_s <= 0.0:
            return self.end
        f = min(max(t_s / self.duration_s, 0.0), 1.0)
        if self.kind == "turn":
            delta = wrap_angle(self.end.yaw_rad - self.start.yaw_rad)
            return Pose(self.start.x_m, self.start.y_m, wrap_angle(self.start.yaw_rad + f * delta))
        return Pose(
            self.start.x_m + f * (self.end.x_m - self.start.x_m),
            self.start.y_m + f * (self.end.y_m - self.start.y_m),
            self.start.yaw_rad,
        )


# Waypoints closer than this to the current position are skipped (no turn towards them).
MIN_DRIVE_M = 1e-6


def plan_segments(
    start: Pose,
    waypoints_xy_m: list[tuple[float, float]],
    final_yaw_rad: float | None,
    linear_speed_m_s: float,
    angular_speed_rad_s: float,
    reverse: bool = False,
) -> list[Segment]:
    """Turn-in-place and straight segments through the waypoints, then the final heading.
    ``reverse``: the robot turns its rear towards each waypoint and backs to it."""
    if linear_speed_m_s <= 0.0 or angular_speed_rad_s <= 0.0:
        raise ValueError("speeds must be positive")
    segments: list[Segment] = []
    here = start
    for x_m, y_m in waypoints_xy_m:
        distance = math.hypot(x_m - here.x_m, y_m - here.y_m)
        if distance < MIN_DRIVE_M:
            continue
        heading = math.atan2(y_m - here.y_m, x_m - here.x_m)
        if reverse:
            heading = wrap_angle(heading + math.pi)
        turn = abs(wrap_angle(heading - here.yaw_rad))
        if turn > 0.0:
            facing = Pose(here.x_m, here.y_m, heading)
            segments.append(Segment("turn", here, facing, turn / angular_speed_rad_s, 0.0))
            here = facing
        arrived = Pose(x_m, y_m, here.yaw_rad)
        segments.append(Segment("drive", here, arrived, distance / linear_speed_m_s, distance))
        here = arrived
    if final_yaw_rad is not None:
        turn = abs(wrap_angle(final_yaw_rad - here.yaw_rad))
        if turn > 0.0:
            facing = Pose(here.x_m, here.y_m, wrap_angle(final_yaw_rad))
            segments.append(Segment("turn", here, facing, turn / angular_speed_rad_s, 0.0))
    return segments


@dataclass(frozen=True)
class PathPlan:
    """A path command turned into segments; pose and progress as functions of elapsed time."""

    segments: tuple[Segment, ...]
    start: Pose

    @property
    def duration_s(self) -> float:
        return sum(s.duration_s for s in self.segments)

    @property
    def length_m(self) -> float:
        return sum(s.length_m for s in self.segments)

    @property
    def goal(self) -> Pose:
        return self.segments[-1].end if self.segments else self.start

    def pose_at(self, t_s: float) -> Pose:
        for segment in self.segments:
            if t_s < segment.duration_s:
                return segment.pose_at(t_s)
            t_s -= segment.duration_s
        return self.goal

    def driven_m(self, t_s: float) -> float:
        """Distance covered after ``t_s`` seconds."""
        done = 0.0
        for segment in self.segments:
            if t_s < segment.duration_s:
                return done + segment.length_m * max(t_s, 0.0) / segment.duration_s
            done += segment.length_m
            t_s -= segment.duration_s
        return done


@dataclass(frozen=True)
class JointTrajectory:
    """Linear interpolation from ``start_rad`` to ``target_rad`` over ``duration_s``."""

    names: tuple[str, ...]
    start_rad: np.ndarray
    target_rad: np.ndarray
    duration_s: float

    def positions_at(self, t_s: float) -> np.ndarray:
        if self.duration_s <= 0.0:
            return self.target_rad.copy()
        f = min(max(t_s / self.duration_s, 0.0), 1.0)
        return self.start_rad + f * (self.target_rad - self.start_rad)

    def speeds_rad_s(self) -> np.ndarray:
        if self.duration_s <= 0.0:
            return np.where(self.target_rad == self.start_rad, 0.0, np.inf)
        return np.abs(self.target_rad - self.start_rad) / self.duration_s
