"""Write the planning tables the observer reads at start-up instead of computing them:
the FOV table of the defaults (agents/planning/data/fov_table.npz) and the fitted posterior of
every shipped detection model (``detection_model.posterior.npz`` beside each model file).

Run after changing FovParams' defaults or a model file by hand (the calibration writes the
posterior itself): ``.venv/bin/python tools/ship_planning_tables.py``. A stale file is never
read wrong (each is tied to its parameters or its model file's bytes; then the observer builds
or fits as before, only slower), and tests/planning/test_shipped_tables.py says when one is stale.
"""

from __future__ import annotations

from pathlib import Path

from agents.planning.detection_gp import load_detection_model, posterior_path, save_posterior, shipped_model_path
from agents.planning.fov import SHIPPED_FOV_TABLE, build_fov_table, save_fov_table

ROOT = Path(__file__).resolve().parents[1]
MODEL_FILES = (shipped_model_path(), ROOT / "agents" / "observer" / "models" / "detection_model.json")


def main() -> None:
    save_fov_table(build_fov_table(), SHIPPED_FOV_TABLE, 40, 0.15)
    print(f"wrote {SHIPPED_FOV_TABLE}")
    for model_path in MODEL_FILES:
        posterior_path(model_path).unlink(missing_ok=True)  # fitted afresh, not read back
        print(f"wrote {save_posterior(load_detection_model(model_path), model_path)}")


if __name__ == "__main__":
    main()
