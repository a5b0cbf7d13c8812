"""Obstacles the GA cannot recognise, from its RGB camera: where the floor stops (issue 14, item 4).

The GA's detector knows six classes; a low wall, a box or an object of no known class is
invisible to it, and before this it learnt them only by bumping into them (occluders seeds).
This is appearance-based obstacle detection as Ulrich and Nourbakhsh (AAAI 2000) do it: the
floor's colour is taken from the bottom rows of the image, which show the floor just in
front of the robot; a pixel far from that colour (CIE Lab distance) is not floor; in every
column, the lowest run of such pixels is the bottom of whatever stands there, and the ray
through its lowest pixel meets the floor where that thing stands (the floor plane is known,
z = 0). The floor below it in the column was seen free.

Pure: numpy and OpenCV (colour conversion, a vertical erosion). Hand-written: the column scan, a
few lines no library offers in this form (the rays are localization.py's). Metres, pixels,
world frame (z up, floor z = 0); the camera optical frame is OpenCV's (x right, y down).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from agents.gesturer.perception.localization import LocalizationError, intersect_plane_z, pixel_ray


@dataclass(frozen=True)
class FloorObstacleParams:
    """``reference_rows``: bottom image rows the floor's colour is taken from (their median).
    A frame gives nothing when fewer than ``min_reference_share`` of those pixels lie within
    ``min_colour_distance`` of it (something stands nearer than the camera sees the floor,
    across much of the image), or when it lies farther than that from the floor colour of
    earlier frames (something fills the whole bottom of the image: the GA facing a wall from
    under 0.5 m). A pixel is not floor when its
    Lab distance from the reference exceeds ``min_colour_distance`` (Lab units; the shaded face
    of a grey wall is 70 away in the simulated rooms, anti-aliased floor edges under 10).
    ``min_run_px``: not-floor pixels in a column that make an obstacle's bottom (fewer are
    noise); ``column_step_px``: every n-th column is scanned. ``max_range_m``: farther floor
    points are too coarse to keep (one pixel spans several centimetres there).
    ``exclusion_m``: an obstacle point this near a detected object is that object, already
    known. ``free_margin_px``: a floor point counts as seen free only this far below the
    obstacle's bottom in its column."""

    reference_rows: int = 8
    min_reference_share: float = 0.9
    min_colour_distance: float = 14.0
    min_run_px: int = 3
    column_step_px: int = 4
    max_range_m: float = 4.0
    exclusion_m: float = 0.15
    free_margin_px: float = 3.0

    def __post_init__(self) -> None:
        if self.reference_rows < 1 or self.min_run_px < 1 or self.column_step_px < 1:
            raise ValueError("reference_rows, min_run_px and column_step_px must be at least 1")
        if not 0.0 < self.min_reference_share <= 1.0:
            raise ValueError(f"min_reference_share must be in (0, 1], got {self.min_reference_share}")
        if self.min_colour_distance <= 0 or self.max_range_m <= 0 or self.exclusion_m < 0 or self.free_margin_px < 0:
            raise ValueError("min_colour_distance and max_range_m must be positive, the margins not negative")


@dataclass(frozen=True)
class FloorView:
    """What one frame says about the floor: ``points_xy_m`` (N, 2) where unknown things stand
    (their bottoms, nearest the camera; ``under_view`` (N,) True where that bottom is the
    image's last row, so the thing stands nearer than the camera sees the floor and the point
    is the nearest floor in view, not its near face), and per scanned column ``columns_px``
    the row of the lowest not-floor pixel (``bottom_row_px``, -1 where the column shows floor
    up to the horizon or to ``max_range_m``), for :meth:`shows_free`."""

    points_xy_m: np.ndarray
    under_view: np.ndarray
    columns_px: np.ndarray
    bottom_row_px: np.ndarray
    camera_matrix: np.ndarray
    cam2world: np.ndarray
    image_size_px: tuple[int, int]
    max_range_m: float
    free_margin_px: float
    floor_lab: np.ndarray | None = None
    """The floor colour this frame was read with (CIE Lab, OpenCV's 8-bit scale); None when
    the frame gave nothing."""

    def shows_free(self, x_m: float, y_m: float) -> bool:
        """True when the floor at (x, y) was in view and seen free in this frame."""
        if self.columns_px.size == 0:
            return False
        world2cam = np.linalg.inv(self.cam2world)
        p = world2cam[:3, :3] @ np.array([x_m, y_m, 0.0]) + world2cam[:3, 3]
        if p[2] <= 1e-6:
            return False
        origin = self.cam2world[:3, 3]
        if float(np.hypot(x_m - origin[0], y_m - origin[1])) > self.max_range_m:
            return False
        k = self.camera_matrix
        u = k[0, 0] * p[0] / p[2] + k[0, 2]
        v = k[1, 1] * p[1] / p[2] + k[1, 2]
        width, height = self.image_size_px
        if not (0.0 <= u < width and 0.0 <= v < height):
            return False
        column = int(np.argmin(np.abs(self.columns_px - u)))
        bottom = float(self.bottom_row_px[column])
        return bool(bottom < 0 or v > bottom + self.free_margin_px)


def floor_obstacles(
    rgb: np.ndarray,
    camera_matrix: np.ndarray,
    cam2world: np.ndarray,
    known_xy_m: Sequence[tuple[float, float]],
    params: FloorObstacleParams,
    floor_lab: np.ndarray | None = None,
) -> FloorView:
    """Where unknown things stand on the floor in view of an (H, W, 3) uint8 RGB frame.
    ``known_xy_m``: detected objects' floor centres, whose bottoms are left out;
    ``floor_lab``: the floor colour of earlier frames (FloorView.floor_lab), if any."""
    height, width = rgb.shape[:2]
    columns = np.arange(params.column_step_px // 2, width, params.column_step_px)
    empty = FloorView(
        np.zeros((0, 2)),
        np.zeros(0, dtype=bool),
        np.zeros(0),
        np.zeros(0),
        np.asarray(camera_matrix, float),
        np.asarray(cam2world, float),
        (width, height),
        params.max_range_m,
        params.free_margin_px,
    )
    lab = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2LAB).astype(np.float32)
    reference_px = lab[height - params.reference_rows :].reshape(-1, 3)
    reference = np.median(reference_px, axis=0)
    near = np.linalg.norm(reference_px - reference, axis=1) <= params.min_colour_distance
    if float(np.mean(near)) < params.min_reference_share:
        return empty
    if floor_lab is not None and float(np.linalg.norm(reference - floor_lab)) > params.min_colour_distance:
        return empty
    not_floor = (np.linalg.norm(lab - reference, axis=2) > params.min_colour_distance).astype(np.uint8)
    # A pixel stays only if the run of min_run_px pixels from it upwards is all not-floor.
    kernel = np.ones((params.min_run_px, 1), np.uint8)
    runs = cv2.erode(
        not_floor, kernel, anchor=(0, params.min_run_px - 1), borderType=cv2.BORDER_CONSTANT, borderValue=0
    )
    sampled = runs[:, columns].astype(bool)
    any_run = sampled.any(axis=0)
    bottom = np.where(any_run, height - 1 - np.argmax(sampled[::-1], axis=0), -1).astype(np.float64)
    k = np.asarray(camera_matrix, float)
    cam2world = np.asarray(cam2world, float)
    origin = cam2world[:3, 3]
    points: list[tuple[float, float]] = []
    under: list[bool] = []
    for index in np.flatnonzero(any_run):
        u, v = float(columns[index]), bottom[index] + 0.5  # the lowest pixel's lower edge
        try:
            hit = intersect_plane_z(*pixel_ray(u, v, k, cam2world), 0.0)
        except LocalizationError:
            bottom[index] = -1.0  # at or above the horizon: no floor behind it
            continue
        if float(np.hypot(*(hit[:2] - origin[:2]))) > params.max_range_m:
            bottom[index] = -1.0
            continue
        if any(float(np.hypot(hit[0] - x, hit[1] - y)) <= params.exclusion_m for x, y in known_xy_m):
            continue
        points.append((float(hit[0]), float(hit[1])))
        under.append(bool(bottom[index] >= height - 1))
    return FloorView(
        np.array(points, dtype=np.float64).reshape(-1, 2),
        np.array(under, dtype=bool),
        columns.astype(np.float64),
        bottom,
        k,
        cam2world,
        (width, height),
        params.max_range_m,
        params.free_margin_px,
        reference,
    )
