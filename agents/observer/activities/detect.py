"""DetectByModel: find a symbol with its stored colour models (paper Fig. 11): up to
``scan_views`` views, turning ``scan_step_rad`` in place between them; each view is segmented
and matched against the models (``find_object_by_models``). Answers DetectionDone; as the
first part of a PickUp without a known position (``Scan`` alone), it ends found or not.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from agents.observer import policy_io as io
from agents.observer.activities.base import Acts, Begin, Captured, CaptureFailed, Event, MotionEnded, Situation, Step
from agents.observer.perception.pipeline import find_object_by_models
from agents.observer.telemetry import CandidatesSeen, DecisionInput
from agents.runtime.logs import LogLevel


@dataclass(frozen=True)
class Found:
    object_xy_m: tuple[float, float]
    model_index: int
    distance: float


@dataclass(frozen=True)
class NotFound:
    """Not in any view (or no model to look with): ``detail`` says which."""

    detail: str


@dataclass(frozen=True)
class ScanFailed:
    """A turn between views did not arrive, or a frame could not be had."""

    reason: str


ScanEnd = Found | NotFound | ScanFailed


@dataclass(frozen=True)
class Scan:
    """The views: ``views_left`` to take, ``heading_rad`` the heading of the next one; while
    ``turning`` it waits for the turn to the next view, else for that view's frame.
    ``set_aside_xy_m``: places of objects that are not ``symbol`` (policy_io.DetectByModel)."""

    symbol: str
    views_left: int
    heading_rad: float
    turning: bool = False
    set_aside_xy_m: tuple[tuple[float, float], ...] = ()

    @property
    def awaits_motion(self) -> bool:
        return self.turning

    def begin(self, acts: Acts) -> Scan | ScanEnd:
        return self._view(acts)

    def step(self, event: Event, acts: Acts) -> Scan | ScanEnd:
        if self.turning:
            if not isinstance(event, MotionEnded):
                return self
            if event.status == "arrived":
                return replace(self, turning=False)._view(acts)
            if event.status == "blocked":
                acts.touched(event.contact)
            return ScanFailed(f"drive {event.status}: {event.reason}".strip())
        if isinstance(event, CaptureFailed):
            return ScanFailed(f"world: {event.reason}")
        if isinstance(event, Captured):
            return self._match(event, acts)
        return self

    def _view(self, acts: Acts) -> Scan | ScanEnd:
        """Look once (if there is anything to look with)."""
        if not acts.situation.models_of(self.symbol):
            return NotFound(f"no stored model of {self.symbol!r}")
        acts.capture()
        return self

    def _match(self, captured: Captured, acts: Acts) -> Scan | ScanEnd:
        """Found: done; not found: turn on to the next view, or give up."""
        situation, frame = acts.situation, captured.frame
        models = situation.models_of(self.symbol)
        ga = situation.gesturer
        search = find_object_by_models(
            frame, models, ga, acts.resources.perception, situation.rng("detection"), self.set_aside_xy_m
        )
        acts.remember(search, frame)
        centre = search.target.centroid_m if search.found and search.target is not None else None
        acts.show(
            DecisionInput(
                "detection",
                self.symbol,
                ga,
                (),
                captured.wire,
                "found" if search.found else "not_found",
                centre,
                set_aside_xy_m=self.set_aside_xy_m,
            )
        )
        acts.show(CandidatesSeen("detection", search.objects, search.index, label=self.symbol if search.found else ""))
        views_left = self.views_left - 1
        if search.found:
            assert centre is not None and search.index is not None  # found: the target and its index are set
            xy = (float(centre[0]), float(centre[1]))
            match = search.matches[search.index]
            assert match.model_index is not None  # found: a model matched
            acts.say(
                LogLevel.INFO,
                f"found {self.symbol!r} by its model at ({xy[0]:.2f}, {xy[1]:.2f}), distance {match.distance:.3f}",
            )
            return Found(xy, match.model_index, match.distance)
        if views_left <= 0:
            return NotFound(f"not in {acts.params.scan_views} views")
        heading = self.heading_rad + acts.params.scan_step_rad
        acts.move((), heading)
        return replace(self, views_left=views_left, heading_rad=heading, turning=True)


def start_scan(symbol: str, acts: Acts, set_aside_xy_m: tuple[tuple[float, float], ...] = ()) -> Scan | ScanEnd | None:
    """The scan from the current heading; None without a positioning pose of the observer."""
    me = acts.situation.me
    if me is None:
        return None
    return Scan(symbol, acts.params.scan_views, me.yaw_rad, set_aside_xy_m=set_aside_xy_m).begin(acts)


@dataclass(frozen=True)
class Detect:
    """The DetectByModel activity."""

    request_id: int
    symbol: str
    scan: Scan | None = None
    set_aside_xy_m: tuple[tuple[float, float], ...] = ()

    @property
    def awaits_motion(self) -> bool:
        return self.scan is not None and self.scan.awaits_motion

    def step(self, event: Event, situation: Situation) -> Step:
        acts = Acts(situation)
        if isinstance(event, Begin):
            scan = start_scan(self.symbol, acts, self.set_aside_xy_m)
            if scan is None:
                return acts.step(
                    None, io.DetectionDone(self.request_id, False, detail="no positioning pose of the observer")
                )
        else:
            assert self.scan is not None  # begun: the scan was made at Begin
            scan = self.scan.step(event, acts)
        if isinstance(scan, Found):
            done = io.DetectionDone(self.request_id, True, scan.object_xy_m, scan.model_index, scan.distance)
            return acts.step(None, done)
        if isinstance(scan, NotFound):
            return acts.step(None, io.DetectionDone(self.request_id, False, detail=scan.detail))
        if isinstance(scan, ScanFailed):
            return acts.step(None, io.DetectionDone(self.request_id, False, detail=scan.reason))
        return acts.step(replace(self, scan=scan))
