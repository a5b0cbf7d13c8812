"""Small geometry types shared by several message families (metres, radians, world frame)."""

from typing import Annotated, ClassVar

from pydantic import Field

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
