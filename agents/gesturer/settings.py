"""The gesturer's settings: one pydantic model, loaded from file, environment and flags.

Precedence, lowest first: defaults, a YAML/JSON file (``--config``), environment variables,
then command-line flags. Environment variables are ``ANCHORING_GESTURER_<FIELD>`` with ``__``
between nested names (``ANCHORING_GESTURER_TIMEOUTS__PLEASE_POINT_S=120``,
``ANCHORING_GESTURER_HOLD_S=2.5``); values are parsed as YAML scalars. The bus section follows
protocol/bus_config.py (its own ``ANCHORING_ZENOH_*`` variables and ``--mode``/``--connect``
flags), layered the same way over the file's ``bus:`` mapping.

Nothing is read at import time; ``load_settings`` does the reading.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from agents.gesturer.pointing_pose import SceneParams
from agents.gesturer.policy_types import DialogueTimeouts, PolicyConfig
from agents.gesturer.search import SearchMap, SearchParams, view_template
from agents.planning.gesture_plan import PointingParams
from agents.planning.grid import Disc
from agents.planning.lattice import MotionParams
from agents.planning.planners import GesturerPlanner
from agents.runtime.settings import SettingsError, bus_flags, load_layered
from protocol import timing
from protocol.bus_config import BusConfig, add_bus_arguments
from protocol.identifiers import IDENTIFIER_PATTERN
from protocol.kinematics import RobotBody
from protocol.messages import MapBounds

ENV_PREFIX = "ANCHORING_GESTURER_"
DEFAULT_MODEL_DIR = Path(__file__).resolve().parent / "models"

Positive = Annotated[float, Field(gt=0.0)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TimeoutSettings(_Strict):
    """Dialogue deadlines, simulation seconds (docs/protocol.md Section 5 table, P-5.10; the
    defaults are protocol/timing.py's)."""

    show_reply_s: Positive = timing.SHOW_REPLY_S
    show_reply_budget_s: Positive = 8.0
    ready_to_point_s: Positive = timing.READY_TO_POINT_S
    please_point_s: Positive = timing.PLEASE_POINT_S
    gesture_start_s: Positive = timing.GESTURE_START_S
    pointing_done_s: Positive = timing.POINTING_DONE_S
    observation_result_s: Positive = timing.OBSERVATION_RESULT_S
    after_result_s: Positive = timing.NEXT_STEP_S
    retract_margin_s: Positive = 30.0

    @model_validator(mode="after")
    def _budget(self) -> TimeoutSettings:
        if self.show_reply_budget_s > self.show_reply_s:
            raise ValueError("show_reply_budget_s: must not exceed show_reply_s (the reply must be in time, P-5.2)")
        return self


class GesturerSettings(_Strict):
    """Everything configurable about a gesturer process. Speeds in m/s and rad/s, times in
    simulation seconds, kappa the planner's vMF concentration (dimensionless, paper: 65).
    The body (arms, footprint, maximum speeds) and the map's bounds are not settings: they
    come from the world's RobotDescription and PriorMap at start-up (P-6.7, P-6.8)."""

    agent_id: Annotated[str, Field(pattern=IDENTIFIER_PATTERN)] = "gesturer"
    model_dir: Path = DEFAULT_MODEL_DIR
    known_symbols: list[str] | None = Field(None, description="None: every model file in model_dir")
    linear_speed_m_s: Annotated[float, Field(gt=0.0, le=5.0)] = 0.4
    angular_speed_rad_s: Annotated[float, Field(gt=0.0, le=10.0)] = 0.5
    kappa: Positive = 65.0
    hold_s: Annotated[float, Field(ge=0.0, le=60.0)] = 3.0
    arm_speed_rad_s: Annotated[float, Field(gt=0.0, le=2.0)] = 1.0
    preferred_arm: Literal["left", "right"] = "right"
    arm_side_tie_m: Annotated[float, Field(ge=0.0)] = 0.02
    max_attempts: Annotated[int, Field(ge=1, le=100)] = timing.ATTEMPTS_PER_ROUND
    max_rounds: Annotated[int, Field(ge=1, le=100)] = timing.ROUNDS
    search_budget_s: Annotated[float, Field(gt=0.0, lt=timing.READY_TO_POINT_S)] = Field(
        400.0, description="simulation seconds an active search may take after accepting (P-5.3)"
    )
    max_replans_per_round: Annotated[int, Field(ge=0, le=100)] = 2
    confirm_tolerance_m: Positive = 0.15
    planning_resolution_m: Positive = 0.1
    object_radius_m: Positive = 0.1
    t_detect_s: Annotated[float, Field(ge=0.0)] = 1.0
    planner: GesturerPlanner = Field(
        "expected-time", description="where to point from: expected-time (eqs 4-8), max-probability (eq 3), stay"
    )
    timeouts: TimeoutSettings = TimeoutSettings()
    world_wait_s: Positive = Field(120.0, description="wall seconds to wait at start-up for the world's description")
    bus: BusConfig = BusConfig()

    @model_validator(mode="after")
    def _hold(self) -> GesturerSettings:
        if not self.hold_s < self.timeouts.pointing_done_s:
            raise ValueError("hold_s: must be shorter than timeouts.pointing_done_s")
        return self

    def scene_params(self, bounds: MapBounds, body: RobotBody, static_discs: tuple[Disc, ...] = ()) -> SceneParams:
        """The planner's inputs: the prior map's ``bounds`` and structure (``static_discs``,
        agents/planning/static_map.py) and the body's footprint, shoulder height and camera
        (the nearest pointing pose keeps 0.1 m beyond where its camera first sees the floor,
        as the retreat does: the confirm look must see the target)."""
        self.check_body(body)
        near_m = float(view_template(body, SearchParams.reach_m).distance_m.min())
        arm_time_s = 2.0 * math.radians(90.0) / self.arm_speed_rad_s  # raise from hanging, and retract
        return SceneParams(
            bounds.x_min_m,
            bounds.x_max_m,
            bounds.y_min_m,
            bounds.y_max_m,
            resolution_m=self.planning_resolution_m,
            footprint_radius_m=body.base.footprint_radius_m,
            object_radius_m=self.object_radius_m,
            pointing=PointingParams(
                motion=MotionParams(
                    linear_speed_m_s=self.linear_speed_m_s, angular_speed_rad_s=self.angular_speed_rad_s
                ),
                kappa=self.kappa,
                shoulder_height_m=body.shoulder_height_m,
                t_detect_s=self.t_detect_s,
                t_arm_s=arm_time_s + self.hold_s,
                planner=self.planner,
            ),
            static_discs=static_discs,
            min_pointing_range_m=near_m + 0.1,
        )

    def search_map(self, bounds: MapBounds, body: RobotBody, static_discs: tuple[Disc, ...] = ()) -> SearchMap:
        """The room for the active search from the prior map (P-6.8): its bounds and structure,
        the body's footprint, the planning resolution."""
        return SearchMap.from_prior_map(
            (bounds.x_min_m, bounds.x_max_m, bounds.y_min_m, bounds.y_max_m),
            static_discs,
            body.base.footprint_radius_m,
            self.planning_resolution_m,
        )

    def check_body(self, body: RobotBody) -> None:
        """SettingsError when these settings ask more of ``body`` than it has (P-6.2, P-6.3)."""
        if not body.arms:
            raise SettingsError(f"{body.agent_id}: its robot description has no arms; a gesturer points with one")
        if self.preferred_arm not in body.arms:
            raise SettingsError(f"preferred_arm: {body.agent_id} has no {self.preferred_arm} arm")
        base = body.base
        for name, value, limit in (
            ("linear_speed_m_s", self.linear_speed_m_s, base.max_linear_speed_m_s),
            ("angular_speed_rad_s", self.angular_speed_rad_s, base.max_angular_speed_rad_s),
        ):
            if value > limit:
                raise SettingsError(f"{name}: {value:g} is above the robot's maximum {limit:g} (its description)")

    def policy_config(
        self, known_symbols: frozenset[str], body: RobotBody, search_map: SearchMap | None = None
    ) -> PolicyConfig:
        """The pure policy's configuration; ``known_symbols`` those with a loaded model; ``body``
        the robot's, from its RobotDescription; ``search_map`` the room to search, from the
        PriorMap (``search_map`` below)."""
        self.check_body(body)
        return PolicyConfig(
            agent_id=self.agent_id,
            known_symbols=frozenset(known_symbols),
            body=body,
            hold_s=self.hold_s,
            arm_speed_rad_s=self.arm_speed_rad_s,
            preferred_arm=self.preferred_arm,
            arm_side_tie_m=self.arm_side_tie_m,
            linear_speed_m_s=self.linear_speed_m_s,
            angular_speed_rad_s=self.angular_speed_rad_s,
            max_attempts=self.max_attempts,
            max_rounds=self.max_rounds,
            search_budget_s=self.search_budget_s,
            search_map=search_map,
            max_replans_per_round=self.max_replans_per_round,
            confirm_tolerance_m=self.confirm_tolerance_m,
            timeouts=DialogueTimeouts(**self.timeouts.model_dump()),
        )


def load_settings(
    file: Path | None = None,
    env: Mapping[str, str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    bus_overrides: Mapping[str, Any] | None = None,
    bus_file: Path | None = None,
) -> GesturerSettings:
    """Defaults < ``file`` < ``env`` < ``overrides`` (None values skipped; nested mappings
    merge); SettingsError if bad. The bus: ``file``'s ``bus:`` < ``bus_file`` <
    ANCHORING_ZENOH_* < ``bus_overrides`` (agents/runtime/settings.py)."""
    return load_layered(GesturerSettings, "gesturer", ENV_PREFIX, file, env, overrides, bus_overrides, bus_file)


def add_settings_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``anchoring gesturer`` (with the bus flags of protocol/bus_config.py)."""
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


def settings_from_args(args: argparse.Namespace, env: Mapping[str, str]) -> GesturerSettings:
    return load_settings(
        getattr(args, "config", None),
        env,
        {
            "agent_id": getattr(args, "agent_id", None),
            "model_dir": getattr(args, "model_dir", None),
            "kappa": getattr(args, "kappa", None),
            "hold_s": getattr(args, "hold_s", None),
            "linear_speed_m_s": getattr(args, "linear_speed_m_s", None),
            "angular_speed_rad_s": getattr(args, "angular_speed_rad_s", None),
            "planner": getattr(args, "planner", None),
        },
        bus_flags(args),
        getattr(args, "bus_config", None),
    )
