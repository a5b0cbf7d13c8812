"""docker-compose.yml is valid (Debian's docker-compose parses it offline) and every service
runs a real `anchoring` subcommand, connected to the router through configuration only."""

import pytest

from anchoring.cli import build_parser

from .compose_config import compose_config


def _subcommands() -> set[str]:
    (action,) = [a for a in build_parser()._actions if a.dest == "command"]
    return set(action.choices)


@pytest.fixture(scope="module")
def config() -> dict:
    return compose_config()


def test_every_service_command_is_an_anchoring_subcommand(config):
    commands = _subcommands()
    for name, service in config["services"].items():
        assert service["command"][0] in commands, f"{name}: {service['command']}"
        build_parser().parse_args(service["command"])  # every flag exists (argparse exits otherwise)
    healthchecks = [
        service["healthcheck"]["test"] for service in config["services"].values() if "healthcheck" in service
    ]
    for test in healthchecks:
        assert test[:2] == ["CMD", "anchoring"], test
        build_parser().parse_args(test[2:])


def test_the_demo_session_is_deployed_with_recordings_on_a_volume(config):
    services = config["services"]
    assert {"router", "recorder", "world", "gesturer", "observer", "operator"} <= set(services)
    for name in ("router", "recorder", "world", "gesturer", "observer"):
        assert "healthcheck" in services[name], name
    world = services["world"]["command"]
    assert world[world.index("--scenario") + 1] == "scenarios/demo.yaml"
    assert "operator" in world[world.index("--lockstep") + 1].split(",")
    record = services["recorder"]["command"]
    out = record[record.index("--out") + 1]
    assert any(
        out.startswith(volume.split(":")[1] if isinstance(volume, str) else volume["target"])
        for volume in services["recorder"]["volumes"]
    )
    assert "recordings" in config["volumes"]


def test_services_reach_the_router_by_configuration(config):
    services = config["services"]
    assert services["router"]["command"][:1] == ["router"]
    for name, service in services.items():
        if name in ("router", "security"):  # the router listens; `security` only writes files
            continue
        env = service.get("environment", {})
        assert env.get("ANCHORING_ZENOH_CONNECT") == "tcp/router:7447", name
        assert "--connect" not in service["command"], name


def test_every_service_authenticates_with_its_own_credentials_under_the_generated_acl(config):
    """docs/security.md: the router takes the ACL written by `anchoring security`; each service
    connects as its own user, healthchecks as `health`."""
    services = config["services"]
    assert services["security"]["command"][:1] == ["security"]
    router = services["router"]["command"]
    assert router[router.index("--config") + 1] == "/data/security/router.json5"
    for name, service in services.items():
        if name in ("router", "security"):
            continue
        assert service["environment"]["ANCHORING_ZENOH_CONFIG"] == f"/data/security/{name}.json5", name
        test = service.get("healthcheck", {}).get("test")
        if test:
            assert test[test.index("--zenoh-config") + 1] == "/data/security/health.json5", name


def test_the_live_view_is_a_service_with_its_port_published(config):
    view = config["services"]["view"]
    command = view["command"]
    assert command[0] == "view" and command[command.index("--host") + 1] == "0.0.0.0"
    port = command[command.index("--port") + 1]
    published = [
        f"{p['published']}:{p['target']}" if isinstance(p, dict) else p.removesuffix("/tcp") for p in view["ports"]
    ]
    assert any(item.endswith(f"{port}:{port}") for item in published), published
    world = config["services"]["world"]["command"]
    assert "view" not in world[world.index("--lockstep") + 1].split(",")  # never waited for
