"""Who may do what on the bus: Zenoh's own access control, generated from the key table (P-1.10,
P-1.11, docs/security.md).

Each process of a deployment authenticates to the router with its own user name (Zenoh's
user/password authentication) and gets exactly the grants of its role, checked by the router on
what it receives from that process (``ingress``): which keys it may publish on, subscribe to,
query, serve (and answer), and which liveliness tokens it may declare or watch. What the router
forwards (``egress``) is not filtered again: a process only receives what it was allowed to
subscribe to or ask for. Everything else is denied. Pure: builds the ``access_control`` section
of a native Zenoh configuration as a dict; ``anchoring/security.py`` writes the files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from protocol.keys import Keys

ALL_MESSAGES = (
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)
"""Zenoh 1.x's message kinds an ACL rule can name (zenoh-config ``AclMessage``)."""


@dataclass(frozen=True)
class Grants:
    """What one process may send the router: key expressions per kind of message."""

    publish: tuple[str, ...] = ()
    subscribe: tuple[str, ...] = ()
    query: tuple[str, ...] = ()
    serve: tuple[str, ...] = ()
    token: tuple[str, ...] = ()
    watch: tuple[str, ...] = ()

    def rules(self) -> dict[str, tuple[tuple[str, ...], tuple[str, ...]]]:
        """Rule suffix -> (messages, key expressions), for the kinds this process is given."""
        kinds = {
            "publish": (("put",), self.publish),
            "subscribe": (("declare_subscriber",), self.subscribe),
            "query": (("query",), self.query),
            "serve": (("declare_queryable", "reply"), self.serve),
            "token": (("liveliness_token",), self.token),
            "watch": (("declare_liveliness_subscriber", "liveliness_query"), self.watch),
        }
        return {name: (messages, keys) for name, (messages, keys) in kinds.items() if keys}


@dataclass(frozen=True)
class Deployment:
    """The processes of one deployment: its agents by role, and the tools it runs."""

    gesturers: tuple[str, ...]
    observers: tuple[str, ...]
    tools: tuple[str, ...] = ("operator", "recorder", "view", "health")
    keys: Keys = field(default_factory=Keys)

    @property
    def users(self) -> tuple[str, ...]:
        return ("world", *self.gesturers, *self.observers, *self.tools)


def _agent(keys: Keys, agent_id: str, peers: tuple[str, ...], observer: bool) -> Grants:
    """P-1.10's agent row: its own keys only, never truth, never the experimenter (P-1.6)."""
    r = keys.root
    return Grants(
        publish=(
            keys.lockstep(agent_id),
            f"{r}/world/{agent_id}/cmd/*",
            *(keys.link(peer) for peer in peers),
            keys.task_result(agent_id),
            keys.viz_all(agent_id),
            keys.log(agent_id),
        ),
        subscribe=(
            keys.clock(),
            keys.ips_all(),
            keys.state_all(agent_id),
            keys.link(agent_id),
            keys.task(agent_id),
        ),
        query=(
            keys.description(agent_id),
            keys.prior_map(),
            keys.camera(agent_id),
            *((keys.pick(agent_id), keys.place(agent_id)) if observer else ()),
            *(keys.info(peer) for peer in peers),
        ),
        serve=(keys.info(agent_id),),
        token=(keys.presence(agent_id),),
        watch=(keys.presence_all(), keys.world_presence()),
    )


def role_grants(deployment: Deployment) -> dict[str, Grants]:
    """User name -> its grants, for every process of ``deployment``."""
    keys, r = deployment.keys, deployment.keys.root
    grants: dict[str, Grants] = {
        "world": Grants(  # the only publisher of the clock, state, positioning and truth
            publish=(
                keys.clock(),
                keys.ips_all(),
                f"{r}/world/*/state/**",
                keys.truth_all(),
                keys.world_scene(),
                keys.world_tf(),
            ),
            subscribe=(keys.lockstep_all(), keys.link_all(), keys.tasks_all(), keys.cmd_all(), keys.state_any()),
            serve=(
                f"{r}/world/*/camera",
                f"{r}/world/*/pick",
                f"{r}/world/*/place",
                f"{r}/world/*/description",
                keys.prior_map(),
                keys.experimenter(),
            ),
            token=(keys.world_presence(),),
            watch=(keys.presence_all(),),
        )
    }
    for gesturer in deployment.gesturers:
        grants[gesturer] = _agent(keys, gesturer, deployment.observers, observer=False)
    for observer in deployment.observers:
        grants[observer] = _agent(keys, observer, deployment.gesturers, observer=True)
    tools = {
        "operator": Grants(  # the only sender of tasks and the only user of the experimenter
            publish=(*(keys.task(o) for o in deployment.observers), keys.lockstep("operator")),
            subscribe=(keys.clock(), keys.tasks_all(), keys.link_all(), keys.truth_events()),
            query=(keys.experimenter(), f"{r}/agents/*/info"),
            token=(keys.presence("operator"),),
            watch=(keys.presence_all(), keys.world_presence()),
        ),
        "recorder": Grants(  # reads everything, says nothing but that it is there
            subscribe=(keys.everything(),),
            token=(keys.presence("recorder"),),
            watch=(keys.presence_all(), keys.world_presence()),
        ),
        "view": Grants(subscribe=(keys.everything(),), watch=(keys.presence_all(), keys.world_presence())),
        "health": Grants(  # `anchoring health` in a healthcheck: presence, the map query, the clock
            subscribe=(keys.clock(),),
            query=(keys.prior_map(),),
            watch=(keys.presence_all(), keys.world_presence()),
        ),
    }
    grants.update({tool: tools[tool] for tool in deployment.tools if tool in tools})
    return grants


def access_control(deployment: Deployment) -> dict[str, Any]:
    """The ``access_control`` section of the router's Zenoh configuration (deny by default)."""
    rules: list[dict[str, Any]] = [
        {
            "id": "forward",
            "permission": "allow",
            "flows": ["egress"],
            "messages": list(ALL_MESSAGES),
            "key_exprs": ["**"],
        }
    ]
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for user, grants in role_grants(deployment).items():
        subjects.append({"id": user, "usernames": [user]})
        ids: list[str] = []
        for name, (messages, key_exprs) in grants.rules().items():
            rule_id = f"{user}-{name}"
            rules.append(
                {
                    "id": rule_id,
                    "permission": "allow",
                    "flows": ["ingress"],
                    "messages": list(messages),
                    "key_exprs": list(key_exprs),
                }
            )
            ids.append(rule_id)
        policies.append({"id": user, "rules": ["forward", *ids], "subjects": [user]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def grants_table(deployment: Deployment) -> str:
    """The grants as the Markdown table of docs/security.md (``{r}`` for the root)."""
    columns = ("publish", "subscribe", "query", "serve", "token", "watch")
    root = deployment.keys.root
    lines = [
        "| user | publishes on | subscribes to | queries | serves (and answers) | token | watches tokens |",
        "|---|---|---|---|---|---|---|",
    ]
    for user, grants in role_grants(deployment).items():
        cells = [
            ", ".join(f"`{'{r}' + key[len(root) :]}`" for key in getattr(grants, column)) or "-" for column in columns
        ]
        lines.append(f"| {user} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
