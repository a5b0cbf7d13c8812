"""The gesture-detection calibration experiment (paper Sec. V-B, Fig. 4).

The GA stands at the origin facing +x. The OA is put at each distance d (0.1 to 1.4 m every
0.1 m, GA centre to OA base centre, the quantity the observation planner's cells use) and
view direction alpha (every 22.5 deg; the bearing of the OA in the GA's frame,
counter-clockwise, 0 = in front: the Planning core's convention), facing the GA, turned
towards the target by up to 15 deg (more would lose the GA from the 57 deg view when near).
Ten trials per (d, alpha) and
arm, each with its own seeded object layout, target and sensor noise: 4480 trials.

A trial: two frames with the arms down (the reference, taken at GestureStart), the arm
pointed at the target by the world's kinematics, one frame during the gesture; then the
observer's perception (agents.observer.perception) on those frames, with the GA's pose as
the positioning system reports it.

Scoring (truth is used here and only here):
- ``success`` (what the detection GP is fitted on): the gesture was seen and its ray, run
  through the same selection rule against the true centroids of the objects, picks the
  target. This is P(D) alone: whether the target is in the OA's view is P(O), the separate
  FOV-overlap model of eq 12, and eq 9 treats the two as independent.
- ``pipeline_correct``: the full pipeline (the OA's own clusters) selected the target's
  cluster. Used for ``selection_accuracy``.
"""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, fields
from multiprocessing import get_context
from pathlib import Path

import numpy as np

DISTANCES_M: tuple[float, ...] = tuple(round(0.1 * i, 1) for i in range(1, 15))
DIRECTIONS_DEG: tuple[float, ...] = tuple(22.5 * i for i in range(16))
TRIALS_PER_CELL = 10
ARMS: tuple[str, str] = ("right", "left")
TICKS_PER_TRIAL = 3
MAX_TURN_TO_TARGET_DEG = 15.0
PARKED_XY_M = ((1.8, 1.8), (-1.8, 1.8), (-1.8, -1.8), (1.8, -1.8), (1.8, 0.0), (-1.8, 0.0))


@dataclass(frozen=True)
class TrialSpec:
    """One trial: where the OA is, which arm, the object layout and the target."""

    index: int
    distance_m: float
    direction_deg: float
    arm: str
    repeat: int
    layout: tuple[tuple[str, float, float, float], ...]  # (symbol, x_m, y_m, yaw_rad) near the GA
    target: str


@dataclass(frozen=True)
class TrialResult:
    """One trial's outcome; angles in degrees, distances in metres."""

    index: int
    distance_m: float
    direction_deg: float
    arm: str
    repeat: int
    target: str
    success: bool
    seen: bool
    failure: str
    confidence: float
    ray_error_deg: float
    target_in_view: bool
    pipeline_outcome: str
    pipeline_correct: bool
    selected_probability: float
    runner_up_probability: float
    gesture_ms: float


def trial_grid(seed: int, symbols: tuple[str, ...], objects_near: int = 4) -> list[TrialSpec]:
    """All trials in a fixed order; each layout is seeded by (seed, trial index)."""
    specs = []
    index = 0
    for distance_m in DISTANCES_M:
        for direction_deg in DIRECTIONS_DEG:
            for repeat in range(TRIALS_PER_CELL):
                for arm in ARMS:
                    rng = np.random.default_rng([seed, index])
                    layout, target = sample_layout(rng, symbols, objects_near, arm)
                    specs.append(TrialSpec(index, distance_m, direction_deg, arm, repeat, layout, target))
                    index += 1
    return specs


def sample_layout(
    rng: np.random.Generator, symbols: tuple[str, ...], count: int, arm: str
) -> tuple[tuple[tuple[str, float, float, float], ...], str]:
    """``count`` objects in front of the GA (bearing within +-80 deg, 0.35 to 0.95 m out),
    at least 0.25 m and 25 deg apart so the pointing itself is never ambiguous; the target
    is on the arm's side, as the gesturer chooses its arm (issue 6)."""
    chosen = rng.choice(len(symbols), size=min(count, len(symbols)), replace=False)
    placed: list[tuple[float, float]] = []
    while len(placed) < len(chosen):
        bearing = rng.uniform(-math.radians(80.0), math.radians(80.0))
        radius = rng.uniform(0.35, 0.95)
        x, y = radius * math.cos(bearing), radius * math.sin(bearing)
        far_enough = all(math.dist((x, y), p) >= 0.25 for p in placed)
        apart = all(abs(bearing - math.atan2(p[1], p[0])) >= math.radians(25.0) for p in placed)
        if far_enough and apart:
            placed.append((x, y))
    layout = tuple(
        (symbols[i], float(x), float(y), float(rng.uniform(-math.pi, math.pi))) for i, (x, y) in zip(chosen, placed)
    )
    side = [entry for entry in layout if (entry[2] <= 0.05 if arm == "right" else entry[2] >= -0.05)]
    candidates = side if side else list(layout)
    target = candidates[int(rng.integers(len(candidates)))][0]
    return layout, target


class TrialRunner:
    """One world and one perception configuration. Trials are fastest in increasing index
    order; an earlier trial than the last one run rebuilds the world (its clock cannot go
    back, and each trial's sensor noise is keyed on its own simulation time)."""

    def __init__(self, scenario_path: str, seed: int, width_px: int = 320, height_px: int = 240) -> None:
        from agents.observer.perception.params import PerceptionParams
        from world_sim.scenario import load_scenario

        self.scenario = load_scenario(scenario_path)
        self.seed = seed
        self.params = PerceptionParams()
        self.size = (width_px, height_px)
        self.world = self._new_world()

    def _new_world(self):
        from world_sim.sim import World

        world = World.from_scenario(self.scenario, seed=self.seed)
        world.set_robot_pose(world.gesturer_id, 0.0, 0.0, 0.0, check=False)
        return world

    def close(self) -> None:
        self.world.close()

    def _arrange(self, spec: TrialSpec) -> None:
        world = self.world
        near = {symbol for symbol, *_ in spec.layout}
        parked = iter(PARKED_XY_M)
        for symbol in world.object_symbols:
            if symbol not in near:
                x, y = next(parked)
                world.set_object_pose(symbol, x, y, 0.0, check=False)
        for symbol, x, y, yaw in spec.layout:
            world.set_object_pose(symbol, x, y, yaw, check=False)
        alpha = math.radians(spec.direction_deg)
        oa_xy = np.array([spec.distance_m * math.cos(alpha), spec.distance_m * math.sin(alpha)])
        # Face the GA, turned towards the target by at most MAX_TURN_TO_TARGET_DEG so the GA
        # stays well inside the 57 deg field of view.
        to_ga = math.atan2(-oa_xy[1], -oa_xy[0])
        target_xy = world.object_centroid_world(spec.target)[:2]
        to_target = math.atan2(target_xy[1] - oa_xy[1], target_xy[0] - oa_xy[0])
        turn = (to_target - to_ga + math.pi) % (2.0 * math.pi) - math.pi
        limit = math.radians(MAX_TURN_TO_TARGET_DEG)
        heading = to_ga + min(max(turn, -limit), limit)
        world.set_robot_pose(world.observer_id, float(oa_xy[0]), float(oa_xy[1]), heading, check=False)

    def run(self, spec: TrialSpec) -> TrialResult:
        import time

        from agents.observer.perception.pipeline import ObservationOutcome, gesture_reference, observe_frame
        from agents.observer.perception.selection import select_pointed
        from lab.observer_calibration.sim_access import (
            advance_to_tick,
            in_view,
            point_arm_at,
            positioning_pose,
            rest_arms,
            to_rgbd_frame,
        )

        first_tick = spec.index * TICKS_PER_TRIAL + 1
        if first_tick <= self.world.tick_index:
            self.world.close()
            self.world = self._new_world()
        world, params = self.world, self.params
        oa = world.observer_id
        self._arrange(spec)
        rest_arms(world)
        before = []
        for tick in (first_tick, first_tick + 1):
            advance_to_tick(world, tick)
            before.append(to_rgbd_frame(world.render(oa, *self.size)))
        target_m = world.object_centroid_world(spec.target)
        point_arm_at(world, spec.arm, target_m)
        advance_to_tick(world, first_tick + 2)
        during = to_rgbd_frame(world.render(oa, *self.size))
        ga_pose = positioning_pose(world, world.gesturer_id)
        rng = np.random.default_rng([spec.index, 7])

        reference = gesture_reference(before, ga_pose, params, rng)
        start = time.perf_counter()
        segmentation, detection = observe_frame(reference, during, ga_pose, params, rng)
        gesture_ms = (time.perf_counter() - start) * 1000.0

        symbols = world.object_symbols
        truth = np.array([world.object_centroid_world(s) for s in symbols])
        target_index = symbols.index(spec.target)
        seen = detection.seen
        success, ray_error = False, float("nan")
        outcome, correct, p_best, p_second = ObservationOutcome.NO_GESTURE_SEEN, False, 0.0, 0.0
        ray = detection.ray  # set exactly when the gesture is seen
        if seen and ray is not None:
            true_direction = world.arm_direction_world(spec.arm)
            ray_error = math.degrees(math.acos(float(np.clip(ray.direction @ true_direction, -1.0, 1.0))))
            by_truth = select_pointed(ray, truth, params.selection)
            success = by_truth.selected and by_truth.index == target_index
            centroids = np.array([c.centroid_m for c in segmentation.objects]).reshape(-1, 3)
            selection = select_pointed(ray, centroids, params.selection)
            p_best, p_second = selection.probability, selection.runner_up_probability
            if selection.selected:
                picked = centroids[selection.index]
                nearest = int(np.argmin(np.linalg.norm(truth[:, :2] - picked[:2], axis=1)))
                correct = nearest == target_index and np.linalg.norm(truth[nearest, :2] - picked[:2]) < 0.15
                outcome = ObservationOutcome.SUCCESS
            elif selection.reason is not None and selection.reason.value == "low_probability":
                outcome = ObservationOutcome.AMBIGUOUS
            else:
                outcome = ObservationOutcome.TARGET_NOT_IN_VIEW
        return TrialResult(
            index=spec.index,
            distance_m=spec.distance_m,
            direction_deg=spec.direction_deg,
            arm=spec.arm,
            repeat=spec.repeat,
            target=spec.target,
            success=bool(success),
            seen=bool(seen),
            failure="" if seen or detection.failure is None else detection.failure.value,
            confidence=float(detection.confidence),
            ray_error_deg=ray_error,
            target_in_view=bool(in_view(during, target_m, params.min_range_m, params.max_range_m)),
            pipeline_outcome=outcome.value,
            pipeline_correct=bool(correct),
            selected_probability=float(p_best),
            runner_up_probability=float(p_second),
            gesture_ms=gesture_ms,
        )


# A process pool's initializer can only hand state to later tasks through the worker
# process's module namespace; this holds that worker's runner (one pybullet client each).
_WORKER_RUNNER: list[TrialRunner] = []


def _init_worker(scenario_path: str, seed: int, width_px: int, height_px: int) -> None:
    _WORKER_RUNNER.append(TrialRunner(scenario_path, seed, width_px, height_px))


def _run_chunk(chunk: list[TrialSpec]) -> list[TrialResult]:
    runner = _WORKER_RUNNER[0]
    return [runner.run(spec) for spec in sorted(chunk, key=lambda s: s.index)]


def run_trials(
    specs: list[TrialSpec],
    scenario_path: str,
    seed: int,
    workers: int = 2,
    chunk_size: int = 20,
    size_px: tuple[int, int] = (320, 240),
    progress: bool = True,
) -> list[TrialResult]:
    """Run trials on ``workers`` processes (one world each); results in spec order.

    Each trial's sensor noise is keyed on its index, so the results do not depend on the
    number of workers or the chunking.
    """
    chunks = [specs[i : i + chunk_size] for i in range(0, len(specs), chunk_size)]
    results: list[TrialResult] = []
    if workers <= 1:
        runner = TrialRunner(scenario_path, seed, *size_px)
        try:
            for done, chunk in enumerate(chunks, start=1):
                results.extend(runner.run(spec) for spec in chunk)
                _report(progress, done, len(chunks), results)
        finally:
            runner.close()
    else:
        context = get_context("spawn")
        with ProcessPoolExecutor(
            workers, mp_context=context, initializer=_init_worker, initargs=(scenario_path, seed, *size_px)
        ) as pool:
            for done, chunk_results in enumerate(pool.map(_run_chunk, chunks), start=1):
                results.extend(chunk_results)
                _report(progress, done, len(chunks), results)
    return sorted(results, key=lambda r: r.index)


def _report(progress: bool, done: int, total: int, results: list[TrialResult]) -> None:
    if not progress or (done % 10 and done != total):
        return
    rate = sum(r.success for r in results) / max(len(results), 1)
    print(
        f"  calibration: {len(results)} trials ({done}/{total} chunks), success so far {rate:.2f}",
        file=sys.stderr,
        flush=True,
    )


def write_results(results: list[TrialResult], path: Path) -> None:
    """All columns of every trial, CSV."""
    names = [f.name for f in fields(TrialResult)]
    with Path(path).open("w", encoding="utf-8", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=names)
        writer.writeheader()
        for result in results:
            row = asdict(result)
            for key, value in row.items():
                if isinstance(value, bool):
                    row[key] = int(value)
                elif isinstance(value, float):
                    row[key] = f"{value:.4f}"
            writer.writerow(row)


def read_results(path: Path) -> list[TrialResult]:
    """Inverse of ``write_results``."""
    types = {f.name: f.type for f in fields(TrialResult)}
    results = []
    with Path(path).open(encoding="utf-8", newline="") as handle:
        for row in csv.DictReader(handle):
            values = {}
            for key, text in row.items():
                kind = types[key]
                if kind == "bool":
                    values[key] = text == "1"
                elif kind == "int":
                    values[key] = int(text)
                elif kind == "float":
                    values[key] = float(text)
                else:
                    values[key] = text
            results.append(TrialResult(**values))
    return results


def planning_trials(results: list[TrialResult]):
    """The results as the Planning core's Trials (distance, direction, arm, success)."""
    from agents.planning.detection_gp import Trials

    return Trials(
        distance_m=np.array([r.distance_m for r in results]),
        direction_rad=np.deg2rad([r.direction_deg for r in results]),
        arm=np.array([r.arm for r in results], dtype=object),
        success=np.array([r.success for r in results], dtype=bool),
        synthetic=False,
    )


def iter_cells(results: list[TrialResult]) -> Iterator[tuple[str, float, float, list[TrialResult]]]:
    """Results grouped by (arm, distance, direction)."""
    groups: dict[tuple[str, float, float], list[TrialResult]] = {}
    for r in results:
        groups.setdefault((r.arm, r.distance_m, r.direction_deg), []).append(r)
    for (arm, d, a), members in sorted(groups.items()):
        yield arm, d, a, members
