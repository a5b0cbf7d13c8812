"""The one place that says which modules are pure and what they must not import.

Pure modules (planning, models, perception, dialogue policies) take time and randomness as
arguments and do no I/O on the bus, so the same code runs live and offline from a recording.
tests/test_import_rules.py enforces this list.
"""

PURE_PACKAGES: tuple[str, ...] = (
    "agents.planning",
    "agents.observer.perception",
    "agents.gesturer.policy",
    "agents.gesturer.policy_types",
    "agents.gesturer.ik",
    "agents.gesturer.pointing_pose",
    "agents.gesturer.perception",
    "agents.observer.tasks",
    "agents.observer.policy",
    "agents.observer.policy_io",
    "agents.observer.policy_state",
    "agents.observer.anchor_model",
    "protocol.messages",
    "protocol.keys",
    "protocol.codec",
    "protocol.version",
    "protocol.identifiers",
    "protocol.timing",
    "protocol.frames",
    "protocol.kinematics",
    "world_sim.kinematics",
    "world_sim.camera",
    "world_sim.motion",
    "world_sim.lockstep",
    "world_sim.layout",
    "world_sim.results",
    "world_sim.scene_viz",
    "world_sim.description",
    "world_sim.footprints",
)

# pybullet_data is allowed: a data-only package (mesh files and their path), no engine.
FORBIDDEN_IN_PURE: tuple[str, ...] = (
    "zenoh",
    "mcap",
    "pybullet",
    "protocol.zenoh_bus",
    "protocol.cli",
)

AGENT_PACKAGE = "agents"
"""What a deployed agent runs: it knows its body and the room from the world's
RobotDescription and PriorMap (P-6.7, P-6.8), never from the simulator's code."""

FORBIDDEN_IN_AGENTS: tuple[str, ...] = ("world_sim",)

AGENT_LAB_MODULES: tuple[str, ...] = (
    "agents.gesturer.cli",
    "agents.gesturer.training_render",
    "agents.gesturer.gesture_bench",
    "agents.planning.bench",
    "agents.planning.cli",
    "agents.planning.figures",
    "agents.planning.scenes",
    "agents.observer.calibration",
)
"""Offline tools that still live in agents/ and run the world in-process (detector training,
benches, calibration, the paper's figures): exempt from FORBIDDEN_IN_AGENTS. They move to lab/
(issue 19); an entry that no longer exists is ignored."""
