"""The one place that says how the code is layered, which modules are pure, and what they
must not import. tests/test_import_rules.py enforces all three.

Layers: an import points to the module's own package or to a package of a lower layer;
packages of one layer are independent of each other (the gesturer never imports the
observer, lab never imports conformance). ``anchoring.cli`` finds each package's commands by
name (its COMMAND_MODULES), not by import, so the entry point can list lab's commands.

Pure modules (planning, models, perception, dialogue policies, the observer's activities) take
time and randomness as arguments and do no I/O on the bus, so the same code runs live and
offline from a recording. Listed one module at a time: a package may also hold its shell, a
CLI or a file writer, and a new module is pure only once it is listed here.
"""

LAYERS: tuple[tuple[str, ...], ...] = (
    ("protocol",),
    ("agents.runtime", "agents.planning"),
    ("agents.gesturer", "agents.observer", "world_sim"),
    ("recordings",),
    ("anchoring",),
    ("conformance", "lab"),
)
"""Lowest first. ``agents`` is split into its sub-packages: each is a layer member of its own.
The world and the agents are siblings, so neither imports the other: an agent knows its body
and the room from the world's RobotDescription and PriorMap (P-6.7, P-6.8), never from the
simulator's code, and so runs against any world that speaks the protocol."""

PURE_MODULES: tuple[str, ...] = (
    # the Planning core
    "agents.planning.candidates",
    "agents.planning.detection_gp",
    "agents.planning.fov",
    "agents.planning.gesture_plan",
    "agents.planning.grid",
    "agents.planning.inputs",
    "agents.planning.lattice",
    "agents.planning.objective",
    "agents.planning.observation_plan",
    "agents.planning.pointing",
    # the agents' shared kit: payload peeking, seq outbox and filter, log levels, terminal
    # statuses, the wait for a message's tick
    "agents.runtime.payload",
    "agents.runtime.sequence",
    "agents.runtime.logs",
    "agents.runtime.status",
    "agents.runtime.ticks",
    # the gesturer: dialogue policy, IK, pointing pose, detector and localization
    "agents.gesturer.policy",
    "agents.gesturer.policy_types",
    "agents.gesturer.ik",
    "agents.gesturer.pointing_pose",
    "agents.gesturer.plan_in_view",
    "agents.gesturer.plan_viz",
    "agents.gesturer.locate",
    "agents.gesturer.perception.colour",
    "agents.gesturer.perception.detector",
    "agents.gesturer.perception.features",
    "agents.gesturer.perception.gdt",
    "agents.gesturer.perception.localization",
    "agents.gesturer.perception.model",
    "agents.gesturer.perception.shape_stage",
    "agents.gesturer.perception.floor_obstacles",
    "agents.gesturer.unknown_obstacles",
    # the observer: task planning, dialogue policy, perception, activities, telemetry builders
    "agents.observer.tasks.execution",
    "agents.observer.tasks.planner",
    "agents.observer.tasks.problem",
    "agents.observer.policy",
    "agents.observer.policy_io",
    "agents.observer.policy_state",
    "agents.observer.anchor_model",
    "agents.observer.approach",
    "agents.observer.box_route",
    "agents.observer.obstacles",
    "agents.observer.view",
    "agents.observer.telemetry",
    "agents.observer.viz",
    "agents.observer.activities",
    "agents.observer.activities.base",
    "agents.observer.activities.drive",
    "agents.observer.activities.observation_pose",
    "agents.observer.activities.observe",
    "agents.observer.activities.detect",
    "agents.observer.activities.pick",
    "agents.observer.perception.cloud",
    "agents.observer.perception.floor",
    "agents.observer.perception.frames",
    "agents.observer.perception.gesture",
    "agents.observer.perception.object_model",
    "agents.observer.perception.params",
    "agents.observer.perception.randomness",
    "agents.observer.perception.pipeline",
    "agents.observer.perception.segmentation",
    "agents.observer.perception.selection",
    # the wire contract
    "protocol.messages",
    "protocol.messages.agents",
    "protocol.messages.base",
    "protocol.messages.errors",
    "protocol.messages.foxglove",
    "protocol.messages.geometry",
    "protocol.messages.link",
    "protocol.messages.tasks",
    "protocol.messages.viz",
    "protocol.messages.world",
    "protocol.keys",
    "protocol.codec",
    "protocol.replies",
    "protocol.version",
    "protocol.identifiers",
    "protocol.timing",
    "protocol.frames",
    "protocol.kinematics",
    # the world's pure parts (the engine itself is pybullet)
    "world_sim.kinematics",
    "world_sim.camera",
    "world_sim.motion",
    "world_sim.lockstep",
    "world_sim.layout",
    "world_sim.results",
    "world_sim.scene_viz",
    "world_sim.description",
    "world_sim.footprints",
    "world_sim.gripper",
)

# pybullet_data is allowed: a data-only package (mesh files and their path), no engine.
FORBIDDEN_IN_PURE: tuple[str, ...] = (
    "zenoh",
    "mcap",
    "pybullet",
    "protocol.zenoh_bus",
    "protocol.cli",
    "lab",
)
