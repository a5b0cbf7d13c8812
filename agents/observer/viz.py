"""Foxglove messages of what the observer planned and perceived (P-2.5): cost maps as
foxglove.Grid, the cloud as foxglove.PointCloud, the pointing ray and the clusters as
foxglove.SceneUpdate. Pure builders; all in the ``world`` frame, stamps in simulation time.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agents.observer.perception.segmentation import Cluster
from agents.planning.grid import GridSpec
from protocol.messages.foxglove import (
    Color,
    CubePrimitive,
    Grid,
    LinePrimitive,
    LineType,
    NumericType,
    PackedElementField,
    PointCloud,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    TextPrimitive,
    Time,
    Vector2,
    Vector3,
)

WORLD_FRAME = "world"
FLOAT32, UINT8 = NumericType.FLOAT32, NumericType.UINT8
MAX_CLOUD_POINTS = 20_000


def _origin(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion())


def grid_message(values: np.ndarray, spec: GridSpec, stamp_ns: int, name: str = "value") -> Grid:
    """One (ny, nx) map as a float32 grid; cell (0, 0) at the grid's lower-left corner.
    Infinite values (inactive cells) become NaN, which Foxglove leaves uncoloured."""
    data = np.asarray(values, dtype=np.float32).copy()
    data[~np.isfinite(data)] = np.nan
    return Grid(
        timestamp=Time.from_ns(stamp_ns),
        frame_id=WORLD_FRAME,
        pose=_origin(spec.x_min_m, spec.y_min_m),
        column_count=spec.nx,
        cell_size=Vector2(x=spec.resolution_m, y=spec.resolution_m),
        row_stride=4 * spec.nx,
        cell_stride=4,
        fields=[PackedElementField(name=name, offset=0, type=FLOAT32)],
        data=data.astype("<f4").tobytes(),
    )


def cloud_message(
    points_m: np.ndarray, rgb: np.ndarray, stamp_ns: int, rng: np.random.Generator | None = None
) -> PointCloud:
    """(N, 3) points with (N, 3) colours in [0, 1]; at most MAX_CLOUD_POINTS (a seeded sample)."""
    points_m = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    rgb = np.asarray(rgb, dtype=np.float64).reshape(-1, 3)
    if len(points_m) > MAX_CLOUD_POINTS:
        keep = (rng or np.random.default_rng(0)).choice(len(points_m), MAX_CLOUD_POINTS, replace=False)
        points_m, rgb = points_m[np.sort(keep)], rgb[np.sort(keep)]
    packed = np.zeros(
        len(points_m),
        dtype=[
            ("x", "<f4"),
            ("y", "<f4"),
            ("z", "<f4"),
            ("red", "u1"),
            ("green", "u1"),
            ("blue", "u1"),
            ("alpha", "u1"),
        ],
    )
    packed["x"], packed["y"], packed["z"] = points_m.T
    colours = np.clip(np.round(rgb * 255.0), 0, 255).astype(np.uint8)
    packed["red"], packed["green"], packed["blue"] = colours.T
    packed["alpha"] = 255
    fields = [
        PackedElementField(name=n, offset=o, type=t)
        for n, o, t in (
            ("x", 0, FLOAT32),
            ("y", 4, FLOAT32),
            ("z", 8, FLOAT32),
            ("red", 12, UINT8),
            ("green", 13, UINT8),
            ("blue", 14, UINT8),
            ("alpha", 15, UINT8),
        )
    ]
    return PointCloud(
        timestamp=Time.from_ns(stamp_ns),
        frame_id=WORLD_FRAME,
        pose=_origin(),
        point_stride=16,
        fields=fields,
        data=packed.tobytes(),
    )


def _box(cluster: Cluster, color: Color) -> CubePrimitive:
    low, high = cluster.points_m.min(axis=0), cluster.points_m.max(axis=0)
    centre, size = (low + high) / 2.0, np.maximum(high - low, 0.01)
    return CubePrimitive(
        pose=_origin(*map(float, centre)),
        size=Vector3(x=float(size[0]), y=float(size[1]), z=float(size[2])),
        color=color,
    )


def scene_message(
    stamp_ns: int,
    entity_id: str,
    clusters: Sequence[Cluster],
    selected: int | None = None,
    ray: tuple[np.ndarray, np.ndarray] | None = None,
    label: str = "",
    ray_length_m: float = 2.0,
) -> SceneUpdate:
    """The candidate clusters as translucent boxes (the selected one solid green), the
    pointing ray (origin, unit direction) as a line, and a label over the selection."""
    cubes, texts, lines = [], [], []
    for index, cluster in enumerate(clusters):
        chosen = index == selected
        cubes.append(_box(cluster, Color(r=0.1, g=0.9, b=0.1, a=0.8) if chosen else Color(r=0.6, g=0.6, b=0.9, a=0.3)))
        if chosen and label:
            top = cluster.points_m.max(axis=0)
            centre = cluster.centroid_m
            texts.append(
                TextPrimitive(
                    pose=_origin(float(centre[0]), float(centre[1]), float(top[2]) + 0.1),
                    font_size=14.0,
                    color=Color(r=1.0, g=1.0, b=1.0),
                    text=label,
                )
            )
    if ray is not None:
        origin, direction = (np.asarray(v, dtype=float) for v in ray)
        end = origin + ray_length_m * direction
        lines.append(
            LinePrimitive(
                type=LineType.LINE_STRIP,
                pose=_origin(),
                thickness=0.01,
                points=[Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in (origin, end)],
                color=Color(r=1.0, g=0.5, b=0.0),
            )
        )
    entity = SceneEntity(
        timestamp=Time.from_ns(stamp_ns), frame_id=WORLD_FRAME, id=entity_id, cubes=cubes, texts=texts, lines=lines
    )
    return SceneUpdate(entities=[entity])
