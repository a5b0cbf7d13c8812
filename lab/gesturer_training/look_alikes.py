"""Where the class's detection lands when objects coloured like the target stand near it.

`anchoring bench detector --json` reports it as ``look_alike_choice``: on generated
similar-colour layouts (lab/families, seeds of their own, never a campaign's), the GA camera
is put at random floor poses 0.8 to 2.3 m from the target, facing it to within 15 deg; every
view in which the target shows whole (at least ``MIN_TARGET_PX`` pixels, not cut by the border)
is run through the node's pipeline (``locate.seen_objects``), and the class's detection (its
``shape_choice`` among the proposals above threshold) is judged against truth: on the target
(within ``HIT_M``), on a look-alike, elsewhere, or none. Truth only labels the views; nothing
here is given to a detector. Not pure (world_sim renders).

Why: the colour stage clears a look-alike as surely as the object, so which one the GA points
at is the HOG stage's shape ranking (locate.shape_choice). AP on the training room's objects
does not see that, so it is measured on its own.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from agents.gesturer.locate import DecodedFrame, seen_objects
from agents.gesturer.perception.model import ClassModel

MIN_TARGET_PX = 100
"""A view counts when the target covers at least this many pixels of the 320 x 240 image."""
HIT_M = 0.15
"""The detection is on an object when localized within this of its centroid (floor, m)."""
OUTCOMES = ("target", "look_alike", "elsewhere", "none")


@dataclass(frozen=True)
class LookAlikePlan:
    """``layouts`` similar-colour layouts from ``first_seed``, ``views`` per layout."""

    layouts: int = 60
    first_seed: int = 1000
    views: int = 8


def look_alike_choice(
    models: dict[str, ClassModel], plan: LookAlikePlan = LookAlikePlan(), log: Callable[[str], None] = lambda _l: None
) -> dict:
    """Per class and overall: views, and the share of each outcome (``OUTCOMES``)."""
    counts: dict[str, dict[str, int]] = {}
    for seed in range(plan.first_seed, plan.first_seed + plan.layouts):
        for symbol, outcome in _layout_outcomes(models, seed, plan.views):
            counts.setdefault(symbol, dict.fromkeys(OUTCOMES, 0))[outcome] += 1
        if (seed - plan.first_seed + 1) % 20 == 0:
            log(f"look-alikes: {seed - plan.first_seed + 1}/{plan.layouts} layouts")
    total = {k: sum(c[k] for c in counts.values()) for k in OUTCOMES}
    last_seed = plan.first_seed + plan.layouts - 1
    return {
        "views": sum(total.values()),
        **_shares(total),
        "per_class": {s: {"views": sum(c.values()), **_shares(c)} for s, c in sorted(counts.items())},
        "layouts": f"similar-colour seeds {plan.first_seed}-{last_seed}, {plan.views} views each",
    }


def _shares(counts: dict[str, int]) -> dict[str, float]:
    n = max(1, sum(counts.values()))
    return {f"on_{k}": round(counts[k] / n, 4) for k in OUTCOMES}


@dataclass(frozen=True)
class LayoutView:
    """One rendered GA view of a similar-colour layout: its target symbol and the floor
    places (m) of the target and of its look-alikes, from truth (labels only), and what the
    node would decode from the camera; ``target_mask``: the target's pixels (from the world's
    segmentation, when asked for), else None."""

    target: str
    target_xy: tuple[float, float]
    look_alikes_xy: list[tuple[float, float]]
    decoded: DecodedFrame
    target_mask: np.ndarray | None


def layout_views(
    models: dict[str, ClassModel],
    seed: int,
    rng: np.random.Generator,
    range_m: tuple[float, float],
    off_axis_rad: float,
    tries: int,
    segmentation: bool = False,
) -> Iterator[LayoutView]:
    """Views of generated similar-colour layout ``seed`` (none when its task's symbol has no
    model): up to ``tries`` GA poses drawn ``range_m`` from the target facing it within
    ``off_axis_rad`` (poses in collision or outside the room are skipped), each rendered.
    The caller stops when it has views enough; ``rng`` draws the poses."""
    from lab.families.generate import generate_document
    from world_sim.errors import CollisionError, OutsideWorkspaceError
    from world_sim.scenario import PickUpTask
    from world_sim.sim import World

    _, scenario = generate_document("similar-colour", seed)
    task = scenario.tasks[0]
    if not isinstance(task, PickUpTask) or task.symbol not in models:
        return
    target = task.symbol
    with World.from_scenario(scenario) as world:
        ga = world.gesturer_id
        world.set_robot_pose(world.observer_id, -60.0, -60.0, 0.0, check=False)  # out of every view
        target_xy = tuple(world.object_centroid_world(target)[:2])
        look_alikes_xy = [
            tuple(world.object_centroid_world(o.symbol)[:2])
            for o in scenario.objects
            if o.symbol.startswith("look-alike")
        ]
        intrinsics = world.camera_intrinsics(ga)
        for _ in range(tries):
            distance_m, bearing = rng.uniform(*range_m), rng.uniform(-math.pi, math.pi)
            x_m, y_m = target_xy[0] + distance_m * math.cos(bearing), target_xy[1] + distance_m * math.sin(bearing)
            try:
                world.set_robot_pose(
                    ga, x_m, y_m, bearing + math.pi + rng.uniform(-off_axis_rad, off_axis_rad), check=True
                )
            except (OutsideWorkspaceError, CollisionError):
                continue
            cam2world = world.camera_pose(ga)
            frame = world.render_view(cam2world, intrinsics, segmentation=segmentation)
            mask = frame.segmentation == world.object_uid(target) if segmentation else None
            decoded = DecodedFrame(frame.rgb, intrinsics.matrix, cam2world, 0)
            yield LayoutView(target, target_xy, look_alikes_xy, decoded, mask)  # type: ignore[arg-type]


def _layout_outcomes(models: dict[str, ClassModel], seed: int, views: int) -> Iterable[tuple[str, str]]:
    rng = np.random.default_rng([seed, 99])
    done = 0
    for view in layout_views(models, seed, rng, (0.8, 2.3), 0.25, 25 * views, segmentation=True):
        assert view.target_mask is not None
        if not _shows_whole(view.target_mask):
            continue
        found = seen_objects(view.decoded, models)
        best = [o for o in found if o.symbol == view.target and not o.alternative]
        yield view.target, _outcome(best[0].centroid_m[:2] if best else None, view.target_xy, view.look_alikes_xy)
        done += 1
        if done >= views:
            return


def _shows_whole(mask: np.ndarray) -> bool:
    if int(mask.sum()) < MIN_TARGET_PX:
        return False
    ys, xs = np.nonzero(mask)
    return bool(xs.min() > 0 and ys.min() > 0 and xs.max() < mask.shape[1] - 1 and ys.max() < mask.shape[0] - 1)


def _outcome(found_xy, target_xy, look_alikes_xy) -> str:
    if found_xy is None:
        return "none"
    if math.dist(found_xy, target_xy) <= HIT_M:
        return "target"
    if any(math.dist(found_xy, xy) <= HIT_M for xy in look_alikes_xy):
        return "look_alike"
    return "elsewhere"
