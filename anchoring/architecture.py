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
    "world_sim.kinematics",
    "world_sim.camera",
    "world_sim.motion",
    "world_sim.lockstep",
    "world_sim.layout",
    "world_sim.results",
    "world_sim.scene_viz",
)

# pybullet_data is allowed: a data-only package (mesh files and their path), no engine.
FORBIDDEN_IN_PURE: tuple[str, ...] = (
    "zenoh",
    "mcap",
    "pybullet",
    "protocol.zenoh_bus",
    "protocol.cli",
)
