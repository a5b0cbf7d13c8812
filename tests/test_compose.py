"""docker-compose.yml is valid (Debian's docker-compose parses it offline) and every service
runs a real `anchoring` subcommand, connected to the router through configuration only."""

import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from anchoring.cli import build_parser

REPO = Path(__file__).resolve().parents[1]


def _subcommands() -> set[str]:
    (action,) = [a for a in build_parser()._actions if a.dest == "command"]
    return set(action.choices)


@pytest.fixture(scope="module")
def config() -> dict:
    if shutil.which("docker-compose") is None:
        pytest.fail("docker-compose is missing: `make test` installs it (tools/ensure-system-libs.sh docker-compose)")
    result = subprocess.run(["docker-compose", "-f", str(REPO / "docker-compose.yml"), "config"],
                            capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 0, result.stderr
    return yaml.safe_load(result.stdout)


def test_every_service_command_is_an_anchoring_subcommand(config):
    commands = _subcommands()
    for name, service in config["services"].items():
        assert service["command"][0] in commands, f"{name}: {service['command']}"


def test_services_reach_the_router_by_configuration(config):
    services = config["services"]
    assert services["router"]["command"][:1] == ["router"]
    for name, service in services.items():
        if name == "router":
            continue
        env = service.get("environment", {})
        assert env.get("ANCHORING_ZENOH_CONNECT") == "tcp/router:7447", name
        assert "--connect" not in service["command"], name
