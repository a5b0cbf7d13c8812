"""What the observer remembers of the obstacles around it: discs on the floor (world frame,
metres), from its own views and from what its base touched. Pure and frozen: every change
returns a new memory, which the node keeps from one activity and one task to the next.

- ``known``: every obstacle remembered, the newest view's objects included;
- ``latest_view``: the objects of the newest view only;
- ``contacts``: where blocked drives touched something unseen (the camera's blind zone);
- ``floor``: where the floor was seen free (floor_seen.py), so that a pick knows whether an
  object nobody saw could be in the gripper's cone;
- ``this_task``: the obstacles seen, touched or put down since the task began (the
  experimenter moves objects only between tasks, so these are where they were seen);
- ``large``: those of ``known`` cut from clusters too large to be objects (a low wall,
  furniture): obstacles, but never pointed at, picked or put aside, so they get no blind zone
  and are no neighbour to move.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from agents.observer.approach import DriveParams, cluster_discs, seen_empty
from agents.observer.floor_seen import FloorSeen
from agents.observer.perception.frames import RgbdFrame
from agents.observer.perception.segmentation import Cluster
from agents.planning.grid import Disc
from protocol.messages.geometry import PlanarPose, Point2D

PICKED_RADIUS_M = 0.15  # obstacles this close to a picked object's centre were that object
CONTACT_RADIUS_M = 0.08  # a small object's, remembered ahead of the base when the world gives no contact point


@dataclass(frozen=True)
class ObstacleMemory:
    known: tuple[Disc, ...] = ()
    latest_view: tuple[Disc, ...] = ()
    contacts: tuple[Disc, ...] = ()
    floor: FloorSeen = field(default_factory=FloorSeen)
    this_task: tuple[Disc, ...] = ()
    large: tuple[Disc, ...] = ()

    @property
    def objects(self) -> tuple[Disc, ...]:
        """What may be an object: every obstacle remembered but the large ones."""
        return tuple(d for d in self.known if d not in self.large)

    def seen(
        self,
        objects: Sequence[Cluster],
        large: Sequence[Cluster],
        frame: RgbdFrame,
        min_object_radius_m: float,
        range_m: tuple[float, float],
        cell_m: float,
    ) -> ObstacleMemory:
        """After a view: the objects it shows and what is too large to be one (cut into discs
        of ``cell_m`` squares, :func:`cluster_discs`), plus older obstacles it neither covers
        nor shows free space at (objects moved by the experimenter leave no stale obstacle).
        ``range_m`` is the depth range (min, max) within which the frame can show the floor
        free."""
        fresh_large = tuple(disc for c in large for disc in cluster_discs(c, min_object_radius_m, cell_m))
        fresh = tuple(disc for c in objects for disc in cluster_discs(c, min_object_radius_m, cell_m)) + fresh_large
        kept = tuple(
            d
            for d in self.known
            if all(math.dist((d.x_m, d.y_m), (f.x_m, f.y_m)) > d.radius_m + f.radius_m for f in fresh)
            and not seen_empty(frame, d, range_m[0], range_m[1])
        )
        still = tuple(d for d in self.this_task if d in kept)
        kept_large = tuple(d for d in self.large if d in kept)
        return ObstacleMemory(
            kept + fresh,
            fresh,
            self.contacts,
            self.floor.with_view(frame, range_m[1]),
            still + fresh,
            kept_large + fresh_large,
        )

    def touched(self, me: PlanarPose, contact: Point2D | None, drive: DriveParams) -> tuple[ObstacleMemory, str]:
        """A blocked drive touched something unseen: remember an obstacle where the bumper says
        (a small object just beyond the contact point), or, when the world gives no contact
        point, just ahead of the base's front, so the next plan goes round it. Returns the
        memory and the log line that says so."""
        if contact is not None:
            away = math.atan2(contact.y_m - me.y_m, contact.x_m - me.x_m)
            disc = Disc(contact.x_m + 0.05 * math.cos(away), contact.y_m + 0.05 * math.sin(away), 0.06)
            return (
                ObstacleMemory(
                    (*self.known, disc),
                    self.latest_view,
                    (*self.contacts, disc),
                    self.floor,
                    (*self.this_task, disc),
                    self.large,
                ),
                f"drive blocked at ({contact.x_m:.2f}, {contact.y_m:.2f}); remembered as an obstacle there",
            )
        c, s = math.cos(me.yaw_rad), math.sin(me.yaw_rad)
        radius_m = CONTACT_RADIUS_M
        # Driving forwards the base meets things with its front edge or a front corner; which
        # one the world does not say, so all three places are remembered.
        discs = tuple(
            Disc(me.x_m + along * c - across * s, me.y_m + along * s + across * c, radius_m)
            for along, across in (
                (drive.base_half_length_m + radius_m, 0.0),
                (drive.base_half_length_m + 0.04, drive.base_half_width_m + 0.03),
                (drive.base_half_length_m + 0.04, -drive.base_half_width_m - 0.03),
            )
        )
        return (
            ObstacleMemory(
                self.known + discs,
                self.latest_view,
                self.contacts + discs,
                self.floor,
                self.this_task + discs,
                self.large,
            ),
            "drive blocked by something unseen; remembered as an obstacle ahead",
        )

    def new_task(self) -> ObstacleMemory:
        """A task begins: the experimenter may have moved objects since the last one, so floor
        seen free before may hold one now (multi-task seed 5 picked a ball shuffled onto floor
        seen free a task earlier); the obstacles are kept (a stale one costs a detour at most,
        and a view clears it), but none is this task's yet."""
        return ObstacleMemory(self.known, self.latest_view, self.contacts, large=self.large)

    def placed(self, object_xy_m: tuple[float, float], radius_m: float) -> ObstacleMemory:
        """An object was put down at ``object_xy_m``: remember it as an obstacle (it may lie in
        the camera's blind zone from here, so no view would show it)."""
        disc = Disc(object_xy_m[0], object_xy_m[1], radius_m)
        return ObstacleMemory(
            (*self.known, disc),
            (*self.latest_view, disc),
            self.contacts,
            self.floor,
            (*self.this_task, disc),
            self.large,
        )

    def picked(self, object_xy_m: tuple[float, float]) -> ObstacleMemory:
        """The object at ``object_xy_m`` is in the gripper: its old place is free (and in the
        camera's blind zone from there, so no later view would clear it)."""

        def away(discs: tuple[Disc, ...]) -> tuple[Disc, ...]:
            return tuple(d for d in discs if math.dist((d.x_m, d.y_m), object_xy_m) > PICKED_RADIUS_M)

        return ObstacleMemory(
            away(self.known), away(self.latest_view), self.contacts, self.floor, away(self.this_task), self.large
        )
