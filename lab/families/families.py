"""The scenario families: each draws one room (workspace, objects, robot starts, tasks) from a
seeded generator. docs/scenarios.md describes them with a snapshot of one instance each.

A family function gets the generator and returns the parts of a scenario; lab/families/
generate.py turns them into a file the loader accepts and checks plausibility, drawing again
(from the same generator, so still deterministic) when a draw is not plausible. Metres,
radians, world frame. Rooms are 4 x 4 m at the origin (the demo's) unless the family is about
the room itself (``open-room``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lab.families.catalog import (
    KNOWN_OBJECTS,
    KNOWN_SYMBOLS,
    NEUTRAL_COLOURS,
    ObjectKind,
    box,
    filler,
    look_alike,
    low_wall,
)
from lab.families.placement import Placer, far_from, in_disc, in_rect, in_ring

GESTURER_RADIUS_M = 0.15  # world_sim/scenario.py defaults: the scenario file leaves them out
OBSERVER_RADIUS_M = 0.35
DEMO_ROOM = (-2.0, 2.0, -2.0, 2.0)
GA_CAMERA_HEIGHT_M = 0.54  # world_sim.kinematics.GesturerBody.camera (0.055 m ahead of the centre)
GA_CAMERA_AHEAD_M = 0.055


@dataclass
class Draw:
    """One family draw: what generate.py writes into the scenario file."""

    workspace: tuple[float, float, float, float]
    placer: Placer
    gesturer_start: tuple[float, float, float]
    observer_start: tuple[float, float, float]
    tasks: list[dict]
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Family:
    name: str
    summary: str
    draw: Callable[[np.random.Generator], Draw]


def _yaw(rng: np.random.Generator) -> float:
    return float(rng.uniform(-math.pi, math.pi))


def _known(rng: np.random.Generator, count: int) -> list[str]:
    """``count`` distinct known symbols in a random order."""
    return [str(s) for s in rng.permutation(KNOWN_SYMBOLS)[:count]]


def _robots(placer: Placer, rng: np.random.Generator, ga_sample=None, oa_sample=None) -> tuple[tuple, tuple]:
    """Both robots, clear of everything, uniform headings; samplers default to the whole room."""
    anywhere = in_rect(*placer.bounds)
    gx, gy = placer.place_robot(GESTURER_RADIUS_M, ga_sample or anywhere)
    ox, oy = placer.place_robot(OBSERVER_RADIUS_M, oa_sample or anywhere)
    return (gx, gy, _yaw(rng)), (ox, oy, _yaw(rng))


def _pick(symbol: str) -> dict:
    return {"action": "pick_up", "symbol": symbol}


def _picks(rng: np.random.Generator, wanted: list[str]) -> tuple[list[dict], int]:
    """Pick-ups of ``wanted`` in order, a shuffle before each but the first with probability
    1/2; the tasks and how many shuffles."""
    tasks, shuffles = [_pick(wanted[0])], 0
    for symbol in wanted[1:]:
        if rng.uniform() < 0.5:
            shuffles += 1
            tasks.append({"action": "shuffle", "seed_offset": shuffles})
        tasks.append(_pick(symbol))
    return tasks, shuffles


def _occluder(rng: np.random.Generator, index: int) -> ObjectKind:
    """Low wall (probability 0.6; 0.5-0.8 m long, 0.18-0.30 m high) or box (0.25-0.35 m a side,
    0.25-0.40 m high) number ``index``, in a neutral colour."""
    colour = NEUTRAL_COLOURS[int(rng.integers(len(NEUTRAL_COLOURS)))]
    if rng.uniform() < 0.6:
        return low_wall(index, float(rng.uniform(0.5, 0.8)), float(rng.uniform(0.18, 0.30)), colour)
    return box(index, float(rng.uniform(0.25, 0.35)), float(rng.uniform(0.25, 0.40)), colour)


def _pick_shuffle_pick(symbol: str) -> list[dict]:
    """The demo's tasks: fetch, the experimenter shuffles, fetch again (by the stored model)."""
    return [_pick(symbol), {"action": "shuffle", "seed_offset": 1}, _pick(symbol)]


# -- the families -------------------------------------------------------------------------------
def demo_like(rng: np.random.Generator) -> Draw:
    placer = Placer(rng, DEMO_ROOM)
    for symbol in _known(rng, 6):
        placer.place_object(KNOWN_OBJECTS[symbol], in_rect(-1.3, 1.3, -1.3, 1.3))
    ga, oa = _robots(placer, rng)
    target = str(rng.choice(KNOWN_SYMBOLS))
    return Draw(DEMO_ROOM, placer, ga, oa, _pick_shuffle_pick(target))


def open_room(rng: np.random.Generator) -> Draw:
    side_x, side_y = float(rng.uniform(3.0, 10.0)), float(rng.uniform(3.0, 10.0))
    x0, y0 = float(rng.uniform(-20.0, 20.0)), float(rng.uniform(-20.0, 20.0))
    room = (x0, x0 + side_x, y0, y0 + side_y)
    placer = Placer(rng, room)
    count = int(rng.integers(3, 8))
    area_x, area_y = min(side_x - 1.0, float(rng.uniform(1.5, 3.0))), min(side_y - 1.0, float(rng.uniform(1.5, 3.0)))
    ax = float(rng.uniform(x0 + 0.5, x0 + side_x - 0.5 - area_x))
    ay = float(rng.uniform(y0 + 0.5, y0 + side_y - 0.5 - area_y))
    play_area = in_rect(ax, ax + area_x, ay, ay + area_y)
    symbols = _known(rng, min(count, 6))
    for symbol in symbols:
        placer.place_object(KNOWN_OBJECTS[symbol], play_area)
    for i in range(count - len(symbols)):
        placer.place_object(filler(i + 1, rng), play_area)
    ga, oa = _robots(placer, rng)
    return Draw(
        room,
        placer,
        ga,
        oa,
        [_pick(str(rng.choice(symbols)))],
        [f"{side_x:.1f} x {side_y:.1f} m room at ({x0:.1f}, {y0:.1f})"],
    )


def clutter(rng: np.random.Generator) -> Draw:
    placer = Placer(rng, DEMO_ROOM)
    count = int(rng.integers(5, 9))
    cx, cy = float(rng.uniform(-0.7, 0.7)), float(rng.uniform(-0.7, 0.7))
    heap = in_disc(cx, cy, 0.55)
    symbols = _known(rng, min(count, 6))
    for symbol in symbols:
        placer.place_object(KNOWN_OBJECTS[symbol], heap)
    for i in range(count - len(symbols)):
        placer.place_object(filler(i + 1, rng), heap)
    ga, oa = _robots(placer, rng)
    return Draw(DEMO_ROOM, placer, ga, oa, [_pick(str(rng.choice(symbols)))], [f"{count} objects within 1.1 m"])


def occluders(rng: np.random.Generator) -> Draw:
    """Known objects in a play area on one side, the gesturer on the other, low walls and
    boxes (no model) between them, and another between the observer and the objects."""
    placer = Placer(rng, DEMO_ROOM)
    theta = _yaw(rng)
    cos_t, sin_t = math.cos(theta), math.sin(theta)
    area = (0.9 * cos_t, 0.9 * sin_t)  # the objects' side of the room
    ga_xy = (-1.4 * cos_t, -1.4 * sin_t)  # the gesturer's side
    count = 0
    for fraction in sorted(rng.uniform(0.40, 0.62, int(rng.integers(1, 3)))):
        count += 1
        wx = ga_xy[0] + fraction * (area[0] - ga_xy[0]) + float(rng.normal(0.0, 0.1))
        wy = ga_xy[1] + fraction * (area[1] - ga_xy[1]) + float(rng.normal(0.0, 0.1))
        placer.place_object(
            _occluder(rng, count), in_disc(wx, wy, 0.05), yaw_rad=theta + math.pi / 2 + float(rng.normal(0.0, 0.2))
        )
    symbols = _known(rng, int(rng.integers(4, 7)))
    for symbol in symbols:
        placer.place_object(KNOWN_OBJECTS[symbol], in_disc(area[0], area[1], 0.7))
    gesturer = placer.place_robot(GESTURER_RADIUS_M, in_disc(*ga_xy, 0.25))
    observer = placer.place_robot(OBSERVER_RADIUS_M, far_from(*DEMO_ROOM, area[0], area[1], 1.6))
    ox, oy = observer
    count += 1
    colour = NEUTRAL_COLOURS[int(rng.integers(len(NEUTRAL_COLOURS)))]
    blocker = box(count, float(rng.uniform(0.2, 0.3)), float(rng.uniform(0.2, 0.35)), colour)
    mid = (0.5 * (ox + area[0]), 0.5 * (oy + area[1]))
    placer.place_object(blocker, in_disc(mid[0], mid[1], 0.3))
    towards = math.atan2(area[1] - ga_xy[1], area[0] - ga_xy[0])
    ga = (*gesturer, towards + float(rng.uniform(-0.5, 0.5)))
    oa = (ox, oy, _yaw(rng))
    return Draw(DEMO_ROOM, placer, ga, oa, [_pick(str(rng.choice(symbols)))], [f"{count} occluders"])


def far_facing_away(rng: np.random.Generator) -> Draw:
    """Objects near one wall, both robots at least 2 m away, each facing away from them."""
    placer = Placer(rng, DEMO_ROOM)
    theta = _yaw(rng)
    area = (1.2 * math.cos(theta), 1.2 * math.sin(theta))
    symbols = _known(rng, int(rng.integers(4, 7)))
    for symbol in symbols:
        placer.place_object(KNOWN_OBJECTS[symbol], in_disc(area[0], area[1], 0.6))
    robots = []
    for radius in (GESTURER_RADIUS_M, OBSERVER_RADIUS_M):
        x, y = placer.place_robot(radius, far_from(*DEMO_ROOM, area[0], area[1], 2.0))
        away = math.atan2(y - area[1], x - area[0])
        robots.append((x, y, away + float(rng.uniform(-0.7, 0.7))))
    return Draw(DEMO_ROOM, placer, robots[0], robots[1], [_pick(str(rng.choice(symbols)))])


def near_target(rng: np.random.Generator) -> Draw:
    """The gesturer starts nearer the target than the nearest floor its camera sees."""
    placer = Placer(rng, DEMO_ROOM)
    target = str(rng.choice(KNOWN_SYMBOLS))
    kind = KNOWN_OBJECTS[target]
    t = placer.place_object(kind, in_rect(-1.0, 1.0, -1.0, 1.0))
    near_floor_m = GA_CAMERA_AHEAD_M + GA_CAMERA_HEIGHT_M / math.tan(_ga_bottom_ray_rad())
    closest = GESTURER_RADIUS_M + kind.radius_m + 0.11  # the placer keeps 0.10 m around robots
    gesturer = placer.place_robot(GESTURER_RADIUS_M, in_ring(t.x_m, t.y_m, closest, near_floor_m - 0.08))
    for symbol in _known(rng, 6):
        if symbol != target:
            placer.place_object(KNOWN_OBJECTS[symbol], in_rect(-1.4, 1.4, -1.4, 1.4))
    observer = placer.place_robot(OBSERVER_RADIUS_M, in_rect(*DEMO_ROOM))
    towards = math.atan2(t.y_m - gesturer[1], t.x_m - gesturer[0])
    ga = (*gesturer, towards + float(rng.uniform(-0.4, 0.4)))
    distance = math.hypot(t.x_m - gesturer[0], t.y_m - gesturer[1])
    return Draw(
        DEMO_ROOM,
        placer,
        ga,
        (*observer, _yaw(rng)),
        [_pick(target)],
        [f"target {distance:.2f} m from the gesturer, camera sees floor from {near_floor_m:.2f} m"],
    )


def _ga_bottom_ray_rad() -> float:
    """Depression of the GA camera's lowest image row: its 20 deg pitch plus half the vertical
    field of view of a 61 deg, 320 x 240 camera (the scenario defaults)."""
    half_v = math.atan(math.tan(math.radians(61.0) / 2.0) * 240.0 / 320.0)
    return math.radians(20.0) + half_v


def similar_colour(rng: np.random.Generator) -> Draw:
    """Two or three objects coloured like the target (no model) close to it."""
    placer = Placer(rng, DEMO_ROOM)
    target = str(rng.choice(KNOWN_SYMBOLS))
    t = placer.place_object(KNOWN_OBJECTS[target], in_rect(-1.0, 1.0, -1.0, 1.0))
    for i in range(int(rng.integers(2, 4))):
        placer.place_object(look_alike(i + 1, KNOWN_OBJECTS[target], rng), in_ring(t.x_m, t.y_m, 0.22, 0.6))
    others = [s for s in _known(rng, 6) if s != target][: int(rng.integers(2, 5))]
    for symbol in others:
        placer.place_object(KNOWN_OBJECTS[symbol], in_rect(-1.4, 1.4, -1.4, 1.4))
    ga, oa = _robots(placer, rng)
    return Draw(DEMO_ROOM, placer, ga, oa, [_pick(target)])


def multi_task(rng: np.random.Generator) -> Draw:
    """Three to five pick-ups of different symbols; between two, a shuffle or not."""
    placer = Placer(rng, DEMO_ROOM)
    symbols = _known(rng, int(rng.integers(4, 7)))
    for symbol in symbols:
        placer.place_object(KNOWN_OBJECTS[symbol], in_rect(-1.3, 1.3, -1.3, 1.3))
    ga, oa = _robots(placer, rng)
    wanted = [str(s) for s in rng.permutation(symbols)[: int(rng.integers(3, min(5, len(symbols)) + 1))]]
    tasks, shuffles = _picks(rng, wanted)
    return Draw(DEMO_ROOM, placer, ga, oa, tasks, [f"{len(wanted)} pick-ups, {shuffles} shuffles"])


def mixed(rng: np.random.Generator) -> Draw:
    """The other families' difficulties drawn together, so no agent is tuned to one at a time:
    a room of 4-8 m a side anywhere near the origin, the known objects in a play area with a
    look-alike of the first target and fillers among them, a low wall or box in front of the
    gesturer half the time, robots far and facing away half the time, two or three pick-ups
    with a shuffle between half the time."""
    side_x, side_y = float(rng.uniform(4.0, 8.0)), float(rng.uniform(4.0, 8.0))
    x0, y0 = float(rng.uniform(-10.0, 6.0)), float(rng.uniform(-10.0, 6.0))
    room = (x0, x0 + side_x, y0, y0 + side_y)
    placer = Placer(rng, room)
    cx, cy = float(rng.uniform(x0 + 1.5, x0 + side_x - 1.5)), float(rng.uniform(y0 + 1.5, y0 + side_y - 1.5))
    symbols = _known(rng, int(rng.integers(4, 7)))
    first = placer.place_object(KNOWN_OBJECTS[symbols[0]], in_disc(cx, cy, 0.6))
    for symbol in symbols[1:]:
        placer.place_object(KNOWN_OBJECTS[symbol], in_disc(cx, cy, 0.9))
    look_alikes = int(rng.integers(0, 3))
    for i in range(look_alikes):
        placer.place_object(look_alike(i + 1, KNOWN_OBJECTS[symbols[0]], rng), in_ring(first.x_m, first.y_m, 0.22, 0.6))
    fillers = int(rng.integers(0, 3))
    for i in range(fillers):
        placer.place_object(filler(i + 1, rng), in_disc(cx, cy, 1.0))
    far = bool(rng.uniform() < 0.5)
    sample = far_from(*room, cx, cy, 2.0) if far else in_rect(*room)
    gx, gy = placer.place_robot(GESTURER_RADIUS_M, sample)
    ox, oy = placer.place_robot(OBSERVER_RADIUS_M, sample)
    occluded = bool(rng.uniform() < 0.5)
    if occluded:
        towards = math.atan2(cy - gy, cx - gx)
        fraction = float(rng.uniform(0.35, 0.6))
        wx, wy = gx + fraction * (cx - gx), gy + fraction * (cy - gy)
        placer.place_object(
            _occluder(rng, 1), in_disc(wx, wy, 0.1), yaw_rad=towards + math.pi / 2 + float(rng.normal(0.0, 0.2))
        )

    def start_yaw(x: float, y: float) -> float:
        return math.atan2(y - cy, x - cx) + float(rng.uniform(-0.7, 0.7)) if far else _yaw(rng)

    wanted = symbols[: int(rng.integers(2, 4))]
    tasks, shuffles = _picks(rng, wanted)
    notes = [
        f"{side_x:.1f} x {side_y:.1f} m room at ({x0:.1f}, {y0:.1f})",
        f"look-alikes {look_alikes}, fillers {fillers}, occluders {int(occluded)}",
        ("robots far, facing away" if far else "robots anywhere") + f", pick-ups {len(wanted)}, shuffles {shuffles}",
    ]
    return Draw(room, placer, (gx, gy, start_yaw(gx, gy)), (ox, oy, start_yaw(ox, oy)), tasks, notes)


FAMILIES: dict[str, Family] = {
    family.name: family
    for family in (
        Family(
            "demo-like", "the demo's 4 x 4 m room, the six known objects scattered, robots at random poses", demo_like
        ),
        Family(
            "open-room",
            "rooms of 3-10 m a side anywhere in the plane, 3-7 objects in a play area, random starts",
            open_room,
        ),
        Family("clutter", "5-8 objects (the known six and unknown fillers) within about 1 m of each other", clutter),
        Family("occluders", "low walls and boxes (no model) between the robots and the objects", occluders),
        Family("far-facing-away", "both robots start 2 m or more from the objects, facing away", far_facing_away),
        Family("near-target", "the gesturer starts nearer the target than its camera sees the floor", near_target),
        Family("similar-colour", "two or three objects coloured like the target, close to it", similar_colour),
        Family("multi-task", "3-5 pick-ups of different symbols, with and without shuffles between", multi_task),
        Family("mixed", "the other families' difficulties drawn together in a room of 4-8 m anywhere", mixed),
    )
}
