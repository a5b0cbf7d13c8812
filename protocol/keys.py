"""Key-expression builders: the only place in the code base where keys are spelled out.

Every key lives under one root (default ``anchoring``) so that several deployments can
share a router. Agent ids are single chunks and may not be one of the family names that
sit directly under the root (see docs/protocol.md, "Keys").
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from protocol.identifiers import IDENTIFIER as _CHUNK
from protocol.identifiers import RESERVED_AGENT_IDS, check_agent_id
from protocol.identifiers import ROOT as _ROOT

DEFAULT_ROOT = "anchoring"
__all__ = ["DEFAULT_ROOT", "RESERVED_AGENT_IDS", "Keys", "check_agent_id"]


@dataclass(frozen=True)
class Keys:
    """All key expressions of one deployment. Methods ending in ``_all`` return wildcards."""

    root: str = DEFAULT_ROOT

    def __post_init__(self) -> None:
        if not _ROOT.match(self.root):
            raise ValueError(f"root {self.root!r}: one or more '/'-separated chunks of [A-Za-z0-9_-]")

    def _agent(self, agent_id: str) -> str:
        return check_agent_id(agent_id)

    # -- the world ---------------------------------------------------------------------------
    def clock(self) -> str:
        return f"{self.root}/world/clock"

    def lockstep(self, agent_id: str) -> str:
        return f"{self.root}/world/lockstep/{self._agent(agent_id)}"

    def lockstep_all(self) -> str:
        return f"{self.root}/world/lockstep/*"

    def ips(self, agent_id: str) -> str:
        return f"{self.root}/world/ips/{self._agent(agent_id)}"

    def ips_all(self) -> str:
        return f"{self.root}/world/ips/*"

    def camera(self, agent_id: str) -> str:
        return f"{self.root}/world/{self._agent(agent_id)}/camera"

    def cmd_path(self, agent_id: str) -> str:
        return f"{self.root}/world/{self._agent(agent_id)}/cmd/path"

    def cmd_joints(self, agent_id: str) -> str:
        return f"{self.root}/world/{self._agent(agent_id)}/cmd/joints"

    def cmd_all(self) -> str:
        return f"{self.root}/world/*/cmd/**"

    def state_motion(self, agent_id: str) -> str:
        return f"{self.root}/world/{self._agent(agent_id)}/state/motion"

    def state_joints(self, agent_id: str) -> str:
        return f"{self.root}/world/{self._agent(agent_id)}/state/joints"

    def state_all(self, agent_id: str) -> str:
        return f"{self.root}/world/{self._agent(agent_id)}/state/**"

    def state_any(self) -> str:
        """Every robot's state keys (the world counts what others publish there as wakes, P-4.4)."""
        return f"{self.root}/world/*/state/**"

    def pick(self, agent_id: str) -> str:
        return f"{self.root}/world/{self._agent(agent_id)}/pick"

    def place(self, agent_id: str) -> str:
        """Queryable on the world: put robot ``agent_id``'s carried object down (1.2, P-6.10)."""
        return f"{self.root}/world/{self._agent(agent_id)}/place"

    def description(self, agent_id: str) -> str:
        """Queryable on the world: robot ``agent_id``'s RobotDescription (protocol 1.1, P-6.7)."""
        return f"{self.root}/world/{self._agent(agent_id)}/description"

    def prior_map(self) -> str:
        """Queryable on the world: the PriorMap of the room's static structure (1.1, P-6.8)."""
        return f"{self.root}/world/map"

    def truth_state(self) -> str:
        return f"{self.root}/world/truth/state"

    def truth_events(self) -> str:
        return f"{self.root}/world/truth/events"

    def truth_all(self) -> str:
        return f"{self.root}/world/truth/**"

    def experimenter(self) -> str:
        return f"{self.root}/world/experimenter"

    def world_scene(self) -> str:
        """The world's bodies as foxglove.SceneUpdate (from truth, for viewers and the recorder)."""
        return f"{self.root}/world/scene"

    def world_tf(self) -> str:
        """The robots' frames as foxglove.FrameTransforms (from truth, for viewers and the recorder)."""
        return f"{self.root}/world/tf"

    # -- between agents -----------------------------------------------------------------------
    def link(self, receiver_id: str) -> str:
        return f"{self.root}/link/{self._agent(receiver_id)}"

    def link_all(self) -> str:
        return f"{self.root}/link/*"

    def task(self, agent_id: str) -> str:
        return f"{self.root}/tasks/{self._agent(agent_id)}"

    def task_result(self, agent_id: str) -> str:
        return f"{self.root}/tasks/{self._agent(agent_id)}/result"

    def tasks_all(self) -> str:
        return f"{self.root}/tasks/**"

    # -- presence and introspection ---------------------------------------------------------
    def presence(self, agent_id: str) -> str:
        return f"{self.root}/agents/{self._agent(agent_id)}"

    def presence_all(self) -> str:
        return f"{self.root}/agents/*"

    def world_presence(self) -> str:
        """The world's liveliness token (P-3.4): its loss ends everything that depends on the world."""
        return f"{self.root}/world/presence"

    def info(self, agent_id: str) -> str:
        return f"{self.root}/agents/{self._agent(agent_id)}/info"

    def viz(self, agent_id: str, name: str) -> str:
        if not re.match(r"^[a-z0-9_\-]+(/[a-z0-9_\-]+)*$", name):
            raise ValueError(f"viz name {name!r}: '/'-separated chunks of [a-z0-9_-]")
        return f"{self.root}/{self._agent(agent_id)}/viz/{name}"

    def viz_all(self, agent_id: str) -> str:
        return f"{self.root}/{self._agent(agent_id)}/viz/**"

    def log(self, agent_id: str) -> str:
        return f"{self.root}/{self._agent(agent_id)}/log"

    def bench(self, name: str) -> str:
        """Keys for `anchoring bench bus` traffic only."""
        if not _CHUNK.match(name):
            raise ValueError(f"bench key {name!r}: one chunk of [a-z0-9_-]")
        return f"{self.root}/bench/{name}"

    def everything(self) -> str:
        return f"{self.root}/**"

    # -- the other way round ------------------------------------------------------------------
    def family_of(self, key: str) -> str | None:
        """The message family a concrete key belongs to (``link``, ``camera``...), or None."""
        prefix = self.root + "/"
        if not key.startswith(prefix):
            return None
        parts = key[len(prefix) :].split("/")
        match parts:
            case ["world", "clock"]:
                return "clock"
            case ["world", "lockstep", _]:
                return "lockstep"
            case ["world", "ips", _]:
                return "ips"
            case ["world", "truth", "state" | "events"]:
                return "truth"
            case ["world", "experimenter"]:
                return "experimenter"
            case ["world", "map"]:
                return "map"
            case ["world", "scene" | "tf"]:
                return "viz"
            case ["world", _, "camera"]:
                return "camera"
            case ["world", _, "pick"]:
                return "pick"
            case ["world", _, "place"]:
                return "place"
            case ["world", _, "description"]:
                return "description"
            case ["world", _, "cmd", "path" | "joints"]:
                return "cmd"
            case ["world", _, "state", "motion" | "joints"]:
                return "state"
            case ["link", _]:
                return "link"
            case ["tasks", _] | ["tasks", _, "result"]:
                return "tasks"
            case ["agents", _, "info"]:
                return "info"
            case [agent, "viz", *rest] if rest and agent not in RESERVED_AGENT_IDS:
                return "viz"
            case [agent, "log"] if agent not in RESERVED_AGENT_IDS:
                return "log"
            case _:
                return None

    def agent_of(self, key: str) -> str | None:
        """The agent a per-agent key is about (receiver of a link key, subject of ips...)."""
        prefix = self.root + "/"
        if not key.startswith(prefix):
            return None
        parts = key[len(prefix) :].split("/")
        match parts:
            case ["world", "lockstep" | "ips", agent]:
                return agent
            case ["world", "clock" | "experimenter" | "scene" | "tf" | "map"] | ["world", "truth", *_]:
                return None
            case ["world", agent, *_]:
                return agent
            case ["link" | "tasks" | "agents", agent, *_]:
                return agent
            case [agent, "viz" | "log", *_]:
                return agent
            case _:
                return None
