"""Shape rescoring of a class's proposals against its look-alikes (an addition to the paper's detector).

The colour stage clears an object coloured like a class (a purple cylinder beside the purple
block, a blue box beside the blue mug) as surely as the class's object, and which of them the
GA points at is then the ranking of the class's proposals by shape. The DPM's root has 3 cells
on its short side, so at 1 to 3 m its shape is a few cells of gradients. On the bench's
similar-colour layouts the DPM score ranked the object first in 67 % of the mug's views and
80 % of the block's (docs/perception.md).

This stage looks at each above-threshold proposal once more, at a finer grain:

- the box is cropped as a square ``CROP_MARGIN`` larger on every side than its longer side
  (the object's outline with some floor round it), resampled to ``CROP_PX`` x ``CROP_PX``
  grey pixels;
- OpenCV's HOG descriptor (``cv2.HOGDescriptor``: 16 px blocks of 2 x 2 8 px cells, stride
  8 px, 9 orientations; ``N_FEATURES`` values) describes it;
- a per-class logistic regression (scikit-learn, fitted by lab/gesturer_training/
  shape_training.py on the class's proposals in rendered similar-colour layouts, labelled
  by truth: on the object or on a look-alike) gives the log-odds that the proposal is the
  class's object rather than a look-alike;
- the proposal's shape score is its DPM score plus ``blend`` times that log-odds. The
  log-odds spread about 5 over a class's proposals (standard deviation), the DPM scores
  about 0.4: with ``blend`` 0.1 the stage decides, the DPM score breaks near ties, and the
  shape scores spread 0.7 to 1.0 per class (standard deviation on the bench's layouts),
  about twice the DPM's 0.2 to 0.6: the GA's memory and margins, set on DPM scores, keep
  their sense but were not tuned again.
  The log-odds alone, and blends 0.05 to 0.1, put the target first as often
  (docs/perception.md).

Which proposals are the class's objects is unchanged (the colour stage's score and the class
threshold): this stage only ranks them. Pure: pixels and boxes in, numbers out.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

CROP_PX = 64
"""Side (px) of the square grey crop the HOG descriptor reads."""
CROP_MARGIN = 0.2
"""The crop's side is the box's longer side times 1 + 2 * this, centred on the box."""
FEATURE_KIND = "hog64-v1"
"""Names the feature layout in the model file; a file with another one is refused."""


def _descriptor() -> cv2.HOGDescriptor:
    return cv2.HOGDescriptor((CROP_PX, CROP_PX), (16, 16), (8, 8), (8, 8), 9)


N_FEATURES = int(_descriptor().getDescriptorSize())
"""Values per crop: 7 x 7 blocks of 4 cells of 9 orientation bins."""


@dataclass(frozen=True)
class ShapeStage:
    """One class's shape stage: ``mean``, ``scale`` and ``weights`` (N_FEATURES,) and
    ``intercept`` of the logistic regression over standardized features ``(x - mean) /
    scale``; ``blend``, the weight of its log-odds in a proposal's shape score, DPM score +
    blend * log-odds (dimensionless; detector.rescore_by_shape)."""

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    intercept: float
    blend: float

    def log_odds(self, features: np.ndarray) -> np.ndarray:
        """Log-odds (object, not a look-alike) of (n, N_FEATURES) feature rows."""
        return ((features - self.mean) / self.scale) @ self.weights + self.intercept


def grey_crop(image: np.ndarray, box_px: tuple[float, float, float, float]) -> np.ndarray:
    """(CROP_PX, CROP_PX) uint8 grey crop of the square round ``box_px`` (x0, y0, x1, y1,
    pixels) of an (H, W, 3) uint8 RGB image or its (H, W) grey image; beyond the image its
    border pixels repeat."""
    x0, y0, x1, y1 = box_px
    side_px = max(x1 - x0, y1 - y0, 1.0) * (1.0 + 2.0 * CROP_MARGIN)
    scale = CROP_PX / side_px
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    warp = np.array([[scale, 0.0, 0.5 * CROP_PX - cx * scale], [0.0, scale, 0.5 * CROP_PX - cy * scale]])
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    return cv2.warpAffine(grey, warp, (CROP_PX, CROP_PX), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def crop_features(crops: np.ndarray) -> np.ndarray:
    """(n, N_FEATURES) float32 HOG descriptors of (n, CROP_PX, CROP_PX) uint8 grey crops."""
    descriptor = _descriptor()
    out = np.empty((len(crops), N_FEATURES), dtype=np.float32)
    for i, crop in enumerate(crops):
        out[i] = np.asarray(descriptor.compute(np.ascontiguousarray(crop)), dtype=np.float32).ravel()
    return out


def shape_features(rgb: np.ndarray, boxes_px: list[tuple[float, float, float, float]]) -> np.ndarray:
    """(n, N_FEATURES) shape features of the proposals ``boxes_px`` of one image."""
    if not boxes_px:
        return np.empty((0, N_FEATURES), dtype=np.float32)
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    return crop_features(np.stack([grey_crop(grey, box) for box in boxes_px]))
