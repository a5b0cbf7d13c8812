"""Synthetic labelled images for the detector tests: a patterned red tile among blue ones."""

import cv2
import numpy as np

from lab.gesturer_training.training import LabelledImage


def background(rng, height=120, width=160):
    base = rng.normal(150, 6, size=(height, width, 1)).repeat(3, axis=2)
    return np.clip(base, 0, 255).astype(np.uint8)


def draw_target(image, x, y, size):
    """A red tile with a white window and a black bar: the class 'tile'."""
    cv2.rectangle(image, (x, y), (x + size - 1, y + size - 1), (200, 30, 30), -1)
    q = max(2, size // 4)
    cv2.rectangle(image, (x + q, y + q), (x + size - 1 - q, y + 2 * q), (250, 250, 250), -1)
    cv2.rectangle(image, (x, y + size - q), (x + size - 1, y + size - 1), (20, 20, 20), -1)
    return (float(x), float(y), float(x + size), float(y + size))


def draw_distractor(image, rng):
    size = int(rng.integers(10, 30))
    x, y = int(rng.integers(0, image.shape[1] - size)), int(rng.integers(0, image.shape[0] - size))
    cv2.rectangle(image, (x, y), (x + size - 1, y + size - 1), (30, 60, 200), -1)


def make_images(count, rng, p_target=0.75):
    out = []
    for _ in range(count):
        image = background(rng)
        for _ in range(int(rng.integers(0, 3))):
            draw_distractor(image, rng)
        boxes = {}
        if rng.random() < p_target:
            size = int(rng.integers(14, 36))
            x = int(rng.integers(2, image.shape[1] - size - 2))
            y = int(rng.integers(2, image.shape[0] - size - 2))
            boxes["tile"] = draw_target(image, x, y, size)
        out.append(LabelledImage(rgb=image, boxes=boxes))
    return out
