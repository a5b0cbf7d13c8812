"""What the observer's camera can see from a pose, from its RobotDescription (P-6.7): the
mount's forward offset and height, the tilt, the horizontal and vertical field of view and the
depth range. The floor right in front of the base is below the image (the near blind zone);
a point there is seen only after backing off (issue 15, item 3).

Pure; lengths in metres, angles in radians, poses (x_m, y_m, yaw_rad) in the world frame.
Straight ahead the numbers are exact; off the optical axis the image's lower edge is a little
farther (a rectilinear image): the margins cover that.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from agents.planning.lattice import Pose
from protocol.messages import CameraDescription


@dataclass(frozen=True)
class ViewGeometry:
    """The camera as the view checks need it. ``forward_m``: the optical centre ahead of the
    base centre; ``height_m``: above the floor; ``tilt_down_rad``: the optical axis below the
    horizontal; ``half_hfov_rad``/``half_vfov_rad``: half the fields of view; ``min_range_m``/
    ``max_range_m``: the depth readings' range. The defaults are the simulated observer's."""

    forward_m: float = 0.22
    height_m: float = 0.58
    tilt_down_rad: float = math.radians(15.0)
    half_hfov_rad: float = math.radians(28.5)
    half_vfov_rad: float = math.radians(22.15)
    min_range_m: float = 0.4
    max_range_m: float = 4.5

    @classmethod
    def of(cls, camera: CameraDescription) -> ViewGeometry:
        """From a RobotDescription's camera: square pixels, so tan(vfov/2) = tan(hfov/2) H / W."""
        half_h = camera.hfov_rad / 2.0
        half_v = math.atan(math.tan(half_h) * camera.height_px / camera.width_px)
        return cls(
            forward_m=camera.mount.origin.x_m,
            height_m=camera.mount.origin.z_m,
            tilt_down_rad=camera.tilt_down_rad,
            half_hfov_rad=half_h,
            half_vfov_rad=half_v,
            min_range_m=camera.min_range_m,
            max_range_m=camera.max_range_m,
        )

    def band_m(self, z_m: float) -> tuple[float, float]:
        """The horizontal distances from the camera (near, far) at which a point at height
        ``z_m`` straight ahead is in the image and in the depth range."""
        drop = self.height_m - z_m  # the point's depression seen from d: atan2(drop, d)
        lower = self.tilt_down_rad + self.half_vfov_rad  # the image's edges, below the horizontal
        upper = self.tilt_down_rad - self.half_vfov_rad
        near, far = 0.0, math.inf
        if drop > 0.0:  # the depression falls from 90 deg towards 0 as d grows
            near = drop / math.tan(lower) if 0.0 < lower < math.pi / 2 else (0.0 if lower > 0.0 else math.inf)
            if upper > 0.0:
                far = drop / math.tan(upper)
        elif drop < 0.0:  # above the camera: the elevation falls towards 0 as d grows
            if upper >= 0.0:
                near = math.inf
            else:
                near = -drop / math.tan(-upper)
            if lower < 0.0:
                far = -drop / math.tan(-lower)
        elif not upper <= 0.0 <= lower:
            near = math.inf
        near = max(near, math.sqrt(max(self.min_range_m**2 - drop**2, 0.0)))
        far = min(far, math.sqrt(max(self.max_range_m**2 - drop**2, 0.0)))
        return near, far

    def band_from_base_m(self, z_m: float) -> tuple[float, float]:
        """``band_m`` as distances from the base centre (the point straight ahead)."""
        near, far = self.band_m(z_m)
        return near + self.forward_m, far + self.forward_m


ViewProblem = Literal["too_close", "too_far", "outside_fov"]


def view_problem(
    view: ViewGeometry,
    pose: Pose,
    point_xyz_m: tuple[float, float, float],
    margin_m: float = 0.0,
    margin_rad: float = 0.0,
) -> ViewProblem | None:
    """Why the camera at ``pose`` does not see the point (with margins to spare), or None."""
    x, y, yaw = pose
    cx, cy = x + view.forward_m * math.cos(yaw), y + view.forward_m * math.sin(yaw)
    px, py, pz = point_xyz_m
    bearing = math.remainder(math.atan2(py - cy, px - cx) - yaw, math.tau)
    if abs(bearing) > view.half_hfov_rad - margin_rad:
        return "outside_fov"
    ahead = math.hypot(px - cx, py - cy) * math.cos(bearing)  # along the optical axis' ground track
    near, far = view.band_m(pz)
    if ahead < near + margin_m:
        return "too_close"
    if ahead > far - margin_m:
        return "too_far"
    return None


@dataclass(frozen=True)
class ViewingMove:
    """How to see a point from ``pose``: face it (``yaw_rad``), then back straight up
    ``back_m`` (0: turning is enough) or drive ``forward_m`` towards it (0: not needed)."""

    yaw_rad: float
    back_m: float
    forward_m: float

    def goal_xy(self, pose: Pose) -> tuple[float, float]:
        """Where the base centre ends after the move."""
        step = self.forward_m - self.back_m
        return pose[0] + step * math.cos(self.yaw_rad), pose[1] + step * math.sin(self.yaw_rad)


def viewing_move(
    view: ViewGeometry, pose: Pose, point_xyz_m: tuple[float, float, float], margin_m: float = 0.1
) -> ViewingMove:
    """The least move that puts the point in view, straight ahead and ``margin_m`` inside the
    band: turn to face it, and back off when it lies in the near blind zone (the floor just in
    front of the base is below the image), or come closer when it is beyond the range."""
    x, y, _ = pose
    px, py, pz = point_xyz_m
    yaw = math.atan2(py - y, px - x)
    distance = math.hypot(px - x, py - y)
    near, far = view.band_from_base_m(pz)
    back = max(0.0, near + margin_m - distance)
    forward = max(0.0, distance - (far - margin_m)) if math.isfinite(far) else 0.0
    return ViewingMove(yaw, back, forward)


STRETCH_BACK_STEP_M = 0.05
"""The back-off (m) of ``stretch_viewing_move`` grows in these steps while a point is outside the view."""
STRETCH_MAX_BACK_M = 2.0
"""At most this far back (m): farther, the room (room_to_back_m) or a planned drive decides."""


def stretch_viewing_move(
    view: ViewGeometry,
    pose: Pose,
    points_xyz_m: Sequence[tuple[float, float, float]],
    margin_m: float = 0.1,
    margin_rad: float = math.radians(3.0),
) -> ViewingMove:
    """The least move that puts every point of a stretch in view at once: face the middle of
    its two ends, then back straight up until the nearest point is ``margin_m`` beyond the near
    blind zone and every point lies ``margin_rad`` inside the field of view (in
    STRETCH_BACK_STEP_M steps, at most STRETCH_MAX_BACK_M), or come closer when the nearest
    point is beyond the range. Why a stretch, not one point: the pointed-at object stands
    somewhere along the ray's low stretch, short of where the ray meets the floor; a look that
    shows only that floor point left the object below the image (multi-task seeds 1 and 5:
    0.5-0.8 m from the base while the floor point, 1.0-1.3 m away, was in view)."""
    if not points_xyz_m:
        raise ValueError("stretch_viewing_move: no points to look at")
    x, y, _ = pose
    (ax, ay, _), (bx, by, _) = points_xyz_m[0], points_xyz_m[-1]
    yaw = math.atan2(0.5 * (ay + by) - y, 0.5 * (ax + bx) - x)
    c, s = math.cos(yaw), math.sin(yaw)
    back = 0.0
    for px, py, pz in points_xyz_m:
        ahead = (px - x) * c + (py - y) * s
        back = max(back, view.band_from_base_m(pz)[0] + margin_m - ahead)
    step = 0
    while back + step * STRETCH_BACK_STEP_M <= STRETCH_MAX_BACK_M:
        u = back + step * STRETCH_BACK_STEP_M
        end = (x - u * c, y - u * s, yaw)
        if all(view_problem(view, end, p, margin_rad=margin_rad) != "outside_fov" for p in points_xyz_m):
            back = u
            break
        step += 1
    nearest = min(points_xyz_m, key=lambda p: (p[0] - x) * c + (p[1] - y) * s)
    far = view.band_from_base_m(nearest[2])[1]
    nearest_ahead = (nearest[0] - x) * c + (nearest[1] - y) * s
    forward = max(0.0, nearest_ahead - (far - margin_m)) if back <= 0.0 and math.isfinite(far) else 0.0
    return ViewingMove(yaw, max(0.0, back), forward)
