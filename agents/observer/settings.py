"""The observer's settings: one pydantic model, loaded from file, environment and flags.

Precedence, lowest first: defaults, a YAML/JSON file (``--config``), environment variables,
then command-line flags. Environment variables are ``ANCHORING_OBSERVER_<FIELD>`` with ``__``
between nested names (``ANCHORING_OBSERVER_DIALOGUE__READY_TIMEOUT_S=300``,
``ANCHORING_OBSERVER_STORE_PATH=/var/lib/oa.json``); values are parsed as YAML scalars. The
bus section follows protocol/bus_config.py (``ANCHORING_ZENOH_*`` and ``--mode``/``--connect``
flags), layered the same way over the file's ``bus:`` mapping.

Nothing is read at import time; ``load_settings`` does the reading.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from agents.observer.policy_state import DialogueLimits
from agents.planning.planners import ObserverPlanner
from agents.runtime.settings import SettingsError as SettingsError  # re-exported: callers catch it from here
from agents.runtime.settings import bus_flags, load_layered
from protocol import timing
from protocol.bus_config import BusConfig, add_bus_arguments
from protocol.identifiers import IDENTIFIER_PATTERN

ENV_PREFIX = "ANCHORING_OBSERVER_"
DEFAULT_MODEL_DIR = Path(__file__).resolve().parent / "models"
AgentIdField = Annotated[str, Field(pattern=IDENTIFIER_PATTERN)]
Positive = Annotated[float, Field(gt=0.0)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class DialogueSettings(_Strict):
    """Attempts, rounds and deadlines in simulation seconds (docs/protocol.md Section 5 table,
    P-5.7 to P-5.10; the defaults are protocol/timing.py's), plus the observer's own local
    deadlines and its replanning bound."""

    attempts_per_round: Annotated[int, Field(ge=1, le=100)] = timing.ATTEMPTS_PER_ROUND
    max_rounds: Annotated[int, Field(ge=1, le=100)] = timing.ROUNDS
    show_reply_timeout_s: Positive = timing.SHOW_REPLY_S
    ready_timeout_s: Positive = timing.READY_TO_POINT_S
    gesture_start_timeout_s: Positive = timing.GESTURE_START_S
    pointing_done_timeout_s: Positive = timing.POINTING_DONE_S
    perception_timeout_s: Positive = 60.0
    relocation_timeout_s: Positive = 600.0
    detection_timeout_s: Positive = 120.0
    pick_timeout_s: Positive = 600.0
    max_task_replans: Annotated[int, Field(ge=0, le=100)] = 3


class ObserverSettings(_Strict):
    """Everything configurable about an observer process. Speeds in m/s and rad/s, times in
    simulation seconds. ``store_path`` None: ``out/observer/<agent_id>-anchors.json``."""

    agent_id: AgentIdField = "observer"
    gesturer_ids: list[AgentIdField] = Field(
        default_factory=lambda: ["gesturer"], description="gesturers to ask, in order of preference"
    )
    store_path: Path | None = None
    model_dir: Path = DEFAULT_MODEL_DIR
    linear_speed_m_s: Annotated[float, Field(gt=0.0, le=5.0)] = 0.5
    angular_speed_rad_s: Annotated[float, Field(gt=0.0, le=10.0)] = 1.0
    dialogue: DialogueSettings = DialogueSettings()
    world_wait_s: Positive = Field(120.0, description="wall seconds to wait at start-up for the world's description")
    planner: ObserverPlanner = Field(
        "expected-time", description="where to watch from: expected-time (eq 13), nearest, stay"
    )
    bus: BusConfig = BusConfig()

    def resolved_store_path(self) -> Path:
        return (
            self.store_path
            if self.store_path is not None
            else Path("out") / "observer" / f"{self.agent_id}-anchors.json"
        )

    def dialogue_limits(self) -> DialogueLimits:
        """The pure policy's limits."""
        return DialogueLimits(**self.dialogue.model_dump())


def load_settings(
    file: Path | None = None,
    env: Mapping[str, str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    bus_overrides: Mapping[str, Any] | None = None,
    bus_file: Path | None = None,
) -> ObserverSettings:
    """Defaults < ``file`` < ``env`` < ``overrides`` (None values skipped; nested mappings
    merge); SettingsError if bad. The bus: ``file``'s ``bus:`` < ``bus_file`` <
    ANCHORING_ZENOH_* < ``bus_overrides`` (agents/runtime/settings.py)."""
    return load_layered(ObserverSettings, "observer", ENV_PREFIX, file, env, overrides, bus_overrides, bus_file)


def add_settings_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``anchoring observer`` (with the bus flags of protocol/bus_config.py)."""
    parser.add_argument("--config", type=Path, help="YAML/JSON file with ObserverSettings fields")
    parser.add_argument("--agent-id", help="this observer's agent id (default observer)")
    parser.add_argument(
        "--gesturer",
        action="append",
        dest="gesturer_ids",
        metavar="ID",
        help="a gesturer to ask (repeatable; default gesturer)",
    )
    parser.add_argument("--store", type=Path, dest="store_path", help="anchor store file")
    parser.add_argument("--model-dir", type=Path, help="directory of the perception model files")
    parser.add_argument("--linear-speed", type=float, dest="linear_speed_m_s", help="driving speed, m/s")
    parser.add_argument("--angular-speed", type=float, dest="angular_speed_rad_s", help="turning speed, rad/s")
    parser.add_argument("--attempts", type=int, dest="attempts_per_round", help="gesture attempts per round (3)")
    parser.add_argument("--rounds", type=int, dest="max_rounds", help="relocation rounds per conversation (3)")
    parser.add_argument(
        "--planner",
        choices=["expected-time", "nearest", "stay"],
        help="where to watch from (default expected-time; agents/planning/planners.py)",
    )
    add_bus_arguments(parser)


def settings_from_args(args: argparse.Namespace, env: Mapping[str, str]) -> ObserverSettings:
    dialogue = {name: getattr(args, name, None) for name in ("attempts_per_round", "max_rounds")}
    return load_settings(
        getattr(args, "config", None),
        env,
        {
            "agent_id": getattr(args, "agent_id", None),
            "gesturer_ids": getattr(args, "gesturer_ids", None),
            "store_path": getattr(args, "store_path", None),
            "model_dir": getattr(args, "model_dir", None),
            "linear_speed_m_s": getattr(args, "linear_speed_m_s", None),
            "angular_speed_rad_s": getattr(args, "angular_speed_rad_s", None),
            "planner": getattr(args, "planner", None),
            "dialogue": {k: v for k, v in dialogue.items() if v is not None},
        },
        bus_flags(args),
        getattr(args, "bus_config", None),
    )
