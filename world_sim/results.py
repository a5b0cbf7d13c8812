"""What the simulation core returns: camera frames, command states, pick results, events.

Plain frozen dataclasses (numpy arrays with documented shapes); ``world_sim.sim`` re-exports
them. PNG encoding for the wire lives in world_sim/camera.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from world_sim.camera import Intrinsics, encode_depth_png_mm, encode_rgb_png
from world_sim.motion import Pose

# Terminal motion states: arrived, blocked, preempted (by a new command), stopped (by stop()).
MotionStatus = Literal["idle", "moving", "arrived", "blocked", "preempted", "stopped"]
JointStatus = Literal["idle", "moving", "done", "preempted"]


@dataclass(frozen=True)
class CameraFrame:
    """One rendered camera image with everything needed to use it geometrically.

    ``rgb`` (H, W, 3) uint8; ``depth_m`` (H, W) float32 optical-frame depth in metres with
    0 = no reading (None for an RGB-only camera); ``cam2world`` 4x4 (OpenCV optical frame:
    x right, y down, z forward); ``segmentation`` (H, W) int32 pybullet body ids, -1 for
    background, only when asked for (ground truth: for offline tools, never for agents).
    """

    agent_id: str
    stamp_ns: int
    rgb: np.ndarray
    depth_m: np.ndarray | None
    intrinsics: Intrinsics
    cam2world: np.ndarray
    segmentation: np.ndarray | None = None

    def rgb_png(self) -> bytes:
        return encode_rgb_png(self.rgb)

    def depth_png_mm(self) -> bytes:
        if self.depth_m is None:
            raise ValueError(f"camera of {self.agent_id!r} has no depth")
        return encode_depth_png_mm(self.depth_m)


@dataclass(frozen=True)
class MotionState:
    """Progress of an agent's latest path command (``command_id`` None before any)."""

    agent_id: str
    command_id: int | str | None
    status: MotionStatus
    progress: float  # elapsed share of the planned duration, 0..1
    driven_m: float
    remaining_s: float
    goal: Pose | None
    blocked_by: Literal["object", "robot", "structure"] | None = None
    planned_m: float = 0.0  # length of the whole path
    contact_xy_m: tuple[float, float] | None = None  # blocked: where the base touched it (world frame)


@dataclass(frozen=True)
class JointState:
    """Arm joint positions (radians) and the latest joint command's progress."""

    agent_id: str
    command_id: int | str | None
    status: JointStatus
    positions_rad: dict[str, float]
    progress: float


@dataclass(frozen=True)
class PickResult:
    """Outcome of a pick. ``object_handle`` is opaque (no symbol): identities go to truth only."""

    agent_id: str
    success: bool
    object_handle: str | None
    reason: str  # "picked", "nothing_in_reach", "already_carrying"
    position_m: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class PlaceResult:
    """Outcome of a put-down (P-6.10): ``position_m`` (x, y) where the object's centre landed."""

    agent_id: str
    success: bool
    object_handle: str | None
    reason: Literal["placed", "not_carrying", "out_of_reach", "occupied", "outside_workspace"]
    position_m: tuple[float, float] | None = None
    detail: str = ""


@dataclass(frozen=True)
class WorldEvent:
    """A state change since the last ``drain_events()``: the node publishes these."""

    stamp_ns: int
    kind: Literal["motion", "joints"]
    state: MotionState | JointState
