"""Labelled camera images for detector training and evaluation, rendered with world_sim.

Not pure (world_sim drives pybullet): this is the offline tool that feeds the pure trainer in
``lab.gesturer_training.training``. It builds a private ``world_sim.sim.World`` from a
scenario (its own DIRECT pybullet client, no bus) and, per image, draws from the generator:
the GA's floor pose, which known objects are in view and where (range, bearing, heading), the
OA parked in view or away (clutter), and the light (direction, ambient, diffuse, shadows).
Boxes are the tight boxes of each object's segmentation mask; objects cut by the image border
or mostly hidden behind another are marked ``difficult`` (neither positives nor negatives,
ignored by the evaluation, as in PASCAL VOC). Truth is recorded per image for evaluation only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from agents.gesturer.perception.model import ClassModel
from lab.gesturer_training.training import LabelledImage
from world_sim.camera import Intrinsics
from world_sim.scenario import Scenario
from world_sim.sim import World

PARK_FAR_M = 60.0


@dataclass(frozen=True)
class RenderSettings:
    """Ranges of the random draws; distances are horizontal, camera to object centre."""

    width_px: int = 320
    height_px: int = 240
    min_range_m: float = 0.6
    max_range_m: float = 2.7
    bearing_margin_deg: float = 3.0
    p_empty: float = 0.08
    p_observer_in_view: float = 0.3
    max_objects: int = 6
    look_alikes_per_class: int = 0
    """Bodies per known object coloured like it (each channel within ``LOOK_ALIKE_COLOUR``)
    with another primitive shape: hard negatives for the HOG stage, whose per-cell
    chromaticity otherwise lets a class fire on anything of its colour about its size (a green
    box scored like the green ball). 0: none, and the random stream is the one without them."""
    p_look_alike: float = 1.0
    """Chance, per known object placed in an image, that one of its look-alikes is put in view
    too (0.5 with 2 per class made a weaker ball model than 1.0 with 3: docs/perception.md)."""


LOOK_ALIKE_COLOUR = 0.06
"""Largest difference per RGB channel between a look-alike and its object (0..1)."""


def with_look_alikes(
    scenario: Scenario, symbols: list[str], per_class: int, rng: np.random.Generator
) -> tuple[Scenario, dict[str, list[str]]]:
    """The scenario with ``per_class`` look-alikes of each of ``symbols`` parked far away, and
    their names by symbol. A look-alike takes the object's colour (jittered by up to
    LOOK_ALIKE_COLOUR per channel), a primitive shape the object does not have (in turn), a
    footprint 0.8 to 1.25 times the object's and a height 0.7 to 1.3 times (a sphere is round)."""
    objects = list(scenario.objects)
    names: dict[str, list[str]] = {}
    for symbol in symbols:
        spec = next(o for o in scenario.objects if o.symbol == symbol)
        shapes = [shape for shape in ("box", "cylinder", "sphere") if shape != spec.shape]
        for k in range(per_class):
            shape = shapes[k % len(shapes)]
            side = float(np.mean(spec.size_m[:2]) * rng.uniform(0.8, 1.25))
            height = side if shape == "sphere" else float(spec.size_m[2] * rng.uniform(0.7, 1.3))
            jitter = rng.uniform(-LOOK_ALIKE_COLOUR, LOOK_ALIKE_COLOUR, 3)
            rgb = np.clip(np.asarray(spec.color_rgba[:3]) + jitter, 0.0, 1.0)
            name = f"look-alike-{symbol}-{k + 1}"
            names.setdefault(symbol, []).append(name)
            objects.append(
                spec.model_copy(
                    update={
                        "symbol": name,
                        "shape": shape,
                        "mesh": None,
                        "mesh_rpy_rad": (0.0, 0.0, 0.0),
                        "size_m": (side, side, height),
                        "color_rgba": (*(float(c) for c in rgb), 1.0),
                        "pose": spec.pose.model_copy(
                            update={"x_m": PARK_FAR_M + 3.0 * len(objects), "y_m": -PARK_FAR_M}
                        ),
                    }
                )
            )
    return scenario.model_copy(update={"objects": objects}), names


@dataclass(frozen=True)
class RenderedSample:
    """A labelled image plus the truth the benchmark needs (never given to a detector)."""

    image: LabelledImage
    cam2world: np.ndarray
    intrinsics: Intrinsics
    centres_world: dict[str, np.ndarray]
    ranges_m: dict[str, float]


def _place_in_view(
    world: World,
    symbols: list[str],
    pose: tuple[float, float, float],
    settings: RenderSettings,
    hfov_deg: float,
    rng: np.random.Generator,
    already: dict[str, tuple[float, float]] | None = None,
) -> dict[str, tuple[float, float]]:
    """Random non-overlapping floor positions within the camera's horizontal field of view,
    clear of each other and of ``already`` placed objects; returns the new ones."""
    x0, y0, yaw0 = pose
    half = math.radians(hfov_deg / 2.0 - settings.bearing_margin_deg)
    placed: dict[str, tuple[float, float]] = dict(already or {})
    for symbol in symbols:
        radius = 0.5 * math.hypot(*world.object_size_m(symbol)[:2])
        for _ in range(30):
            rng_m = float(np.sqrt(rng.uniform(settings.min_range_m**2, settings.max_range_m**2)))
            bearing = float(rng.uniform(-half, half))
            x = x0 + 0.08 * math.cos(yaw0) + rng_m * math.cos(yaw0 + bearing)
            y = y0 + 0.08 * math.sin(yaw0) + rng_m * math.sin(yaw0 + bearing)
            clear = all(
                math.hypot(x - px, y - py) > radius + 0.5 * math.hypot(*world.object_size_m(other)[:2]) + 0.03
                for other, (px, py) in placed.items()
            )
            if clear:
                placed[symbol] = (x, y)
                world.set_object_pose(symbol, x, y, float(rng.uniform(-math.pi, math.pi)), check=False)
                break
    return {symbol: xy for symbol, xy in placed.items() if already is None or symbol not in already}


def _boxes(frame, world: World, symbols: list[str]) -> tuple[dict, frozenset, dict]:
    height, width = frame.rgb.shape[:2]
    boxes, difficult, areas = {}, set(), {}
    for symbol in symbols:
        mask = frame.segmentation == world.object_uid(symbol)
        count = int(mask.sum())
        if count == 0:
            continue
        ys, xs = np.nonzero(mask)
        box = (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
        boxes[symbol] = box
        areas[symbol] = count
        if box[0] <= 0 or box[1] <= 0 or box[2] >= width or box[3] >= height or count < 25:
            difficult.add(symbol)
    return boxes, frozenset(difficult), areas


def render_samples(
    scenario: Scenario,
    count: int,
    rng: np.random.Generator,
    settings: RenderSettings = RenderSettings(),
    symbols: list[str] | None = None,
    progress: Callable[[int, int], None] = lambda done, total: None,
) -> Iterator[RenderedSample]:
    """Yield ``count`` labelled renders of the scenario's known objects in random layouts
    (with their look-alikes, labelled by their own names, when the settings ask for them)."""
    known = list(symbols if symbols is not None else scenario.gesturer.known_symbols)
    look_alikes: dict[str, list[str]] = {}
    if settings.look_alikes_per_class > 0:
        scenario, look_alikes = with_look_alikes(scenario, known, settings.look_alikes_per_class, rng)
    with World.from_scenario(scenario) as world:
        ga, oa = world.gesturer_id, world.observer_id
        everything = list(world.object_symbols)
        ws = scenario.workspace
        intrinsics = world.camera_intrinsics(ga, settings.width_px, settings.height_px)
        hfov = scenario.gesturer.camera.hfov_deg
        for index in range(count):
            for k, symbol in enumerate(everything):
                world.set_object_pose(symbol, PARK_FAR_M + 2.0 * k, PARK_FAR_M, 0.0, check=False)
            pose = (
                float(rng.uniform(ws.x_min_m, ws.x_max_m)),
                float(rng.uniform(ws.y_min_m, ws.y_max_m)),
                float(rng.uniform(-math.pi, math.pi)),
            )
            world.set_robot_pose(ga, *pose, check=False)
            n = (
                0
                if rng.random() < settings.p_empty
                else int(rng.integers(1, min(settings.max_objects, len(known)) + 1))
            )
            chosen = list(rng.permutation(known)[:n])
            placed = _place_in_view(world, chosen, pose, settings, hfov, rng)
            if look_alikes:
                alike = [
                    look_alikes[s][int(rng.integers(len(look_alikes[s])))]
                    for s in placed
                    if rng.random() < settings.p_look_alike
                ]
                placed |= _place_in_view(world, alike, pose, settings, hfov, rng, already=placed)
            if rng.random() < settings.p_observer_in_view:
                bearing = float(rng.uniform(-0.4, 0.4))
                dist = float(rng.uniform(1.2, 3.0))
                world.set_robot_pose(
                    oa,
                    pose[0] + dist * math.cos(pose[2] + bearing),
                    pose[1] + dist * math.sin(pose[2] + bearing),
                    float(rng.uniform(-math.pi, math.pi)),
                    check=False,
                )
            else:
                world.set_robot_pose(oa, -PARK_FAR_M, -PARK_FAR_M, 0.0, check=False)
            world.set_lighting(
                direction=(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(0.3, 1.5))),
                ambient=float(rng.uniform(0.35, 0.8)),
                diffuse=float(rng.uniform(0.25, 0.7)),
                shadows=bool(rng.random() < 0.7),
            )
            cam2world = world.camera_pose(ga)
            frame = world.render_view(cam2world, intrinsics, segmentation=True)
            boxes, difficult, _ = _boxes(frame, world, list(placed))
            centres = {s: world.object_centroid_world(s) for s in boxes}
            ranges = {s: float(math.hypot(*(centres[s][:2] - cam2world[:2, 3]))) for s in boxes}
            progress(index + 1, count)
            yield RenderedSample(
                image=LabelledImage(rgb=frame.rgb, boxes=boxes, difficult=difficult),
                cam2world=cam2world,
                intrinsics=intrinsics,
                centres_world=centres,
                ranges_m=ranges,
            )


# ---------------------------------------------------------------- training and benchmark


@dataclass(frozen=True)
class TrainPlan:
    """How much to render. Seeds of training, validation and test sets never overlap."""

    train_images: int = 500
    validation_images: int = 300
    seed: int = 0
    workers: int = 2
    symbols: tuple[str, ...] | None = None
    """Train only these known symbols (default: all of ``gesturer.known_symbols``)."""
    svm_c: float | None = None
    """The SVM's C (default: ``TrainingConfig.svm_c``)."""
    colour_images: int = 600
    """Rendered images (a stream of their own) the colour stage is fitted on."""
    colour_c: float = 1.0
    """The colour stage's logistic-regression C."""
    colour_only_from: str | None = None
    """Fit only the colour stage onto the HOG stages of the model files in this directory
    (format version 1 or 2; no HOG training)."""
    look_alikes_per_class: int = 0
    """Look-alikes per known object in the HOG training renders (``RenderSettings``); the
    validation and colour-fit renders have none."""


_WORKER_DATA: dict = {}
"""Per-worker copy of the rendered images, filled once by the pool initializer."""


def _init_worker(images: list, validation: list) -> None:
    _WORKER_DATA["images"], _WORKER_DATA["validation"] = images, validation


def _train_one(job: tuple[str, float, int, float | None]) -> tuple[str, tuple[ClassModel, list[str]]]:
    """Worker entry point: train one class (pure code) and return its model."""
    from lab.gesturer_training.training import TrainingConfig, train_class

    symbol, height_m, seed, svm_c = job
    images, validation = _WORKER_DATA["images"], _WORKER_DATA["validation"]
    lines: list[str] = []
    config = TrainingConfig() if svm_c is None else TrainingConfig(svm_c=svm_c)
    model = train_class(
        symbol, images, validation, height_m, np.random.default_rng(seed), config, progress=lines.append
    )
    return symbol, (model, lines)


def train_models(
    scenario: Scenario, out_dir, plan: TrainPlan = TrainPlan(), log: Callable[[str], None] = print
) -> dict:
    """Render, train every known symbol of the scenario, write ``<symbol>.npz`` into ``out_dir``.

    Streams of ``plan.seed``: 1 HOG training, 2 validation (thresholds), 4 colour stage.
    With ``plan.colour_only_from`` the HOG stages are read from there and only the colour
    stage is fitted (and the thresholds recalibrated).
    """
    import time
    from pathlib import Path

    from agents.gesturer.perception.model import save_model

    started = time.perf_counter()
    out_dir = Path(out_dir)
    symbols = list(plan.symbols or scenario.gesturer.known_symbols)
    unknown = [s for s in symbols if s not in scenario.gesturer.known_symbols]
    if unknown:
        raise ValueError(f"--symbols {unknown} are not in gesturer.known_symbols {scenario.gesturer.known_symbols}")
    missing = [s for s in symbols if s not in {o.symbol for o in scenario.objects}]
    if missing:
        raise ValueError(f"gesturer.known_symbols {missing} are not objects of scenario {scenario.name!r}")

    def report(done: int, total: int) -> None:
        if done % 50 == 0 or done == total:
            log(f"rendered {done}/{total} images ({time.perf_counter() - started:.0f} s)")

    known = list(scenario.gesturer.known_symbols)

    def rendered(count: int, stream: int, settings: RenderSettings = RenderSettings()) -> list:
        return [
            s.image
            for s in render_samples(
                scenario, count, np.random.default_rng([plan.seed, stream]), settings, symbols=known, progress=report
            )
        ]

    validation = rendered(plan.validation_images, 2)
    if plan.colour_only_from is not None:
        from agents.gesturer.perception.model import load_models

        models = load_models(plan.colour_only_from, symbols, hog_only=True)
        log(f"read the HOG stages of {sorted(models)} from {plan.colour_only_from}")
    else:
        train = rendered(plan.train_images, 1, RenderSettings(look_alikes_per_class=plan.look_alikes_per_class))
        models = _train_hog(scenario, symbols, train, validation, plan, log, started)
    models = _fit_colour(models, rendered(plan.colour_images, 4), validation, plan, log)
    written = {}
    for symbol, model in models.items():
        written[symbol] = str(save_model(model, out_dir / f"{symbol}.npz"))
    log(f"wrote {len(written)} models to {out_dir} in {time.perf_counter() - started:.0f} s")
    return {"models": written, "train_s": time.perf_counter() - started}


def _fit_colour(models: dict, images: list, validation: list, plan: TrainPlan, log: Callable[[str], None]) -> dict:
    """The colour stage of every model (pure code in ``perception.colour_training``)."""
    from lab.gesturer_training.colour_training import fit_colour_stages

    log(f"fitting the colour stage on {len(images)} images, thresholds on {len(validation)}")
    return fit_colour_stages(models, images, validation, c=plan.colour_c, progress=log)


def _train_hog(
    scenario: Scenario,
    symbols: list[str],
    train: list,
    validation: list,
    plan: TrainPlan,
    log: Callable[[str], None],
    started: float,
) -> dict:
    """The HOG stage of every symbol, trained in ``plan.workers`` processes."""
    import time
    from concurrent.futures import ProcessPoolExecutor

    heights = {o.symbol: o.size_m[2] for o in scenario.objects}
    jobs = [(s, heights[s], plan.seed * 1000 + k, plan.svm_c) for k, s in enumerate(symbols)]
    models = {}
    if plan.workers > 1:
        with ProcessPoolExecutor(
            max_workers=plan.workers, initializer=_init_worker, initargs=(train, validation)
        ) as pool:
            results = pool.map(_train_one, jobs)
            for symbol, (model, lines) in results:
                models[symbol] = model
                for line in lines:
                    log(line)
                log(f"trained {symbol} ({time.perf_counter() - started:.0f} s)")
    else:
        _init_worker(train, validation)
        for job in jobs:
            symbol, (model, lines) = _train_one(job)
            models[symbol] = model
            for line in lines:
                log(line)
    return models


@dataclass(frozen=True)
class BenchPlan:
    """The held-out test set: its size, seed (disjoint from training streams) and range;
    ``range_images`` more, with objects up to 5 m away, for the recall by range."""

    test_images: int = 200
    seed: int = 12345
    max_range_m: float = 2.5
    timing_frames: int = 40
    range_images: int = 150
    look_alike_layouts: int = 60
    """Similar-colour layouts for ``look_alike_choice`` (lab/gesturer_training/look_alikes.py); 0: none."""


def _evaluation_images(scenario: Scenario, count: int, seed: int, settings: RenderSettings) -> list:
    from lab.gesturer_training.evaluation import EvaluationImage

    out = []
    for sample in render_samples(scenario, count, np.random.default_rng([seed, 3]), settings):
        out.append(
            EvaluationImage(
                rgb=sample.image.rgb,
                boxes=sample.image.boxes,
                difficult=sample.image.difficult,
                centres_m=sample.centres_world,
                ranges_m=sample.ranges_m,
                camera_matrix=sample.intrinsics.matrix,
                cam2frame=sample.cam2world,
            )
        )
    return out


def _median_detect_ms(images: list, models: dict, frames: int) -> float:
    """Median wall time of ``detect`` per frame (the median resists other load on the machine)."""
    import time

    from agents.gesturer.perception.detector import detect

    detect(images[0].rgb, models)
    times = []
    for k in range(frames):
        started = time.perf_counter()
        detect(images[k % len(images)].rgb, models)
        times.append(time.perf_counter() - started)
    return 1000.0 * float(np.median(times))


def _median_dense_ms(images: list, models: dict, frames: int) -> float:
    """The same-process baseline: every class scored densely at every position and level with
    the distance transform (``detector.score_level``), no cascade."""
    import time

    from agents.gesturer.perception.detector import needed_levels, score_level, search_levels
    from agents.gesturer.perception.features import build_pyramid

    model_list = list(models.values())
    times = []
    for k in range(frames):
        rgb = images[k % len(images)].rgb
        started = time.perf_counter()
        pyramid = build_pyramid(rgb, needed_levels(model_list, rgb.shape[1]))
        for level in sorted({lvl for m in model_list for lvl in search_levels(m, rgb.shape[1])}):
            views = [v for m in model_list if level in search_levels(m, rgb.shape[1]) for v in m.views]
            score_level(pyramid, level, views)
        times.append(time.perf_counter() - started)
    return 1000.0 * float(np.median(times))


def run_benchmark(
    scenario: Scenario,
    models_dir,
    plan: BenchPlan = BenchPlan(),
    log: Callable[[str], None] = print,
    figure: str | None = None,
) -> dict:
    """AP per class, localization error and detection time on a fresh rendered test set, the
    recall per class by range (``recall_by_range``: bins up to 2.5, 3.5 and 5 m), and where the
    class's detection lands among objects coloured like it (``look_alike_choice``)."""
    from agents.gesturer.perception.model import load_models
    from lab.gesturer_training.evaluation import RANGE_EDGES_M, evaluate, recall_by_range

    models = load_models(models_dir, list(scenario.gesturer.known_symbols))
    log(f"rendering {plan.test_images} held-out images (seed {plan.seed})")
    test = _evaluation_images(scenario, plan.test_images, plan.seed, RenderSettings(max_range_m=plan.max_range_m + 0.2))
    log("detecting")
    result = evaluate(test, models, plan.max_range_m)
    errors, ranges = result.loc_errors_m, result.loc_ranges_m
    near_2m = errors[(ranges > 1.75) & (ranges < 2.25)]
    big = _evaluation_images(
        scenario, max(4, plan.timing_frames // 4), plan.seed + 1, RenderSettings(width_px=640, height_px=480)
    )
    five = dict(list(models.items())[:5])
    log(f"rendering {plan.range_images} images with objects up to {RANGE_EDGES_M[-1]:g} m for the recall by range")
    far = _evaluation_images(
        scenario, plan.range_images, plan.seed + 2, RenderSettings(min_range_m=0.6, max_range_m=RANGE_EDGES_M[-1])
    )
    by_range = recall_by_range(far, models)
    choice = None
    if plan.look_alike_layouts > 0:
        from lab.gesturer_training.look_alikes import LookAlikePlan, look_alike_choice

        log(f"{plan.look_alike_layouts} similar-colour layouts for the choice among look-alikes")
        choice = look_alike_choice(models, LookAlikePlan(layouts=plan.look_alike_layouts), log)
    log("timing")
    detect_ms = _median_detect_ms(test, models, plan.timing_frames)
    dense_ms = _median_dense_ms(test, models, 3)
    out = {
        "ap_per_class": {s: round(v, 4) for s, v in result.ap_per_class.items()},
        "ap_min": round(min(result.ap_per_class.values()), 4),
        "loc_err_median_m": round(float(np.median(errors)), 4) if errors.size else None,
        "loc_err_p90_m": round(float(np.percentile(errors, 90)), 4) if errors.size else None,
        "loc_err_median_at_2m_m": round(float(np.median(near_2m)), 4) if near_2m.size else None,
        "loc_sigma_median_m": round(float(np.median(result.loc_sigmas_m)), 4) if errors.size else None,
        "detect_ms_320": round(detect_ms, 2),
        "detect_ms_640": round(_median_detect_ms(big, models, max(4, plan.timing_frames // 4)), 2),
        "detect_ms_320_five_classes": round(_median_detect_ms(test, five, plan.timing_frames), 2),
        "dense_ms_320": round(dense_ms, 2),
        "cascade_speedup_vs_dense": round(dense_ms / detect_ms, 2),
        "recall_by_range": by_range,
        "look_alike_choice": choice,
        "n_classes": len(models),
        "n_objects": result.n_objects,
        "n_test_images": len(test),
        "max_range_m": plan.max_range_m,
    }
    start_rgb, out["start_pose"] = start_pose_check(scenario, models)
    if figure:
        from lab.gesturer_training.figures import detection_figure

        detection_figure([start_rgb] + [t.rgb for t in test[:5]], models, figure)
        out["figure"] = figure
    return out


def start_pose_check(scenario: Scenario, models: dict) -> tuple[np.ndarray, dict]:
    """Detect and localize from the GA's start pose in the scenario as written; per known
    symbol: detected or not, and the localization error against truth (for the benchmark)."""
    from agents.gesturer.perception.detector import detect
    from agents.gesturer.perception.localization import localize_box

    with World.from_scenario(scenario) as world:
        frame = world.render(world.gesturer_id)
        result = detect(frame.rgb, models)
        report = {}
        for symbol in models:
            if symbol not in result.best:
                report[symbol] = {"detected": False}
                continue
            found = result.best[symbol]
            estimate = localize_box(found.box_px, models[symbol].height_m, frame.intrinsics.matrix, frame.cam2world)
            truth = world.object_centroid_world(symbol)
            report[symbol] = {
                "detected": True,
                "score": round(found.score, 3),
                "loc_err_m": round(float(np.linalg.norm(estimate.centroid_m[:2] - truth[:2])), 4),
                "range_m": round(float(np.linalg.norm(truth[:2] - frame.cam2world[:2, 3])), 3),
                "sigma_xy_m": round(estimate.sigma_xy_m, 4),
            }
    return frame.rgb, report
