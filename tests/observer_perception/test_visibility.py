"""Which points a depth frame showed: in view, in range, not behind something nearer."""

from __future__ import annotations

import numpy as np
import pytest

from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame
from agents.observer.perception.visibility import OCCLUSION_TOLERANCE_M, points_shown

WALL_M = 2.0


def _frame(depth_m: np.ndarray) -> RgbdFrame:
    """A 64 x 48 camera at the world origin looking along world +z (cam2world = identity)."""
    intrinsics = PinholeIntrinsics.from_hfov(64, 48, np.radians(60.0))
    return RgbdFrame(np.zeros((48, 64, 3), np.uint8), depth_m.astype(np.float32), intrinsics, np.eye(4), 0)


def _wall(left_half_m: float = WALL_M, right_half_m: float = WALL_M) -> RgbdFrame:
    depth = np.full((48, 64), right_half_m)
    depth[:, :32] = left_half_m
    return _frame(depth)


def test_a_point_before_or_at_the_wall_is_shown_and_one_behind_it_is_not():
    shown = points_shown(
        _wall(),
        [(0.0, 0.0, 1.0), (0.0, 0.0, WALL_M + OCCLUSION_TOLERANCE_M * 0.5), (0.0, 0.0, WALL_M + 0.5)],
        0.4,
        4.5,
    )
    assert shown.tolist() == [True, True, False]


def test_a_box_in_front_hides_only_what_is_behind_it():
    """Left half of the image: a box 1 m away; right half: the wall at 2 m. A point 1.8 m
    away is hidden on the left, shown on the right."""
    frame = _wall(left_half_m=1.0)
    shown = points_shown(frame, [(-0.4, 0.0, 1.8), (0.4, 0.0, 1.8)], 0.4, 4.5)
    assert shown.tolist() == [False, True]


@pytest.mark.parametrize(
    "point",
    [(0.0, 0.0, -1.0), (5.0, 0.0, 1.0), (0.0, 0.0, 0.2), (0.0, 0.0, 5.0)],
    ids=["behind the camera", "outside the image", "nearer than the range", "beyond the range"],
)
def test_what_the_camera_cannot_see_is_not_shown(point):
    far_wall = _frame(np.full((48, 64), 9.0))
    assert not points_shown(far_wall, [point], 0.4, 4.5).any()


def test_an_invalid_reading_shows_nothing():
    assert not points_shown(_frame(np.zeros((48, 64))), [(0.0, 0.0, 1.0)], 0.4, 4.5).any()
    assert points_shown(_wall(), [], 0.4, 4.5).shape == (0,)
