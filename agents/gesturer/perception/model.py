"""Detector model files: one small versioned ``.npz`` per object class.

A class model is a mixture of viewpoint-specific deformable part models (the paper trains
"a small number of DPM models from distinct viewpoints"). Each view has a root filter on a
pyramid level, part filters on the level with cells of half the size, quadratic deformation
costs per part (eq 2), a bias, and a bounding-box regressor. The class carries a calibrated
score threshold and the object's height (localization needs it).

A class may also carry a colour stage (``colour.ColourStage``, an addition to the paper's
detector) that rescores its best HOG proposals; with it, the threshold applies to the colour
stage's score.

The file holds the arrays plus one JSON metadata string with ``format_version``; reading a
file of a version this code does not know raises ``ModelVersionError`` telling what to do.
Version 2 added the optional colour stage and nothing else: a version-1 file reads as a model
without one (``READABLE_VERSIONS``). Version 3 added the optional shape stage
(``shape_stage.ShapeStage``) and nothing else. ``load_model(path, hog_only=True)`` drops the
colour and shape stages (and restores the HOG threshold), for ``anchoring train-detector
--colour-only``, which fits a new colour stage onto existing HOG filters.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.gesturer.perception.colour import FEATURE_NAMES, N_COLOUR_BINS, ColourStage
from agents.gesturer.perception.features import N_CHANNELS
from agents.gesturer.perception.shape_stage import FEATURE_KIND, N_FEATURES, ShapeStage

MODEL_FORMAT_VERSION = 3
READABLE_VERSIONS = (1, 2, 3)
"""Versions this code reads: 2 is 1 plus an optional colour stage (same HOG layout), 3 is 2
plus an optional shape stage."""
PART_SHAPE = (4, 4)
"""All part filters are 4 x 4 cells at the part level, so one level's parts batch together."""
PART_RADIUS = 2
"""Parts move at most this many part-level cells from their anchor in each axis (one root cell)."""


class ModelFileError(ValueError):
    """A model file that cannot be read or is inconsistent; the message names the file."""


class ModelVersionError(ModelFileError):
    """A model file written by another format version of this code."""


@dataclass(frozen=True)
class PartFilter:
    """``weights`` (4, 4, N_CHANNELS); ``anchor_rc`` is the part's top-left cell at the part
    level relative to twice the root's top-left cell. Placing it ``d = (dy, dx)`` cells away
    from the anchor costs ``quad_yx . d**2 + lin_yx . d`` (``quad_yx`` > 0)."""

    weights: np.ndarray
    anchor_rc: tuple[int, int]
    quad_yx: tuple[float, float]
    lin_yx: tuple[float, float]


@dataclass(frozen=True)
class ViewModel:
    """One viewpoint: ``root`` (rows, cols, N_CHANNELS) filter, parts, bias and a box regressor.

    ``box_regression`` (1 + 2 * n_parts, 4) maps [1, part-centre offsets / root size] to the
    edges' offsets (x0, y0, x1, y1) / root size; all zeros means the root box is used as is.
    """

    root: np.ndarray
    parts: tuple[PartFilter, ...]
    bias: float
    box_regression: np.ndarray

    @property
    def root_shape(self) -> tuple[int, int]:
        return int(self.root.shape[0]), int(self.root.shape[1])


@dataclass(frozen=True)
class ClassModel:
    """All views of one object class, with the search range and the calibrated threshold.

    ``root_levels`` is the inclusive range of pyramid levels searched for roots at the training
    image width ``train_width_px``; other widths shift it by log2(width / train_width_px).
    """

    symbol: str
    views: tuple[ViewModel, ...]
    threshold: float
    height_m: float
    root_levels: tuple[int, int]
    train_width_px: int
    base_cell_px: float = 2.0
    phases: int = 2
    info: dict = field(default_factory=dict)
    colour: ColourStage | None = None
    """The colour stage rescoring the best proposals; None: HOG scores only."""
    shape: ShapeStage | None = None
    """The shape stage ranking the proposals above threshold; None: their DPM scores rank them."""


def save_model(model: ClassModel, path: str | Path) -> Path:
    """Write ``model`` to ``path`` (a ``.npz``); returns the path written."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {}
    views_meta = []
    for v, view in enumerate(model.views):
        arrays[f"v{v}_root"] = view.root.astype(np.float32)
        arrays[f"v{v}_box_regression"] = view.box_regression.astype(np.float32)
        for p, part in enumerate(view.parts):
            arrays[f"v{v}_p{p}"] = part.weights.astype(np.float32)
        views_meta.append(
            {
                "bias": float(view.bias),
                "parts": [
                    {"anchor_rc": list(part.anchor_rc), "quad_yx": list(part.quad_yx), "lin_yx": list(part.lin_yx)}
                    for part in view.parts
                ],
            }
        )
    colour_meta = None
    if model.colour is not None:
        stage = model.colour
        arrays["colour_pixel_table"] = np.asarray(stage.pixel_table, np.float32)
        for name in ("mean", "scale", "weights"):
            arrays[f"colour_{name}"] = np.asarray(getattr(stage, name), np.float64)
        colour_meta = {"intercept": float(stage.intercept), "features": list(FEATURE_NAMES), "n_bins": N_COLOUR_BINS}
    shape_meta = None
    if model.shape is not None:
        for name in ("mean", "scale", "weights"):
            arrays[f"shape_{name}"] = np.asarray(getattr(model.shape, name), np.float64)
        shape_meta = {
            "intercept": float(model.shape.intercept),
            "blend": float(model.shape.blend),
            "features": FEATURE_KIND,
            "n_features": N_FEATURES,
        }
    meta = {
        "format_version": MODEL_FORMAT_VERSION,
        "symbol": model.symbol,
        "threshold": float(model.threshold),
        "height_m": float(model.height_m),
        "root_levels": list(model.root_levels),
        "train_width_px": int(model.train_width_px),
        "base_cell_px": float(model.base_cell_px),
        "phases": int(model.phases),
        "n_channels": N_CHANNELS,
        "views": views_meta,
        "colour": colour_meta,
        "shape": shape_meta,
        "info": model.info,
    }
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as handle:
        np.savez_compressed(handle, allow_pickle=False, **arrays)  # plain arrays, as np.load reads them
    return path


def load_model(path: str | Path, hog_only: bool = False) -> ClassModel:
    """Read a model file; ModelVersionError on another format version, ModelFileError otherwise.

    ``hog_only``: read only the HOG stage; the colour and shape stages are dropped and the
    threshold is the HOG one (what ``--colour-only`` training starts from; fit the shape stage
    again afterwards with `anchoring train-shape-stage`).
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError) as error:
        raise ModelFileError(f"{path}: not a readable detector model file ({error})") from None
    if "meta" not in arrays:
        raise ModelFileError(f"{path}: no metadata; not a detector model file")
    try:
        meta = json.loads(arrays["meta"].tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ModelFileError(f"{path}: metadata is not JSON ({error})") from None
    version = meta.get("format_version")
    if version not in READABLE_VERSIONS:
        raise ModelVersionError(
            f"{path}: detector model format version {version!r}, but this code reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}; retrain with `anchoring train-detector --scenario S --out DIR`"
        )
    if meta.get("n_channels") != N_CHANNELS:
        raise ModelFileError(f"{path}: {meta.get('n_channels')} feature channels, this code computes {N_CHANNELS}")
    try:
        views = []
        for v, view_meta in enumerate(meta["views"]):
            parts = tuple(
                PartFilter(
                    weights=arrays[f"v{v}_p{p}"],
                    anchor_rc=(int(pm["anchor_rc"][0]), int(pm["anchor_rc"][1])),
                    quad_yx=(float(pm["quad_yx"][0]), float(pm["quad_yx"][1])),
                    lin_yx=(float(pm["lin_yx"][0]), float(pm["lin_yx"][1])),
                )
                for p, pm in enumerate(view_meta["parts"])
            )
            views.append(
                ViewModel(
                    root=arrays[f"v{v}_root"],
                    parts=parts,
                    bias=float(view_meta["bias"]),
                    box_regression=arrays[f"v{v}_box_regression"],
                )
            )
        return ClassModel(
            symbol=str(meta["symbol"]),
            views=tuple(views),
            threshold=_threshold(meta, hog_only),
            height_m=float(meta["height_m"]),
            root_levels=(int(meta["root_levels"][0]), int(meta["root_levels"][1])),
            train_width_px=int(meta["train_width_px"]),
            base_cell_px=float(meta["base_cell_px"]),
            phases=int(meta["phases"]),
            info=dict(meta.get("info", {})),
            colour=None if hog_only else _colour_stage(meta.get("colour"), arrays, path),
            shape=None if hog_only else _shape_stage(meta.get("shape"), arrays, path),
        )
    except ModelFileError:
        raise
    except (KeyError, IndexError, TypeError, ValueError) as error:
        raise ModelFileError(f"{path}: inconsistent model file ({error!r})") from None


def _threshold(meta: dict, hog_only: bool) -> float:
    """The class threshold; for the HOG stage alone of a file with a colour stage, the HOG one."""
    if hog_only and meta.get("colour") is not None:
        return float(meta["info"]["hog_threshold"])
    return float(meta["threshold"])


def _shape_stage(shape_meta: dict | None, arrays: dict, path: Path) -> ShapeStage | None:
    if shape_meta is None:
        return None
    if shape_meta["features"] != FEATURE_KIND or int(shape_meta["n_features"]) != N_FEATURES:
        raise ModelFileError(
            f"{path}: shape stage over {shape_meta['features']!r} ({shape_meta['n_features']} values); "
            f"this code computes {FEATURE_KIND!r} ({N_FEATURES}): refit it with `anchoring train-shape-stage`"
        )
    stage = ShapeStage(
        mean=arrays["shape_mean"],
        scale=arrays["shape_scale"],
        weights=arrays["shape_weights"],
        intercept=float(shape_meta["intercept"]),
        blend=float(shape_meta["blend"]),
    )
    arrays_ok = all(getattr(stage, name).shape == (N_FEATURES,) for name in ("mean", "scale", "weights"))
    if not arrays_ok or not all(np.isfinite(getattr(stage, n)).all() for n in ("mean", "scale", "weights")):
        raise ModelFileError(f"{path}: shape stage arrays are not {N_FEATURES} finite values each")
    if (stage.scale <= 0.0).any() or not np.isfinite([stage.intercept, stage.blend]).all():
        raise ModelFileError(f"{path}: shape stage with a scale <= 0 or a non-finite intercept or blend")
    return stage


def _colour_stage(colour_meta: dict | None, arrays: dict, path: Path) -> ColourStage | None:
    if colour_meta is None:
        return None
    if list(colour_meta["features"]) != list(FEATURE_NAMES) or int(colour_meta["n_bins"]) != N_COLOUR_BINS:
        raise ModelFileError(
            f"{path}: colour stage with features {colour_meta['features']} and "
            f"{colour_meta['n_bins']} bins; this code computes {list(FEATURE_NAMES)}, {N_COLOUR_BINS}"
        )
    return ColourStage(
        pixel_table=arrays["colour_pixel_table"],
        mean=arrays["colour_mean"],
        scale=arrays["colour_scale"],
        weights=arrays["colour_weights"],
        intercept=float(colour_meta["intercept"]),
    )


def load_models(
    directory: str | Path, symbols: list[str] | None = None, hog_only: bool = False
) -> dict[str, ClassModel]:
    """Load ``<symbol>.npz`` for each symbol (or every ``*.npz``) in ``directory``
    (``hog_only``: see ``load_model``)."""
    directory = Path(directory)
    paths = (
        [directory / f"{symbol}.npz" for symbol in symbols] if symbols is not None else sorted(directory.glob("*.npz"))
    )
    missing = [str(path) for path in paths if not path.exists()]
    if missing:
        raise ModelFileError(f"no detector model file: {', '.join(missing)}")
    models = [load_model(path, hog_only) for path in paths]
    return {model.symbol: model for model in models}


def shipped_models_dir() -> Path:
    """The directory of the models trained for the demo scenario (agents/gesturer/models)."""
    return Path(__file__).resolve().parent.parent / "models"
