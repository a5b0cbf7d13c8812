"""`anchoring bench gesturer`: executed-gesture accuracy per symbol, measured against truth.

For each symbol: a fresh world (WorldNode on a MemoryBus thread), a GesturerNode on its own
thread and a scripted observer (agents/runtime/scripted_peer.py) ask the GA to show
it, wait for ReadyToPoint, ask for one gesture, and read the executed arm direction from
truth (joint positions + forward kinematics of the described arm, protocol/kinematics.py). Reported per symbol:
the outcome, the GA's final distance to the target, the planner's predicted success and the
angular error of the executed gesture, against the planner's assumed accuracy 1 / sqrt(kappa).
The evaluation reads truth; the GA does not.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import numpy as np

if TYPE_CHECKING:
    from protocol.messages import WireModel

Model = TypeVar("Model", bound="WireModel")


def _expect(message: WireModel, model: type[Model]) -> Model:
    """``message`` as the ``model`` the scripted peer was asked for (it picks by kind)."""
    if not isinstance(message, model):
        raise TypeError(f"expected a {model.__name__}, got a {type(message).__name__}")
    return message


@dataclass(frozen=True)
class BenchPlan:
    symbols: tuple[str, ...] | None = None
    seed: int | None = None
    wall_timeout_s: float = 120.0


class _Thread:
    def __init__(self, target: Callable[[threading.Event], None]) -> None:
        self.stop = threading.Event()
        self.error: BaseException | None = None

        def run() -> None:
            try:
                target(self.stop)
            except BaseException as error:  # noqa: BLE001 - re-raised by join
                self.error = error

        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()

    def join(self) -> None:
        self.stop.set()
        self.thread.join(30.0)
        if self.error is not None:
            raise self.error


def _one_symbol(scenario, symbol: str, plan: BenchPlan, settings, models) -> dict:
    from agents.gesturer.ik import angle_to_target_rad
    from agents.gesturer.node import GesturerNode
    from agents.runtime.scripted_peer import scripted_observer
    from protocol.memory_bus import MemoryBus, MemoryNetwork
    from protocol.messages import (
        ConversationEnd,
        ObservationResult,
        PlanSummary,
        PleasePoint,
        PointingDone,
        ReadyToPoint,
        ShowReply,
        ShowRequest,
        TruthState,
    )
    from protocol.messages.geometry import PlanarPose
    from world_sim.description import described_body, described_map
    from world_sim.node import NodeSettings, WorldNode
    from world_sim.sim import World

    network = MemoryNetwork()
    body = described_body(scenario, scenario.gesturer.agent_id)
    scene = settings.scene_params(described_map(scenario).bounds, body)
    with World.from_scenario(scenario, plan.seed) as world:
        # The first tick waits for both agents, so no simulation time passes before the request.
        world_node = WorldNode(world, MemoryBus(network), NodeSettings(wait_for=frozenset(world.agent_ids)))
        world_node.open()
        world_thread = _Thread(world_node.run)
        gesturer = GesturerNode(MemoryBus(network), settings.policy_config(frozenset(models), body), models, scene)
        gesturer.open()
        gesturer_thread = _Thread(gesturer.run)
        observer = scripted_observer(MemoryBus(network)).open()
        cid = f"bench-{symbol}"
        row: dict = {"symbol": symbol}
        try:
            observer.send(ShowRequest, cid, symbol=symbol)
            reply = _expect(observer.wait_message("ShowReply", plan.wall_timeout_s), ShowReply)
            if not reply.accepted:
                return {**row, "outcome": f"refused {reply.reason}: {reply.detail}"}
            observer.wait_for(
                lambda: any(isinstance(m, ReadyToPoint | ConversationEnd) for m in observer.inbox),
                plan.wall_timeout_s,
                "ReadyToPoint",
            )
            ended = [m for m in observer.inbox if isinstance(m, ConversationEnd)]
            if ended:
                return {**row, "outcome": f"ended {ended[0].outcome}: {ended[0].reason}"}
            ready = _expect(observer.wait_message("ReadyToPoint", 1.0), ReadyToPoint)
            observer.send(PleasePoint, cid, round=1, attempt=1)
            done = _expect(observer.wait_message("PointingDone", plan.wall_timeout_s), PointingDone)
            truths = [_expect(t, TruthState) for t in observer.collected["truth"]]
            truth = [t for t in truths if t.header.stamp_ns <= done.header.stamp_ns][-1]
            ga = next(b for b in truth.bodies if b.body_kind == "gesturer")
            target = next(b for b in truth.bodies if b.symbol == symbol)
            joints = dict(zip(truth.joint_names, truth.joint_positions_rad))
            arm = body.arm(ready.arm)
            positions = tuple(joints[name] for name in arm.joint_names)
            error_rad = angle_to_target_rad(
                arm,
                PlanarPose(x_m=ga.x_m, y_m=ga.y_m, yaw_rad=ga.yaw_rad),
                positions,
                np.array([target.x_m, target.y_m, target.z_m]),
            )
            observer.send(ObservationResult, cid, round=1, attempt=1, success=True)
            observer.send(ConversationEnd, cid, symbol=symbol, outcome="anchored")
            plans = [_expect(p, PlanSummary) for p in observer.collected["plans"]]
            return {
                **row,
                "outcome": "pointed",
                "arm": ready.arm,
                "distance_m": round(math.hypot(ga.x_m - target.x_m, ga.y_m - target.y_m), 3),
                "predicted_success": round(plans[-1].predicted_success, 3) if plans else None,
                "error_deg": round(math.degrees(error_rad), 2),
                "sim_s": round(done.header.stamp_ns / 1e9, 2),
            }
        except TimeoutError as error:
            return {**row, "outcome": f"timeout: {error}"}
        finally:
            observer.close()
            gesturer_thread.join()
            gesturer.close()
            world_thread.join()
            world_node.close()


def run_gesture_benchmark(scenario, settings, models, plan: BenchPlan, log: Callable[[str], None]) -> dict:
    """Rows per symbol and a summary: how many pointed within 1 / sqrt(kappa), mean and max error."""
    symbols = plan.symbols or tuple(s for s in scenario.gesturer.known_symbols if s in models)
    rows = []
    started = time.perf_counter()
    for symbol in symbols:
        log(f"bench gesturer: {symbol} ...")
        rows.append(_one_symbol(scenario, symbol, plan, settings, models))
        log(f"  {rows[-1]}")
    limit_deg = math.degrees(1.0 / math.sqrt(settings.kappa))
    errors = [r["error_deg"] for r in rows if "error_deg" in r]
    return {
        "assumed_accuracy_deg": round(limit_deg, 2),
        "symbols": len(rows),
        "pointed": len(errors),
        "within_accuracy": sum(e < limit_deg for e in errors),
        "mean_error_deg": round(float(np.mean(errors)), 2) if errors else None,
        "max_error_deg": round(float(np.max(errors)), 2) if errors else None,
        "wall_s": round(time.perf_counter() - started, 1),
        "rows": rows,
    }
