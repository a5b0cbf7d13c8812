"""The observer's activities: the physical intents of its policy carried out as pure state
machines (base.py says how they are stepped).

| intent | activity | module |
|---|---|---|
| PlanObservation | ``Relocate``: a look, the eq-13 plan, the drive | observation_pose.py |
| ObserveGesture | ``Observe``: reference frame, the frame during, the look along the ray | observe.py |
| DetectByModel | ``Detect``: views turning in place, matched with the stored models | detect.py |
| PickUp | ``PickUp``: a scan when the position is unknown, the drive, the pick request | pick.py |
| PutDown | ``PutDown``: a free spot or the task's point, the drive, the place request | put_down.py |

The drive (turn and look, go, back away) is drive.py, shared by the observation pose and the
pick. ``activity_for`` makes the activity of an intent; the node steps it with ``Begin``.
"""

from __future__ import annotations

from agents.observer import policy_io as io
from agents.observer.activities.base import Activity
from agents.observer.activities.detect import Detect
from agents.observer.activities.observation_pose import Relocate
from agents.observer.activities.observe import Observe
from agents.observer.activities.pick import PickUp
from agents.observer.activities.put_down import PutDown

ActivityIntent = io.PlanObservation | io.ObserveGesture | io.DetectByModel | io.PickUp | io.PutDown


def activity_for(intent: io.Intent) -> Activity:
    """The activity that carries out ``intent`` (not started yet: step it with Begin); TypeError
    for an intent that is not an ActivityIntent."""
    if isinstance(intent, io.PlanObservation):
        return Relocate(intent.request_id, intent)
    if isinstance(intent, io.ObserveGesture):
        return Observe(intent.request_id, intent)
    if isinstance(intent, io.DetectByModel):
        return Detect(intent.request_id, intent.symbol, set_aside_xy_m=intent.set_aside_xy_m)
    if isinstance(intent, io.PickUp):
        return PickUp(intent.request_id, intent.symbol, intent.object_xy_m)
    if isinstance(intent, io.PutDown):
        return PutDown(intent.request_id, intent.symbol, intent.at_xy_m)
    raise TypeError(f"not an activity intent: {intent!r}")
