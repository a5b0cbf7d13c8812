"""`anchoring observer` (the observer agent as its own process) and `anchoring task` (an
operator's TaskRequest, waiting for its TaskResult)."""

from __future__ import annotations

import argparse
import os
import sys


def _observer(args: argparse.Namespace) -> int:
    import time
    from dataclasses import replace

    from agents.observer.anchor_store import AnchorStore, AnchorStoreError
    from agents.observer.approach import DriveParams, drive_params
    from agents.observer.node import ObserverNode
    from agents.observer.resources import load_resources
    from agents.observer.settings import SettingsError, settings_from_args
    from agents.runtime.serve import serve_node
    from agents.runtime.world_model import StartupError, fetch_description, fetch_prior_map
    from protocol.shutdown import stop_on_signals

    def log(text: str) -> None:
        print(f"observer: {text}", file=sys.stderr, flush=True)

    try:
        settings = settings_from_args(args, os.environ)
    except SettingsError as error:
        log(str(error))
        return 2
    try:
        store = AnchorStore.open(settings.resolved_store_path(), settings.agent_id)
    except AnchorStoreError as error:
        log(str(error))
        return 2
    stop = stop_on_signals()
    began = time.monotonic()
    try:
        resources = load_resources(settings.model_dir, DriveParams(observation_planner=settings.planner))
    except ValueError as error:
        log(f"cannot load the perception and planning models from {settings.model_dir}: {error}")
        return 2
    log(f"models loaded in {time.monotonic() - began:.1f} s; anchored: {store.symbols() or 'nothing'} ({store.path})")

    def make_node(bus) -> ObserverNode:
        """The node, planning with the body and the map the world describes (P-6.7, P-6.8)."""
        description = fetch_description(bus, settings.agent_id, settings.world_wait_s, stop)
        room = fetch_prior_map(bus, settings.world_wait_s, stop)
        try:
            drive = drive_params(description, room, resources.drive)
        except ValueError as error:
            raise StartupError(f"cannot use the world's description of {settings.agent_id!r}: {error}") from None
        bounds = room.bounds
        log(
            f"body from the world: {description.model or description.role}; map x [{bounds.x_min_m:g}, "
            f"{bounds.x_max_m:g}] y [{bounds.y_min_m:g}, {bounds.y_max_m:g}] m, {len(room.structures)} structure(s)"
        )
        return ObserverNode(
            bus, settings, store, replace(resources, drive=drive), seed=args.seed, echo=None if args.quiet else log
        )

    return serve_node(
        settings.bus,
        stop,
        make_node,
        lambda bus: f"agent {settings.agent_id!r}, gesturers {settings.gesturer_ids}, root {bus.keys.root!r}; ready",
        log,
    )


def _task(args: argparse.Namespace) -> int:
    import time
    import uuid

    from protocol.bus_config import BusConfigError, bus_config_from_args
    from protocol.codec import DecodeError
    from protocol.messages import Header, ProtocolError, TaskRequest, TaskResult
    from protocol.messages.geometry import Point2D
    from protocol.zenoh_bus import ZenohBus

    try:
        config = bus_config_from_args(args, os.environ)
        task_id = args.task_id or f"task-{uuid.uuid4().hex[:12]}"
        request = TaskRequest(
            header=Header(sender=args.sender, seq=0, stamp_ns=0),
            task_id=task_id,
            action=args.action.replace("-", "_"),
            symbol=args.symbol,
            at=None if args.at is None else Point2D(x_m=args.at[0], y_m=args.at[1]),
        )
    except (BusConfigError, ValueError) as error:
        print(f"task: {error}", file=sys.stderr)
        return 2
    with ZenohBus(config) as bus:
        keys = bus.keys
        results = bus.subscribe(keys.task_result(args.observer), capacity=64)
        presence = bus.watch_presence(keys.presence(args.observer))
        deadline = time.monotonic() + args.wait_for_observer_s
        while not any(e.alive for e in presence.drain()):  # a request before it listens would be lost
            if time.monotonic() > deadline:
                print(f"task: observer {args.observer!r} is not present (no liveliness token)", file=sys.stderr)
                return 1
            bus.wait_for_input(0.2)
        bus.publish(keys.task(args.observer), request)
        where = "" if args.at is None else f" at ({args.at[0]:g}, {args.at[1]:g})"
        what = args.symbol or "what it carries"
        print(f"task {task_id}: {args.action} {what}{where} sent to {args.observer}", file=sys.stderr, flush=True)
        deadline = time.monotonic() + args.timeout_s
        while time.monotonic() < deadline:
            sample = results.get(0.5)
            if sample is None:
                continue
            try:
                message = sample.decode("tasks")
            except DecodeError as error:
                print(f"task: undecodable reply: {error}", file=sys.stderr)
                continue
            if isinstance(message, ProtocolError):
                print(f"task: observer reported {message.code}: {message.detail}", file=sys.stderr)
                return 1
            if isinstance(message, TaskResult) and message.task_id == task_id:
                print(
                    message.model_dump_json(exclude={"header"})
                    if args.json
                    else f"{message.outcome}: {message.symbol or what}, "
                    f"gesture {'used' if message.used_gesture else 'not used'}, "
                    f"{message.attempts} attempts, {message.rounds} rounds, {message.sim_time_s:.1f} s sim"
                    + (f", picked {message.picked_body_handle}" if message.picked_body_handle else "")
                    + (f" ({message.reason})" if message.reason else "")
                )
                return 0 if message.outcome == "succeeded" else 1
        print(f"task {task_id}: no result within {args.timeout_s:g} s (wall)", file=sys.stderr)
        return 1


def register(registry) -> None:
    from agents.observer.settings import add_settings_arguments
    from protocol.bus_config import add_bus_arguments

    observer = registry.add("observer", "run the observer agent (OA) as its own process", _observer)
    add_settings_arguments(observer)
    observer.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of perception's and the visualization's randomness (0; anchoring evaluate --seed)",
    )
    observer.add_argument("--quiet", action="store_true", help="do not echo the log records to stderr")

    task = registry.add("task", "send a task to an observer and wait for its result", _task)
    task.add_argument("observer", metavar="OBSERVER", help="the observer's agent id, e.g. observer")
    task.add_argument(
        "action",
        choices=["pick-up", "pick_up", "place", "bring"],
        help="what to do: pick up SYMBOL; place what it carries (--at, or a free spot it chooses); bring SYMBOL --at",
    )
    task.add_argument(
        "symbol", metavar="SYMBOL", nargs="?", help="the object's symbol, e.g. car (place: optional, what it carries)"
    )
    task.add_argument(
        "--at",
        nargs=2,
        type=float,
        metavar=("X_M", "Y_M"),
        help="place, bring: the floor point to put the object down at, world frame, metres",
    )
    task.add_argument("--task-id", help="default: a fresh random id")
    task.add_argument("--sender", default="operator", help="the operator's agent id in the header (operator)")
    task.add_argument("--timeout-s", type=float, default=600.0, help="wall seconds to wait for the result (600)")
    task.add_argument(
        "--wait-for-observer-s", type=float, default=30.0, help="wall seconds to wait for the observer (30)"
    )
    task.add_argument("--json", action="store_true", help="print the TaskResult as JSON")
    add_bus_arguments(task)
