"""`anchoring operate --scenario S`: play a scenario's operator against agents already running.

For deployments where every process runs on its own (docker-compose, several machines): it
waits for the scenario's gesturer and observer, takes part in the world's lockstep as
``operator`` (start the world with ``--lockstep gesturer,observer,operator``), sends the
pick-up tasks, asks the experimenter for the shuffles, reports each task's outcome with the
picked object judged from the world's truth (an operator's judgement, never an agent's), and
exits 0 only if every task succeeded with the right object. It watches the world's and both
agents' liveliness tokens: one that disappears ends it with one line saying which and exit 1
(P-3.2, P-3.4). Its task ids are unique per run (``op{random}-1``...), so a restarted operator
is not ignored by an observer that remembers the ids it has run.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import sys


def _operate(args: argparse.Namespace) -> int:
    from anchoring.session import STARTUP_WALL_TIMEOUT_S, Operator
    from protocol.bus_config import BusConfigError, bus_config_from_args
    from protocol.zenoh_bus import ZenohBus
    from world_sim.scenario import ScenarioError, load_scenario

    def say(text: str) -> None:
        print(f"[operator] {text}", file=sys.stderr, flush=True)

    try:
        scenario = load_scenario(args.scenario)
        config = bus_config_from_args(args, os.environ)
    except (ScenarioError, BusConfigError, OSError) as error:
        print(f"operate: {error}", file=sys.stderr)
        return 2
    with ZenohBus(config) as bus:
        operator = Operator(bus, say, list, task_prefix=f"op{secrets.token_hex(4)}")
        try:
            operator.wait_for_agents(
                [scenario.gesturer.agent_id, scenario.observer.agent_id],
                args.wait_for_agents_s or STARTUP_WALL_TIMEOUT_S,
            )
            outcomes = operator.run_scenario_tasks(scenario)
        except (TimeoutError, RuntimeError) as error:
            say(str(error))
            return 1
        finally:
            operator.close()
    print(json.dumps([o.__dict__ for o in outcomes], indent=2))
    from world_sim.scenario import AGENT_ACTIONS

    pick_ups = sum(t.action in AGENT_ACTIONS for t in scenario.tasks)
    return 0 if len(outcomes) == pick_ups and all(o.success and o.picked_correct for o in outcomes) else 1


def register(registry) -> None:
    from protocol.bus_config import add_bus_arguments

    parser = registry.add("operate", "run a scenario's tasks against a running world, gesturer and observer", _operate)
    parser.add_argument("--scenario", default="scenarios/demo.yaml", help="whose tasks to run (scenarios/demo.yaml)")
    parser.add_argument(
        "--wait-for-agents-s", type=float, default=None, help="wall seconds to wait for the agents (120)"
    )
    add_bus_arguments(parser)
