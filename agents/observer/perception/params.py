"""All perception parameters in one typed tree, and the shipped calibrated values.

Defaults are the values the calibration experiment was run with; the object-model bin count
and threshold theta come from data (`anchoring calibrate`) and are read from
agents/observer/models/object_model_params.json when asked for (never at import time).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from agents.observer.perception.gesture import GestureParams
from agents.observer.perception.segmentation import SegmentationParams
from agents.observer.perception.selection import SelectionParams

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
OBJECT_MODEL_PARAMS_FILE = MODELS_DIR / "object_model_params.json"
OBJECT_MODEL_PARAMS_FORMAT = "anchoring.observer.object_model_params/1"


@dataclass(frozen=True)
class ObjectModelParams:
    """bins: histogram bins per chromaticity axis. theta: largest L2 distance that matches.
    min_intensity: darker points (R + G + B on a 0..3 scale) are left out of histograms.
    The defaults are near the calibrated values; the shipped file is what the observer uses."""

    bins: int = 12
    theta: float = 1.0
    min_intensity: float = 0.05

    def __post_init__(self) -> None:
        if self.bins < 2:
            raise ValueError(f"object model: bins must be at least 2, got {self.bins}")
        if not self.theta > 0.0:
            raise ValueError(f"object model: theta must be positive, got {self.theta}")


@dataclass(frozen=True)
class PerceptionParams:
    """min_range_m / max_range_m: depth range the sensor is trusted in (Kinect-like).
    max_cloud_width_px: wider frames are sampled every n-th pixel down to at most this width
    before back-projection; the clouds are averaged on a 1 cm voxel grid anyway, and at
    320 px a pixel already covers under 4 mm at 1 m, so more pixels cost time, not detail."""

    min_range_m: float = 0.4
    max_range_m: float = 3.5
    max_cloud_width_px: int = 320
    segmentation: SegmentationParams = field(default_factory=SegmentationParams)
    gesture: GestureParams = field(default_factory=GestureParams)
    selection: SelectionParams = field(default_factory=SelectionParams)
    object_model: ObjectModelParams = field(default_factory=ObjectModelParams)

    def stride_px(self, width_px: int) -> int:
        """Pixel stride that brings ``width_px`` down to at most max_cloud_width_px."""
        return max(1, -(-width_px // max(self.max_cloud_width_px, 1)))


def load_object_model_params(path: Path = OBJECT_MODEL_PARAMS_FILE) -> ObjectModelParams:
    """Read calibrated bins and theta; a missing, foreign or malformed file is a clear error."""
    try:
        document = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as error:
        raise ValueError(f"{path}: cannot read object model parameters: {error.strerror}") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not JSON: {error}") from None
    if not isinstance(document, dict) or document.get("format") != OBJECT_MODEL_PARAMS_FORMAT:
        raise ValueError(f"{path}: not an object model parameter file (format {OBJECT_MODEL_PARAMS_FORMAT})")
    try:
        return ObjectModelParams(**document["params"])
    except (KeyError, TypeError) as error:
        raise ValueError(f"{path}: bad params: {error}") from None


def save_object_model_params(params: ObjectModelParams, path: Path, evidence: dict) -> None:
    """Write the chosen bins and theta with the measurements that justify them."""
    document = {"format": OBJECT_MODEL_PARAMS_FORMAT, "params": asdict(params), "evidence": evidence}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")


def shipped_params() -> PerceptionParams:
    """Defaults with the shipped object-model calibration when the file is there."""
    params = PerceptionParams()
    if OBJECT_MODEL_PARAMS_FILE.exists():
        params = replace(params, object_model=load_object_model_params())
    return params
