"""Process level: `anchoring router`, `anchoring world --scenario scenarios/demo.yaml --rate max`
and `anchoring observer` as OS processes on loopback Zenoh; the test plays the gesturer
(tests/observer_node/scripted_gesturer.py, over its own Zenoh session) and the operator
(`anchoring task observer pick-up car`), and judges from truth what was picked. Every
process the test starts is stopped by the test.
"""

from __future__ import annotations

import threading

import pytest
import yaml

from anchoring.processes import ManagedProcess, anchoring_command, start_router
from protocol.bus import poll_until
from protocol.bus_config import BusConfig
from protocol.messages import TruthState
from world_sim.scenario import load_scenario

from .harness import DEMO, POINTING_POSE, car_xyz
from .scripted_gesturer import ScriptedGesturer

pytestmark = pytest.mark.process


def _shifted_demo(tmp_path, dx_m: float, dy_m: float):
    """The demo scenario moved by (dx_m, dy_m): its room, objects and robots (a room not
    centred at the origin; issue 15). Returns the file and the gesturer's pointing pose."""
    document = yaml.safe_load(DEMO.read_text())
    room = document["workspace"]
    for key, offset in (("x_min_m", dx_m), ("x_max_m", dx_m), ("y_min_m", dy_m), ("y_max_m", dy_m)):
        room[key] += offset
    for pose in [o["pose"] for o in document["objects"]] + [document[r]["start"] for r in ("gesturer", "observer")]:
        pose["x_m"] += dx_m
        pose["y_m"] += dy_m
    assert not document.get("structures"), "shift the structures too"
    path = tmp_path / "shifted-demo.yaml"
    path.write_text(yaml.safe_dump(document))
    x, y, yaw = POINTING_POSE
    return path, (x + dx_m, y + dy_m, yaw)


@pytest.mark.parametrize("offset_m", [(0.0, 0.0), (7.3, -4.1)], ids=["demo", "room-off-origin"])
def test_processes_anchor_and_pick_the_car_judged_from_truth(tmp_path, offset_m):
    from protocol.zenoh_bus import ZenohBus

    scenario_path, pointing_pose = (
        (DEMO, POINTING_POSE) if offset_m == (0.0, 0.0) else _shifted_demo(tmp_path, *offset_m)
    )

    router, endpoint = start_router(tmp_path)
    bus_flags = ("--mode", "client", "--connect", endpoint)
    with router, ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
        truth = bus.subscribe(bus.keys.truth_state(), capacity=1)
        # The first tick waits for the operator too, which appears once the task is sent:
        # the whole session runs in lockstep from tick 0.
        world = ManagedProcess(
            "world",
            anchoring_command(
                "world",
                "--scenario",
                str(scenario_path),
                "--rate",
                "max",
                "--wait-for",
                "observer,gesturer,operator",
                *bus_flags,
            ),
            tmp_path / "world.log",
        )
        observer = ManagedProcess(
            "observer",
            anchoring_command("observer", "--store", str(tmp_path / "anchors.json"), *bus_flags),
            tmp_path / "observer.log",
        )
        stop = threading.Event()
        gesturer = ScriptedGesturer(
            ZenohBus(BusConfig(mode="client", connect=[endpoint])), pointing_pose, car_xyz(load_scenario(scenario_path))
        )
        thread = threading.Thread(target=gesturer.run, args=(stop,), daemon=True)
        operator_token = None
        try:
            world.wait_for_output("ready", 60.0)
            observer.wait_for_output("ready", 120.0)
            thread.start()
            task = ManagedProcess(
                "task",
                anchoring_command(
                    "task", "observer", "pick-up", "car", "--task-id", "first", "--timeout-s", "240", *bus_flags
                ),
                tmp_path / "task.log",
            )
            with task:
                task.wait_for_output("sent to observer", 60.0)
                operator_token = bus.declare_presence("operator")
                task.wait_for(lambda: not task.alive(), 240.0, "the task result")
                assert task.popen.returncode == 0, task.output() + observer.output()[-3000:]
                assert "succeeded: car, gesture used" in task.output(), task.output()

            def carried() -> str | None:
                sample = truth.get(1.0)
                state = sample.decode("truth") if sample is not None else None
                if not isinstance(state, TruthState):
                    return "unknown"
                return next((b.symbol for b in state.bodies if b.held_by == "observer"), None)

            held: list[str | None] = []
            assert poll_until(lambda: held.append(carried()) or held[-1] != "unknown", 20.0)
            assert held[-1] == "car", held  # judged from truth
            assert observer.alive() and world.alive()
        finally:
            stop.set()
            thread.join(10.0)
            gesturer.bus.close()
            if operator_token is not None:
                operator_token.close()
            observer_code = observer.stop()
            world_code = world.stop()
        assert observer_code == 0, observer.output()[-3000:]
        assert world_code == 0, world.output()[-3000:]
        assert "stopped at" in observer.output()
