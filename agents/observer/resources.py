"""Loading what the observer's activities plan and perceive with (activities.base.Resources)
from its model directory, once at start-up. The gesture-detection GP's posterior and the FOV
table are read, not computed (tools/ship_planning_tables.py keeps them beside the models)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from agents.observer.activities.base import ActivityParams, Resources
from agents.observer.approach import DriveParams


def load_resources(
    model_dir: Path, drive: DriveParams | None = None, params: ActivityParams | None = None
) -> Resources:
    """The perception parameters (the calibrated object-model bins and theta when the model
    directory has them), the gesture-detection GP (the shipped one when it has none) and the
    FOV table."""
    from agents.observer.perception.params import PerceptionParams, load_object_model_params
    from agents.planning.detection_gp import load_detection_model, shipped_model_path
    from agents.planning.fov import fov_table

    perception = PerceptionParams()
    object_params = Path(model_dir) / "object_model_params.json"
    if object_params.exists():
        perception = replace(perception, object_model=load_object_model_params(object_params))
    model_path = Path(model_dir) / "detection_model.json"
    detection = load_detection_model(model_path if model_path.exists() else shipped_model_path())
    return Resources(perception, detection, fov_table(), drive or DriveParams(), params or ActivityParams())
