"""The docker-compose deployment, run natively: each service's command from
docker-compose.yml as its own OS process, connected only through the environment the file
gives it (Docker cannot run here). Paths under /data go to a temporary folder, the router
listens on a free loopback port, and the world runs at full speed instead of real time."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from anchoring.processes import ManagedProcess, free_tcp_port
from recordings.reader import read_recording

from .compose_config import REPO, compose_config

pytestmark = pytest.mark.process

START_ORDER = ("recorder", "world", "gesturer", "observer")


def _services() -> dict:
    return compose_config()["services"]


def _native(argv: list[str], data_dir: Path) -> list[str]:
    native = [a.replace("/data", str(data_dir)) for a in argv]
    if native[0] == "world":
        native[native.index("--rate") + 1] = "max"
    return [sys.executable, "-m", "anchoring.cli", *native]


def test_the_compose_services_run_the_demo_tasks_natively(tmp_path):
    services = _services()
    port = free_tcp_port()
    for name in ("recordings", "anchors"):
        (tmp_path / "data" / name).mkdir(parents=True)
    router_argv = [a.replace("0.0.0.0:7447", f"127.0.0.1:{port}") for a in services["router"]["command"]]
    started: list[ManagedProcess] = []
    health_errors: dict[str, str] = {}

    def start(name: str, argv: list[str], env: dict[str, str]) -> ManagedProcess:
        process = ManagedProcess(name, argv, tmp_path / f"{name}.log", env=env, cwd=REPO)
        started.append(process)
        return process

    def env_of(name: str) -> dict[str, str]:
        env = {
            k: str(v).replace("/data", str(tmp_path / "data")) for k, v in services[name].get("environment", {}).items()
        }
        env["ANCHORING_ZENOH_CONNECT"] = env["ANCHORING_ZENOH_CONNECT"].replace("router:7447", f"127.0.0.1:{port}")
        return env

    def healthy(name: str) -> bool:
        test = services[name]["healthcheck"]["test"][2:]
        env = env_of(name) if name != "router" else {}
        argv = _native([a.replace("127.0.0.1:7447", f"127.0.0.1:{port}") for a in test], tmp_path / "data")
        result = subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=REPO, env={**os.environ, **env})
        health_errors[name] = result.stderr
        return result.returncode == 0

    security = _native(services["security"]["command"], tmp_path / "data")  # credentials and the ACL first
    subprocess.run(security, check=True, capture_output=True, timeout=120, cwd=REPO)
    try:
        router = start("router", _native(router_argv, tmp_path / "data"), {})
        router.wait_for_output("router ready", 60.0)
        assert healthy("router")
        for name in START_ORDER:
            start(name, _native(services[name]["command"], tmp_path / "data"), env_of(name))
        started[1].wait_for_output("recorder ready", 60.0)
        for name in ("recorder", "gesturer", "observer"):
            next(p for p in started if p.name == name).wait_for(lambda n=name: healthy(n), 120.0, f"{name} healthy")
        operator = start("operator", _native(services["operator"]["command"], tmp_path / "data"), env_of("operator"))
        operator.wait_for(lambda: not operator.alive(), 300.0, "the operator's tasks")
        assert operator.popen.returncode == 0, operator.output()[-4000:]
        world = next(p for p in started if p.name == "world")  # it ticked and still answers (retried, as compose does)
        world.wait_for(lambda: healthy("world"), 60.0, f"world healthy ({health_errors.get('world', '')})")
        assert all(p.alive() for p in started if p.name != "operator"), [p.name for p in started if not p.alive()]
    finally:
        codes = {p.name: p.stop() for p in reversed(started)}
    assert {name: code for name, code in codes.items() if name != "operator"} == dict.fromkeys(
        ("observer", "gesturer", "world", "recorder", "router"), 0
    )
    recording = read_recording(tmp_path / "data" / "recordings" / "demo.mcap")
    assert recording.complete
    assert any(m.key.endswith("/tasks/observer/result") for m in recording.messages)
