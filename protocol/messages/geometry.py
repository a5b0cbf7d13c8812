"""Small geometry types shared by several message families (metres, radians, world frame)."""

import math
from typing import Annotated, ClassVar

from pydantic import Field, model_validator

from protocol.messages.base import WireModel

LengthM = Annotated[float, Field(ge=-1000.0, le=1000.0)]


class Point2D(WireModel):
    """A point on the floor plane, world frame, metres."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.Point2D"
    x_m: LengthM
    y_m: LengthM


class PlanarPose(WireModel):
    """A pose on the floor plane: position in metres, yaw counter-clockwise from +x in radians."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.PlanarPose"
    x_m: LengthM
    y_m: LengthM
    yaw_rad: Annotated[float, Field(ge=-100.0, le=100.0)]


class Point3D(WireModel):
    """A point in metres, in the frame the field names (a robot's base frame, the world)."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.Point3D"
    x_m: LengthM
    y_m: LengthM
    z_m: LengthM


class UnitVector3D(WireModel):
    """A direction (unitless, length 1 within 1e-6) in the frame the field names."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.UnitVector3D"
    x: Annotated[float, Field(ge=-1.0, le=1.0)]
    y: Annotated[float, Field(ge=-1.0, le=1.0)]
    z: Annotated[float, Field(ge=-1.0, le=1.0)]

    @model_validator(mode="after")
    def _unit(self) -> "UnitVector3D":
        if abs(math.sqrt(self.x**2 + self.y**2 + self.z**2) - 1.0) > 1e-6:
            raise ValueError("a unit vector: x^2 + y^2 + z^2 must be 1")
        return self


class Rotation3D(WireModel):
    """An orientation as a unit quaternion (x, y, z, w), Hamilton convention, w the scalar."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.Rotation3D"
    x: Annotated[float, Field(ge=-1.0, le=1.0)]
    y: Annotated[float, Field(ge=-1.0, le=1.0)]
    z: Annotated[float, Field(ge=-1.0, le=1.0)]
    w: Annotated[float, Field(ge=-1.0, le=1.0)]

    @model_validator(mode="after")
    def _unit(self) -> "Rotation3D":
        if abs(math.sqrt(self.x**2 + self.y**2 + self.z**2 + self.w**2) - 1.0) > 1e-6:
            raise ValueError("a unit quaternion: x^2 + y^2 + z^2 + w^2 must be 1")
        return self


class Frame3D(WireModel):
    """A frame's origin and orientation in its parent frame: p_parent = R p_frame + origin."""

    SCHEMA_NAME: ClassVar[str] = "anchoring.Frame3D"
    origin: Point3D
    orientation: Rotation3D
