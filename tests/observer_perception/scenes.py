"""Synthetic gesture scenes: the box gesturer at the origin facing +x, objects around it,
and an observer camera at a distance and view direction around the gesturer."""

from __future__ import annotations

import numpy as np

from agents.observer.perception.frames import PinholeIntrinsics, RgbdFrame
from tests.observer_perception.synthetic import Box, axis_box, gesturer_boxes, look_at, render, shoulder_m

RED, GREEN, BLUE, YELLOW = [210, 30, 30], [30, 190, 40], [40, 50, 210], [220, 200, 30]


def default_objects() -> list[Box]:
    return [
        axis_box([0.55, -0.35, 0.05], [0.1, 0.1, 0.1], RED),
        axis_box([0.6, 0.3, 0.04], [0.08, 0.08, 0.08], GREEN),
        axis_box([0.25, -0.55, 0.05], [0.1, 0.1, 0.1], BLUE),
    ]


def observer_camera(distance_m: float, direction_deg: float, height_m: float = 0.75) -> np.ndarray:
    """cam2world of an observer at ``distance_m`` from the gesturer, at ``direction_deg``
    around it (0 = in front of it), looking at a point between it and its objects."""
    angle = np.deg2rad(direction_deg)
    eye = [distance_m * np.cos(angle), distance_m * np.sin(angle), height_m]
    return look_at(eye, [0.25, 0.0, 0.15])


def gesture_frames(
    objects: list[Box],
    target_m: np.ndarray,
    arm: str,
    cam2world: np.ndarray,
    intrinsics: PinholeIntrinsics,
    seed: int,
    frames_each: int = 2,
) -> tuple[list[RgbdFrame], list[RgbdFrame]]:
    """Noisy frames before (arms down) and during the gesture (``arm`` pointing at target)."""
    rng = np.random.default_rng(seed)
    before = [
        render(objects + gesturer_boxes(0, 0, 0, None), cam2world, intrinsics, rng, stamp_ns=i)
        for i in range(frames_each)
    ]
    during = [
        render(objects + gesturer_boxes(0, 0, 0, arm, target_m), cam2world, intrinsics, rng, stamp_ns=100 + i)
        for i in range(frames_each)
    ]
    return before, during


def true_direction(target_m: np.ndarray, arm: str) -> np.ndarray:
    shoulder = shoulder_m(0, 0, 0, arm)
    return (np.asarray(target_m) - shoulder) / np.linalg.norm(np.asarray(target_m) - shoulder)
