"""Fitting each class's shape stage (agents/gesturer/perception/shape_stage.py) onto its model.

`anchoring train-shape-stage --models DIR --out DIR`. The samples are what the stage will rank
at run time: the proposals above threshold that the class's full detector (HOG and colour
stages, as shipped in ``--models``) makes in rendered views of generated similar-colour
layouts (lab/families, seeds ``first_seed`` on; the bench's look-alike layouts are seeds
1000-1059 and campaigns start at 0, so the default 3000 on overlaps neither). The GA camera
is put 0.7 to 3 m from the layout's target, facing it to within 0.45 rad; each proposal of
the target's class above threshold is localized on the floor as the node does
(``locate.floor_centroid``) and labelled by truth: within ``HIT_M`` of the target (1), of a
look-alike (0), or neither (not used). Truth only labels; the stage sees pixels. Every crop
is used with its mirror image. Per class, a scikit-learn logistic regression (standardized
features, L2 with ``c``) is fitted on them.

Not pure: world_sim renders. ``fit_shape_stage`` is (arrays in, ShapeStage out).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

from agents.gesturer.perception.model import ClassModel, load_models, save_model
from agents.gesturer.perception.shape_stage import ShapeStage, crop_features, grey_crop

HIT_M = 0.15
"""A proposal localized within this of an object's centroid (floor, m) is on that object."""


@dataclass(frozen=True)
class ShapePlan:
    """``layouts`` similar-colour layouts from ``first_seed``, ``views`` per layout, the GA
    ``range_m`` from the target facing it within ``off_axis_rad``; the regression's ``c`` and
    the stage's ``blend`` (shape_stage.py)."""

    layouts: int = 400
    first_seed: int = 3000
    views: int = 10
    range_m: tuple[float, float] = (0.7, 3.0)
    off_axis_rad: float = 0.45
    c: float = 0.01
    blend: float = 0.1

    def __post_init__(self) -> None:
        if self.layouts < 1 or self.views < 1:
            raise ValueError(f"layouts and views must be at least 1, not {self.layouts} and {self.views}")
        if not 0.0 < self.range_m[0] < self.range_m[1]:
            raise ValueError(f"range_m must be (near, far) with 0 < near < far, not {self.range_m}")
        if self.c <= 0.0 or self.blend <= 0.0:
            raise ValueError(f"c and blend must be positive, not {self.c} and {self.blend}")


@dataclass
class Samples:
    """One class's labelled crops, gathered one at a time: each (CROP_PX, CROP_PX) uint8 with
    its label, 1 on the object or 0 on a look-alike."""

    crops: list[np.ndarray]
    labels: list[int]


def fit_shape_stage(crops: np.ndarray, labels: np.ndarray, c: float, blend: float) -> ShapeStage:
    """The logistic regression over the crops' HOG features and their mirror images'.
    ValueError unless both labels occur."""
    labels = np.asarray(labels, dtype=np.int64)
    if len(set(labels.tolist())) < 2:
        raise ValueError("fit_shape_stage: needs crops of the object and of look-alikes")
    mirrored = np.ascontiguousarray(np.asarray(crops)[:, :, ::-1])
    features = np.vstack([crop_features(np.asarray(crops)), crop_features(mirrored)]).astype(np.float64)
    targets = np.concatenate([labels, labels])
    scaler = StandardScaler().fit(features)
    regression = LogisticRegression(C=c, max_iter=3000).fit(scaler.transform(features), targets)
    mean, spread = np.asarray(scaler.mean_, dtype=np.float64), np.asarray(scaler.scale_, dtype=np.float64)
    scale = np.where(spread > 0.0, spread, 1.0)
    return ShapeStage(
        mean=mean,
        scale=scale,
        weights=regression.coef_[0].copy(),
        intercept=float(regression.intercept_[0]),
        blend=blend,
    )


def shape_samples(
    models: dict[str, ClassModel], plan: ShapePlan, log: Callable[[str], None] = lambda _l: None
) -> dict[str, Samples]:
    """Per class, the labelled crops of its proposals in the plan's layouts (see the module)."""
    from agents.gesturer.locate import floor_centroid
    from agents.gesturer.perception.detector import detect
    from lab.gesturer_training.look_alikes import layout_views

    samples: dict[str, Samples] = {}
    for k, seed in enumerate(range(plan.first_seed, plan.first_seed + plan.layouts)):
        rng = np.random.default_rng([seed, 7])
        views = layout_views(models, seed, rng, plan.range_m, plan.off_axis_rad, 20 * plan.views)
        for done, view in enumerate(views, start=1):
            into = samples.setdefault(view.target, Samples([], []))
            rgb = view.decoded.rgb
            for proposal in detect(rgb, models).proposals.get(view.target, []):
                if not proposal.above_threshold:
                    continue
                centroid = floor_centroid(view.decoded, models[view.target], proposal.box_px)
                if centroid is None:
                    continue
                if math.dist(centroid[:2], view.target_xy) <= HIT_M:
                    label = 1
                elif any(math.dist(centroid[:2], xy) <= HIT_M for xy in view.look_alikes_xy):
                    label = 0
                else:
                    continue
                into.crops.append(grey_crop(rgb, proposal.box_px))
                into.labels.append(label)
            if done >= plan.views:
                break
        if (k + 1) % 50 == 0 or k + 1 == plan.layouts:
            counts = ", ".join(
                f"{s} {sum(x.labels)}/{len(x.labels) - sum(x.labels)}" for s, x in sorted(samples.items())
            )
            log(f"shape stage: {k + 1}/{plan.layouts} layouts; object/look-alike crops: {counts}")
    return samples


def train_shape_stages(
    models_dir: str | Path, out_dir: str | Path, plan: ShapePlan = ShapePlan(), log: Callable[[str], None] = print
) -> dict:
    """Every model of ``models_dir`` written to ``out_dir`` with a shape stage fitted on its
    samples (a class with no crops of both kinds is written without one, and said so).
    Returns a summary per class."""
    models = load_models(models_dir)
    if not models:
        raise ValueError(f"no detector model files (*.npz) in {models_dir}")
    samples = shape_samples(models, plan, log)
    summary: dict[str, dict] = {}
    for symbol, model in sorted(models.items()):
        found = samples.get(symbol, Samples([], []))
        objects, look_alikes = sum(found.labels), len(found.labels) - sum(found.labels)
        entry: dict = {"object_crops": objects, "look_alike_crops": look_alikes}
        if objects and look_alikes:
            stage = fit_shape_stage(np.stack(found.crops), np.array(found.labels), plan.c, plan.blend)
            info = {
                **model.info,
                "shape_stage": {
                    "layouts": f"similar-colour seeds {plan.first_seed}-"
                    f"{plan.first_seed + plan.layouts - 1}, {plan.views} views each",
                    **entry,
                },
            }
            model = replace(model, shape=stage, info=info)
            entry["shape_stage"] = True
        else:
            entry["shape_stage"] = False
            info = {k: v for k, v in model.info.items() if k != "shape_stage"}
            model = replace(model, shape=None, info=info)
            log(f"shape stage: {symbol!r} has {objects} object and {look_alikes} look-alike crops; written without one")
        entry["path"] = str(save_model(model, Path(out_dir) / f"{symbol}.npz"))
        summary[symbol] = entry
    return summary
