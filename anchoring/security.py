"""`anchoring security --scenario S --out DIR`: the files that turn on authentication and access
control for one deployment (docs/security.md).

Writes, with fresh random passwords (readable by the owner only):
- ``credentials.txt``, the router's user/password dictionary (one ``user:password`` a line);
- ``router.json5``, a native Zenoh configuration for ``anchoring router --config``: user/password
  authentication and the ACL generated from the key table (protocol/access.py);
- ``{user}.json5`` for every process (world, each agent, operator, recorder, view), each holding
  only that process's credentials, for ``--zenoh-config`` (or ``ANCHORING_ZENOH_CONFIG``).
The demo and campaign sessions write a set per session (anchoring/session.py).
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import sys
from dataclasses import dataclass
from pathlib import Path

from protocol.access import Deployment, access_control

ROUTER_USER = "router"


@dataclass(frozen=True)
class SecurityFiles:
    """Where one deployment's files are: the router's configuration and each user's."""

    directory: Path
    router_config: Path
    client_configs: dict[str, Path]

    def client(self, user: str) -> Path:
        return self.client_configs[user]


def _write_private(path: Path, text: str) -> None:
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w", encoding="utf-8") as file:
        file.write(text)


def write_security_files(directory: Path, deployment: Deployment) -> SecurityFiles:
    """Write a fresh set of credentials and configurations into ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    os.chmod(directory, 0o700)
    passwords = {user: secrets.token_hex(16) for user in (ROUTER_USER, *deployment.users)}
    credentials = directory / "credentials.txt"
    _write_private(credentials, "".join(f"{u}:{p}\n" for u, p in passwords.items() if u != ROUTER_USER))
    router = {
        "mode": "router",
        "transport": {
            "auth": {
                "usrpwd": {
                    "user": ROUTER_USER,
                    "password": passwords[ROUTER_USER],
                    "dictionary_file": str(credentials.resolve()),
                }
            }
        },
        "access_control": access_control(deployment),
    }
    router_path = directory / "router.json5"
    _write_private(router_path, json.dumps(router, indent=2) + "\n")
    clients: dict[str, Path] = {}
    for user in deployment.users:
        path = directory / f"{user}.json5"
        document = {"transport": {"auth": {"usrpwd": {"user": user, "password": passwords[user]}}}}
        _write_private(path, json.dumps(document, indent=2) + "\n")
        clients[user] = path
    return SecurityFiles(directory, router_path, clients)


def _security(args: argparse.Namespace) -> int:
    from protocol.keys import Keys
    from world_sim.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario)
        keys = Keys(args.root)
    except (ScenarioError, OSError, ValueError) as error:
        print(f"security: {error}", file=sys.stderr)
        return 2
    deployment = Deployment((scenario.gesturer.agent_id,), (scenario.observer.agent_id,), keys=keys)
    files = write_security_files(args.out, deployment)
    print(f"wrote {files.router_config} and {len(files.client_configs)} client configurations in {files.directory}")
    return 0


def register(registry) -> None:
    from protocol.keys import DEFAULT_ROOT

    parser = registry.add(
        "security", "write credentials, the router's ACL and each process's Zenoh config (docs/security.md)", _security
    )
    parser.add_argument("--scenario", default="scenarios/demo.yaml", help="whose agents (scenarios/demo.yaml)")
    parser.add_argument("--out", type=Path, required=True, help="directory for the files (created, mode 0700)")
    parser.add_argument("--root", default=DEFAULT_ROOT, help=f"key-expression root (default {DEFAULT_ROOT})")
