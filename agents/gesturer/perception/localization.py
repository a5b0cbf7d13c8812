"""From a detection box to the object's 3-D position on the known floor plane (Sec. IV-A).

The paper intersects the ray through the box centroid with the floor. For an object with
height that ray hits the floor behind the object (it overshoots). Two rays are used instead,
each intersected with the plane where it actually touches the object:

- the ray through the box's bottom-centre pixel meets the floor plane (z = 0) at the front
  foot of the object (the lowest visible point is on the floor, nearest the camera);
- the ray through the box's top-centre pixel meets the plane z = h (the object's height, from
  its model) at the top's far edge.

The object's centre on the floor is the midpoint of the two hits: for a box-like object seen
from the front they lie half its depth in front of and behind the centre, so their mean is
the centre. The centroid's height is h / 2. Each ray alone would be off by half the object's
depth (a few cm for the demo objects); the midpoint cancels that to first order.

Uncertainty: the box edges are modelled as independent with standard deviation
``sigma_px`` (from the detector's validation residuals); the 2-D covariance of the floor
position follows by first-order propagation through the ray-plane intersection (Jacobian by
central differences). It grows with the square of the distance, as it should.

Frames: ``cam2frame`` maps the OpenCV optical frame (x right, y down, z forward) to the frame
the result is wanted in (the GA's base frame or the world), whose z = 0 plane is the floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class LocalizationError(ValueError):
    """A box whose rays do not meet the floor in front of the camera (e.g. above the horizon)."""


@dataclass(frozen=True)
class FloorEstimate:
    """Object centroid (3,) in the target frame, metres; ``covariance_xy_m2`` (2, 2)."""

    centroid_m: np.ndarray
    covariance_xy_m2: np.ndarray

    @property
    def sigma_xy_m(self) -> float:
        """Root of the largest eigenvalue: the 1-sigma radius along the worst direction."""
        return float(np.sqrt(np.max(np.linalg.eigvalsh(self.covariance_xy_m2))))


def pixel_ray(
    u_px: float, v_px: float, camera_matrix: np.ndarray, cam2frame: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Origin (3,) and unit direction (3,) of the ray through pixel (u, v) in the target frame."""
    k = np.asarray(camera_matrix, dtype=np.float64)
    direction_cam = np.array([(u_px - k[0, 2]) / k[0, 0], (v_px - k[1, 2]) / k[1, 1], 1.0])
    rotation, origin = cam2frame[:3, :3], cam2frame[:3, 3]
    direction = rotation @ direction_cam
    return origin.copy(), direction / np.linalg.norm(direction)


def intersect_plane_z(origin: np.ndarray, direction: np.ndarray, z_m: float) -> np.ndarray:
    """Point where the ray meets the horizontal plane z = z_m; LocalizationError if it never does."""
    if abs(direction[2]) < 1e-9:
        raise LocalizationError("the ray is parallel to the plane")
    t = (z_m - origin[2]) / direction[2]
    if t <= 0:
        raise LocalizationError(f"the plane z = {z_m:.3f} m lies behind the camera along this ray")
    return origin + t * direction


def _floor_centre_xy(
    box_px: np.ndarray, height_m: float, camera_matrix: np.ndarray, cam2frame: np.ndarray
) -> np.ndarray:
    x0, y0, x1, y1 = box_px
    u = 0.5 * (x0 + x1) - 0.5
    bottom = intersect_plane_z(*pixel_ray(u, y1 - 0.5, camera_matrix, cam2frame), 0.0)
    if height_m <= 0:
        return bottom[:2]
    top = intersect_plane_z(*pixel_ray(u, y0 - 0.5, camera_matrix, cam2frame), height_m)
    return 0.5 * (bottom[:2] + top[:2])


def localize_box(
    box_px: tuple[float, float, float, float],
    height_m: float,
    camera_matrix: np.ndarray,
    cam2frame: np.ndarray,
    sigma_px: float = 1.0,
) -> FloorEstimate:
    """Centroid of an object of height ``height_m`` whose image box is ``box_px``.

    ``box_px`` is (x0, y0, x1, y1) with x1, y1 exclusive pixel edges (a box covering pixel
    columns 10..19 is (10, *, 20, *)); ``camera_matrix`` the 3x3 K; ``cam2frame`` 4x4.
    With ``height_m = 0`` it is the bottom-centre ray on the floor (a flat object).
    """
    box = np.asarray(box_px, dtype=np.float64)
    if box.shape != (4,) or not np.all(np.isfinite(box)) or box[2] <= box[0] or box[3] <= box[1]:
        raise LocalizationError(f"not a valid box (x0, y0, x1, y1): {box_px}")
    centre_xy = _floor_centre_xy(box, height_m, camera_matrix, cam2frame)
    jacobian = np.zeros((2, 4))
    for k in range(4):
        step = np.zeros(4)
        step[k] = 0.5
        try:
            jacobian[:, k] = _floor_centre_xy(box + step, height_m, camera_matrix, cam2frame) - _floor_centre_xy(
                box - step, height_m, camera_matrix, cam2frame
            )
        except LocalizationError:
            jacobian[:, k] = np.inf
    covariance = sigma_px**2 * jacobian @ jacobian.T
    return FloorEstimate(np.array([centre_xy[0], centre_xy[1], 0.5 * height_m]), covariance)
