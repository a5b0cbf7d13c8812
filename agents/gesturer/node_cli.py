"""The `anchoring gesturer` subcommand: run the gesturer agent as its own process.

    anchoring gesturer [--config FILE] [--scenario S] [settings flags]
                       [--mode client --connect tcp/127.0.0.1:7447 ...]

Settings come from defaults < ``--config`` < ``ANCHORING_GESTURER_*`` < flags
(agents/gesturer/settings.py). At start-up the node asks the world for its body
(RobotDescription, P-6.7) and the room (PriorMap, P-6.8): the planner plans on the map's
bounds and structure, inverse kinematics uses the described arms. ``--scenario`` is optional
and gives only the agent id (the scenario's gesturer) when no setting names one, and its
``gesturer.known_symbols``: the symbols the operator says this GA knows, each of which must
have a detector model (else exit 2 naming the missing ones), and the only ones it serves when
no ``known_symbols`` setting names others (docs/scenarios.md). Nothing else of it is read (no
objects). SIGINT/SIGTERM end the open conversation and close the session.
"""

from __future__ import annotations

import argparse
import os
import sys


def _gesturer_from_scenario(path: str) -> tuple[str, list[str] | None]:
    """The scenario's gesturer id (default ``gesturer``, validated as an agent id, P-1.3) and
    its ``known_symbols`` (None if it names none): what an agent may take from the operator's
    file, never its objects. ValueError naming the file and the field."""
    from pathlib import Path

    import yaml

    from protocol.identifiers import check_agent_id

    try:
        document = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as error:
        raise ValueError(f"--scenario {path}: cannot read: {error}") from None
    gesturer = document.get("gesturer") if isinstance(document, dict) else None
    gesturer = gesturer if isinstance(gesturer, dict) else {}
    try:
        agent_id = check_agent_id(gesturer.get("agent_id", "gesturer"))
    except (TypeError, ValueError) as error:
        raise ValueError(f"--scenario {path}: gesturer.agent_id: {error}") from None
    known = gesturer.get("known_symbols")
    if known is not None and (not isinstance(known, list) or not all(isinstance(k, str) and k for k in known)):
        raise ValueError(f"--scenario {path}: gesturer.known_symbols: a list of symbols, got {known!r}")
    return agent_id, known


def _check_known_symbols(path: str, known: list[str], model_dir) -> None:
    """ValueError when the scenario's ``known_symbols`` name a symbol without a model file."""
    from pathlib import Path

    missing = sorted(s for s in set(known) if not (Path(model_dir) / f"{s}.npz").exists())
    if missing:
        raise ValueError(
            f"--scenario {path}: gesturer.known_symbols {', '.join(missing)} have no detector model in "
            f"{model_dir} (train them: anchoring train-detector, or remove them from known_symbols)"
        )


def _make_node(bus, settings, models, options, stop, log):
    """The node, with the body and the map the world describes (P-6.7, P-6.8)."""
    from agents.gesturer.node import GesturerNode
    from agents.planning.static_map import structure_discs
    from agents.runtime.settings import SettingsError
    from agents.runtime.world_model import StartupError, fetch_description, fetch_prior_map
    from protocol.kinematics import body_from_description

    description = fetch_description(bus, settings.agent_id, settings.world_wait_s, stop)
    room = fetch_prior_map(bus, settings.world_wait_s, stop)
    try:
        body = body_from_description(description)
        structure = structure_discs(room.structures)
        scene = settings.scene_params(room.bounds, body, structure)
        config = settings.policy_config(frozenset(models), body, settings.search_map(room.bounds, body, structure))
    except (SettingsError, ValueError) as error:
        raise StartupError(f"cannot use the world's description of {settings.agent_id!r}: {error}") from None
    bounds = room.bounds
    log(
        f"body from the world: {description.model or description.role}, arms {sorted(body.arms)}, shoulder "
        f"{body.shoulder_height_m:.3f} m; map x [{bounds.x_min_m:g}, {bounds.x_max_m:g}] y "
        f"[{bounds.y_min_m:g}, {bounds.y_max_m:g}] m, {len(room.structures)} structure(s)"
    )
    return GesturerNode(bus, config, models, scene, options, progress=log)


def _run(args: argparse.Namespace) -> int:
    from agents.gesturer.node import NodeOptions
    from agents.gesturer.perception.model import ModelFileError, load_models
    from agents.gesturer.settings import SettingsError, settings_from_args
    from agents.runtime.serve import serve_node
    from protocol.shutdown import stop_on_signals

    def log(text: str) -> None:
        print(f"gesturer: {text}", file=sys.stderr, flush=True)

    try:
        settings = settings_from_args(args, os.environ)
        if args.scenario:
            agent_id, known = _gesturer_from_scenario(args.scenario)
            if "agent_id" not in settings.model_fields_set:
                settings = settings.model_copy(update={"agent_id": agent_id})
            if known is not None:
                _check_known_symbols(args.scenario, known, settings.model_dir)
                if settings.known_symbols is None:
                    settings = settings.model_copy(update={"known_symbols": sorted(set(known))})
        models = load_models(settings.model_dir, settings.known_symbols)
        options = NodeOptions(positioning_samples=args.positioning_samples)
    except (SettingsError, ModelFileError, ValueError) as error:
        print(f"gesturer: {error}", file=sys.stderr)
        return 2
    stop = stop_on_signals()
    return serve_node(
        settings.bus,
        stop,
        lambda bus: _make_node(bus, settings, models, options, stop, log),
        lambda bus: f"{settings.agent_id} serving symbols {', '.join(sorted(models))}, root {bus.keys.root!r}; ready",
        log,
    )


def add_gesturer_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of agents/gesturer/settings.add_settings_arguments, spelled out here because
    importing that module (the planner, scipy) at CLI build time would slow `anchoring --help`;
    tests/gesturer_node/test_node_cli.py checks that both parse the same."""
    from pathlib import Path

    from protocol.bus_config import add_bus_arguments

    parser.add_argument("--config", type=Path, help="YAML/JSON file with GesturerSettings fields")
    parser.add_argument("--agent-id", help="this gesturer's agent id (default gesturer)")
    parser.add_argument("--model-dir", type=Path, help="directory of the detector's <symbol>.npz models")
    parser.add_argument("--kappa", type=float, help="vMF concentration of the pointing model (default 65)")
    parser.add_argument("--hold-s", type=float, help="how long the arm holds the pointing pose (sim s)")
    parser.add_argument("--linear-speed", type=float, dest="linear_speed_m_s", help="driving speed, m/s")
    parser.add_argument("--angular-speed", type=float, dest="angular_speed_rad_s", help="turning speed, rad/s")
    parser.add_argument(
        "--planner",
        choices=["expected-time", "max-probability", "stay"],
        help="where to point from (default expected-time; agents/planning/planners.py)",
    )
    add_bus_arguments(parser)


def register(registry) -> None:
    """Add ``anchoring gesturer`` (``bench gesturer`` is in lab/benches)."""
    parser = registry.add("gesturer", "run the gesturing agent (GA) process on the bus", _run)
    add_gesturer_arguments(parser)
    parser.add_argument(
        "--scenario",
        help="scenario YAML: only its gesturer's agent id (when no setting names one) and known_symbols (each "
        "needs a model) are read; body and map come from the world",
    )
    parser.add_argument(
        "--positioning-samples",
        type=int,
        default=8,
        help="positioning readings averaged, standing still, for the GA's own pose (default 8)",
    )
