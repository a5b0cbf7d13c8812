"""The generic payload of an anchored model: named numpy arrays plus flat metadata.

Kept generic so that any perception model plugs in: the observer's rg-chromaticity histogram
(agents/observer/perception/object_model.py) travels as ``{"histogram": (bins, bins) float64}``
with e.g. ``{"bins": 16}`` as metadata.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

MetadataValue = str | int | float | bool


@dataclass(frozen=True)
class ModelPayload:
    """Named arrays (any shape, numeric dtype) and metadata (str, int, float or bool values)."""

    arrays: Mapping[str, np.ndarray]
    metadata: Mapping[str, MetadataValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, array in self.arrays.items():
            if not isinstance(name, str) or not name.isidentifier():
                raise ValueError(f"array name {name!r} must be an identifier")
            if not isinstance(array, np.ndarray) or array.dtype.kind not in "biuf":
                raise ValueError(f"array {name!r} must be a numeric numpy array")
        for key, value in self.metadata.items():
            if not isinstance(key, str) or not isinstance(value, (str, int, float, bool)):
                raise ValueError(f"metadata {key!r}: values must be str, int, float or bool")

    def same_as(self, other: ModelPayload) -> bool:
        return (
            self.arrays.keys() == other.arrays.keys()
            and all(
                np.array_equal(self.arrays[k], other.arrays[k]) and self.arrays[k].dtype == other.arrays[k].dtype
                for k in self.arrays
            )
            and dict(self.metadata) == dict(other.metadata)
        )
