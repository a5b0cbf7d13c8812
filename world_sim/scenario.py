"""Scenario files: one YAML document fully defines a run (docs/scenarios.md).

The model is strict (unknown fields are errors) and checks the layout: objects inside the
workspace and apart from each other, robots clear of objects and of each other. Every error
names the field it is about, e.g. ``objects[2] (symbol 'mug'): overlaps objects[0] ('car')``.
Footprints are bounding circles in the floor plane; that is conservative and simple.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from protocol.identifiers import IDENTIFIER_PATTERN
from protocol.messages.geometry import PlanarPose
from world_sim.footprints import Footprint


class ScenarioError(ValueError):
    """A scenario file that cannot be read or is invalid; the message names file and field."""


def _check_mesh_file(name: str) -> None:
    """A mesh is named relative to pybullet_data (a data-only package; no pybullet import)."""
    import pybullet_data

    if Path(name).is_absolute() or ".." in Path(name).parts:
        raise ValueError("mesh: a path relative to pybullet_data, without '..'")
    if not name.endswith(".obj"):
        raise ValueError("mesh: only Wavefront .obj meshes are supported")
    if not (Path(pybullet_data.getDataPath()) / name).is_file():
        raise ValueError(f"mesh: no file {name!r} in pybullet_data")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Pose2D(_Strict):
    """A pose on the floor plane as a scenario file writes it: world frame, metres, yaw in radians
    counter-clockwise from +x.

    Deliberately not the wire's ``protocol.messages.geometry.PlanarPose``: this is the file
    format's type, where ``yaw_rad`` may be left out (0.0) and no wire range applies, so the
    files on disk keep loading as they are. It never crosses the bus; ``to_wire`` converts.
    """

    x_m: float
    y_m: float
    yaw_rad: float = 0.0

    @field_validator("x_m", "y_m", "yaw_rad")
    @classmethod
    def _finite(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError("must be finite")
        return value

    def to_wire(self) -> PlanarPose:
        """The same pose as the protocol's PlanarPose (the one planar pose at the boundary)."""
        return PlanarPose(x_m=self.x_m, y_m=self.y_m, yaw_rad=self.yaw_rad)


class Workspace(_Strict):
    """Axis-aligned floor rectangle the robots and objects live in, metres."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    @model_validator(mode="after")
    def _ordered(self) -> Workspace:
        if not (self.x_max_m > self.x_min_m and self.y_max_m > self.y_min_m):
            raise ValueError("workspace: x_max_m > x_min_m and y_max_m > y_min_m required")
        return self

    def contains_disc(self, x_m: float, y_m: float, radius_m: float) -> bool:
        return (
            self.x_min_m + radius_m <= x_m <= self.x_max_m - radius_m
            and self.y_min_m + radius_m <= y_m <= self.y_max_m - radius_m
        )


Rgba = tuple[
    Annotated[float, Field(ge=0.0, le=1.0)],
    Annotated[float, Field(ge=0.0, le=1.0)],
    Annotated[float, Field(ge=0.0, le=1.0)],
    Annotated[float, Field(ge=0.0, le=1.0)],
]
PositiveLength = Annotated[float, Field(gt=0.0, le=10.0)]


class ObjectSpec(_Strict):
    """One object on the floor. ``size_m`` is its bounding box (x, y, z) before yaw.

    ``shape`` is a primitive, or ``mesh`` with ``mesh`` naming a file under pybullet_data
    (e.g. ``duck.obj``) scaled to fit ``size_m``.
    """

    symbol: Annotated[str, Field(pattern=IDENTIFIER_PATTERN)]
    shape: Literal["box", "cylinder", "sphere", "mesh", "toy_car"]
    mesh: str | None = None
    mesh_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size_m: tuple[PositiveLength, PositiveLength, PositiveLength]
    color_rgba: Rgba
    pose: Pose2D
    mass_kg: Annotated[float, Field(gt=0.0)] = 0.2

    @model_validator(mode="after")
    def _mesh_named(self) -> ObjectSpec:
        if (self.shape == "mesh") != (self.mesh is not None):
            raise ValueError("mesh: give a mesh file exactly when shape is 'mesh'")
        if self.mesh is not None:
            _check_mesh_file(self.mesh)
        if not all(math.isfinite(angle) for angle in self.mesh_rpy_rad):
            raise ValueError("mesh_rpy_rad: must be finite")
        return self

    @property
    def footprint_radius_m(self) -> float:
        return 0.5 * math.hypot(self.size_m[0], self.size_m[1])

    @property
    def height_m(self) -> float:
        return self.size_m[2]


class StructureSpec(_Strict):
    """A fixed part of the room (a wall segment, a pillar): part of the prior map (P-6.8), built
    by the world as an immovable body that robots are blocked by. ``size_m`` is (length along
    the yaw direction, width, height); a cylinder has the diameter min(length, width)."""

    name: Annotated[str, Field(pattern=IDENTIFIER_PATTERN)]
    shape: Literal["box", "cylinder"] = "box"
    size_m: tuple[PositiveLength, PositiveLength, PositiveLength]
    pose: Pose2D
    color_rgba: Rgba = (0.82, 0.80, 0.76, 1.0)

    def footprint(self) -> Footprint:
        return Footprint(
            self.name, self.shape, self.pose.x_m, self.pose.y_m, self.pose.yaw_rad, self.size_m[0], self.size_m[1]
        )


class CameraSpec(_Strict):
    """A pinhole camera: resolution in pixels, horizontal field of view, depth range.

    ``pitch_deg`` tilts the camera down from the horizontal (positive = looking down).
    ``near_m``/``far_m`` bound the valid depth readings of an RGB-D camera (outside: 0, no
    reading); ``depth_noise`` switches the Kinect-like range noise (world_sim/camera.py).
    """

    width_px: Annotated[int, Field(ge=16, le=4096)] = 320
    height_px: Annotated[int, Field(ge=16, le=4096)] = 240
    hfov_deg: Annotated[float, Field(gt=1.0, lt=179.0)]
    pitch_deg: Annotated[float, Field(ge=-60.0, le=80.0)] = 0.0
    near_m: Annotated[float, Field(gt=0.0)] = 0.05
    far_m: Annotated[float, Field(gt=0.0)] = 8.0
    depth_noise: bool = True

    @model_validator(mode="after")
    def _range(self) -> CameraSpec:
        if not self.far_m > self.near_m:
            raise ValueError("far_m: must be greater than near_m")
        return self


DEPRECATED_SPEED_FIELDS: dict[str, str] = {
    "max_linear_mps": "max_linear_speed_m_s",
    "max_angular_rad_s": "max_angular_speed_rad_s",
}
"""Old robot speed-limit names a scenario file may still use, and the protocol's spelling
(RobotDescription) each now has. The old name loads with a DeprecationWarning."""


class _RobotSpec(_Strict):
    """What both robots' specs share: the speed limits under the protocol's names."""

    @model_validator(mode="before")
    @classmethod
    def _renamed_speeds(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        renamed: dict[str, Any] = dict(data)  # a copy: the caller's mapping is left as it was
        for old, new in DEPRECATED_SPEED_FIELDS.items():
            if old not in renamed:
                continue
            if new in renamed:
                raise ValueError(f"{old}: the old name of {new}; give only {new}")
            warnings.warn(f"scenario field {old!r} is deprecated: write {new!r}", DeprecationWarning, stacklevel=2)
            renamed[new] = renamed.pop(old)
        return renamed


class GesturerSpec(_RobotSpec):
    """The gesturing agent: a small humanoid with an RGB head camera (NAO-like)."""

    agent_id: Annotated[str, Field(pattern=IDENTIFIER_PATTERN)] = "gesturer"
    start: Pose2D
    known_symbols: list[str]
    camera: CameraSpec = CameraSpec(hfov_deg=61.0, pitch_deg=20.0)
    footprint_radius_m: Annotated[float, Field(gt=0.0)] = 0.15
    planning_resolution_m: Annotated[float, Field(gt=0.0)] = 0.1
    max_linear_speed_m_s: Annotated[float, Field(gt=0.0, le=5.0)] = 0.5
    max_angular_speed_rad_s: Annotated[float, Field(gt=0.0, le=10.0)] = 1.5


class ObserverSpec(_RobotSpec):
    """The observing agent: a wheeled base with an RGB-D camera (YouBot-like with a Kinect)."""

    agent_id: Annotated[str, Field(pattern=IDENTIFIER_PATTERN)] = "observer"
    start: Pose2D
    camera: CameraSpec = CameraSpec(hfov_deg=57.0, pitch_deg=15.0, near_m=0.4, far_m=4.5)
    footprint_radius_m: Annotated[float, Field(gt=0.0)] = 0.35
    planning_resolution_m: Annotated[float, Field(gt=0.0)] = 0.15
    max_linear_speed_m_s: Annotated[float, Field(gt=0.0, le=5.0)] = 0.8
    max_angular_speed_rad_s: Annotated[float, Field(gt=0.0, le=10.0)] = 1.5
    pick_reach_min_m: Annotated[float, Field(ge=0.0)] = 0.2
    pick_reach_max_m: Annotated[float, Field(gt=0.0, le=3.0)] = 0.75
    pick_half_angle_deg: Annotated[float, Field(gt=0.0, le=90.0)] = 35.0

    @model_validator(mode="after")
    def _reach(self) -> ObserverSpec:
        if not self.pick_reach_max_m > self.pick_reach_min_m:
            raise ValueError("pick_reach_max_m: must be greater than pick_reach_min_m")
        return self


class PositioningSpec(_Strict):
    """The indoor positioning system: noisy poses of both robots at a fixed rate."""

    rate_hz: Annotated[float, Field(gt=0.0, le=200.0)] = 10.0
    sigma_xy_m: Annotated[float, Field(ge=0.0, le=1.0)] = 0.02
    sigma_yaw_rad: Annotated[float, Field(ge=0.0, le=1.0)] = 0.035


class PickUpTask(_Strict):
    """The observer's task: fetch the object named by ``symbol``."""

    action: Literal["pick_up"]
    symbol: str


class PlaceTask(_Strict):
    """The observer puts down what it carries (protocol 1.2): at ``at_m`` (x, y world metres),
    or at a free spot of its choosing when absent; ``symbol``, when given, must be what it carries."""

    action: Literal["place"]
    symbol: str | None = None
    at_m: tuple[float, float] | None = None


class BringTask(_Strict):
    """The observer fetches ``symbol`` and puts it down at ``at_m`` (x, y world metres; 1.2)."""

    action: Literal["bring"]
    symbol: str
    at_m: tuple[float, float]


class ShuffleTask(_Strict):
    """The experimenter moves every object to a seeded new valid layout (not an agent's task).

    Objects land inside the bounding box of the current layout grown by ``margin_m`` (clipped
    to the workspace), at least ``clearance_m`` apart and clear of both robots.
    """

    action: Literal["shuffle"]
    seed_offset: int = 1
    margin_m: Annotated[float, Field(ge=0.0, le=10.0)] = 0.3
    clearance_m: Annotated[float, Field(ge=0.0, le=2.0)] = 0.1


class LightingSpec(_Strict):
    """The renderer's single directional light (pybullet TinyRenderer parameters).

    ``direction`` points from the scene towards the light, world frame.
    """

    direction: tuple[float, float, float] = (0.4, 0.3, 1.0)
    color_rgb: tuple[
        Annotated[float, Field(ge=0.0, le=1.0)],
        Annotated[float, Field(ge=0.0, le=1.0)],
        Annotated[float, Field(ge=0.0, le=1.0)],
    ] = (1.0, 1.0, 1.0)
    ambient: Annotated[float, Field(ge=0.0, le=1.0)] = 0.6
    diffuse: Annotated[float, Field(ge=0.0, le=1.0)] = 0.5
    specular: Annotated[float, Field(ge=0.0, le=1.0)] = 0.05
    shadows: bool = False  # TinyRenderer shadows double the render time and darken far floor

    @field_validator("direction")
    @classmethod
    def _nonzero(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(math.isfinite(c) for c in value) or math.hypot(*value) < 1e-6:
            raise ValueError("must be a finite, non-zero vector")
        return value


Task = Annotated[PickUpTask | PlaceTask | BringTask | ShuffleTask, Field(discriminator="action")]
AGENT_ACTIONS = ("pick_up", "place", "bring")  # the tasks sent to the observer (the rest are the experimenter's)


class Scenario(_Strict):
    """A whole run: workspace, objects, both robots, the positioning system, tasks, seed, rate."""

    name: str
    description: str = ""
    seed: int = 0
    rate: float | Literal["max"] = "max"
    tick_hz: Annotated[float, Field(gt=0.0, le=1000.0)] = 20.0
    workspace: Workspace
    structures: list[StructureSpec] = []
    objects: list[ObjectSpec]
    gesturer: GesturerSpec
    observer: ObserverSpec
    positioning: PositioningSpec = PositioningSpec()
    lighting: LightingSpec = LightingSpec()
    floor_rgba: Rgba = (0.72, 0.72, 0.70, 1.0)
    tasks: list[Task] = []

    @field_validator("rate")
    @classmethod
    def _positive_rate(cls, value: float | str) -> float | str:
        if value != "max" and not (isinstance(value, float) and 0.0 < value <= 1000.0):
            raise ValueError("rate: a real-time factor in (0, 1000] or 'max'")
        return value

    @model_validator(mode="after")
    def _layout(self) -> Scenario:
        names = [structure.name for structure in self.structures]
        for i, structure in enumerate(self.structures):
            where = f"structures[{i}] ({structure.name!r})"
            if names.index(structure.name) != i:
                raise ValueError(f"{where}: name already used by structures[{names.index(structure.name)}]")
            ws = self.workspace
            for x, y in structure.footprint().corners_m():
                if not (ws.x_min_m - 1e-9 <= x <= ws.x_max_m + 1e-9 and ws.y_min_m - 1e-9 <= y <= ws.y_max_m + 1e-9):
                    raise ValueError(f"{where}: reaches outside the workspace")
        footprints = [structure.footprint() for structure in self.structures]
        symbols = [obj.symbol for obj in self.objects]
        for i, obj in enumerate(self.objects):
            where = f"objects[{i}] (symbol {obj.symbol!r})"
            if symbols.index(obj.symbol) != i:
                raise ValueError(f"{where}: symbol already used by objects[{symbols.index(obj.symbol)}]")
            if not self.workspace.contains_disc(obj.pose.x_m, obj.pose.y_m, obj.footprint_radius_m):
                raise ValueError(f"{where}: pose: outside the workspace")
            for j in range(i):
                other = self.objects[j]
                gap = math.dist((obj.pose.x_m, obj.pose.y_m), (other.pose.x_m, other.pose.y_m))
                if gap < obj.footprint_radius_m + other.footprint_radius_m:
                    raise ValueError(f"{where}: pose: overlaps objects[{j}] ({other.symbol!r})")
            for j, footprint in enumerate(footprints):
                if footprint.overlaps_disc(obj.pose.x_m, obj.pose.y_m, obj.footprint_radius_m):
                    raise ValueError(f"{where}: pose: overlaps structures[{j}] ({footprint.name!r})")
        robots = (("gesturer", self.gesturer), ("observer", self.observer))
        for name, robot in robots:
            if not self.workspace.contains_disc(robot.start.x_m, robot.start.y_m, robot.footprint_radius_m):
                raise ValueError(f"{name}.start: outside the workspace")
            for j, obj in enumerate(self.objects):
                gap = math.dist((robot.start.x_m, robot.start.y_m), (obj.pose.x_m, obj.pose.y_m))
                if gap < robot.footprint_radius_m + obj.footprint_radius_m:
                    raise ValueError(f"{name}.start: inside objects[{j}] ({obj.symbol!r})")
            for j, footprint in enumerate(footprints):
                if footprint.overlaps_disc(robot.start.x_m, robot.start.y_m, robot.footprint_radius_m):
                    raise ValueError(f"{name}.start: overlaps structures[{j}] ({footprint.name!r})")
        gap = math.dist(
            (self.gesturer.start.x_m, self.gesturer.start.y_m),
            (self.observer.start.x_m, self.observer.start.y_m),
        )
        if gap < self.gesturer.footprint_radius_m + self.observer.footprint_radius_m:
            raise ValueError("observer.start: overlaps gesturer.start")
        if self.gesturer.agent_id == self.observer.agent_id:
            raise ValueError("observer.agent_id: must differ from gesturer.agent_id")
        if len(set(self.gesturer.known_symbols)) != len(self.gesturer.known_symbols):
            raise ValueError("gesturer.known_symbols: repeated symbol")
        return self

    def object_by_symbol(self, symbol: str) -> ObjectSpec:
        for obj in self.objects:
            if obj.symbol == symbol:
                return obj
        raise KeyError(symbol)


def parse_scenario(document: dict, source: str = "<scenario>") -> Scenario:
    """Validate a parsed YAML document; errors become one ScenarioError naming the fields."""
    try:
        return Scenario.model_validate(document)
    except ValidationError as error:
        lines = []
        for item in error.errors():
            path = ".".join(str(part) for part in item["loc"]) or "(scenario)"
            lines.append(f"  {path}: {item['msg']}")
        raise ScenarioError(f"{source}: invalid scenario\n" + "\n".join(lines)) from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read: {error.strerror}") from None
    except yaml.YAMLError as error:
        raise ScenarioError(f"{path}: not valid YAML: {error}") from None
    if not isinstance(document, dict):
        raise ScenarioError(f"{path}: a scenario is a mapping at the top level")
    return parse_scenario(document, source=str(path))
