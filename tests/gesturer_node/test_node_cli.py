"""`anchoring gesturer`: its flags are the settings module's flags; bad input fails clearly."""

from __future__ import annotations

import argparse
import os
import subprocess

from agents.gesturer.node_cli import add_gesturer_arguments
from agents.gesturer.settings import add_settings_arguments
from anchoring.processes import anchoring_command

ARGV = [
    "--config",
    "ga.yaml",
    "--agent-id",
    "ga2",
    "--model-dir",
    "m",
    "--kappa",
    "40",
    "--hold-s",
    "2",
    "--linear-speed",
    "0.3",
    "--angular-speed",
    "0.7",
    "--mode",
    "client",
    "--connect",
    "tcp/127.0.0.1:7447",
]


def test_cli_flags_parse_like_the_settings_flags():
    ours, theirs = argparse.ArgumentParser(), argparse.ArgumentParser()
    add_gesturer_arguments(ours)
    add_settings_arguments(theirs)
    assert vars(ours.parse_args(ARGV)) == vars(theirs.parse_args(ARGV))
    assert vars(ours.parse_args([])) == vars(theirs.parse_args([]))


def test_bad_settings_exit_2_with_the_field_named(tmp_path):
    bad = tmp_path / "ga.yaml"
    bad.write_text("kappa: -1\n")
    result = subprocess.run(
        anchoring_command("gesturer", "--config", str(bad)), capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2 and "kappa" in result.stderr


def test_a_bad_agent_id_in_the_scenario_exits_2(tmp_path):
    """--scenario gives the agent id only; a bad one is named, before any bus is opened."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text("gesturer: {agent_id: World}\n")
    result = subprocess.run(
        anchoring_command("gesturer", "--scenario", str(scenario)), capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2 and "gesturer.agent_id" in result.stderr


def test_no_world_to_describe_the_body_exits_1_saying_so(tmp_path):
    """The body and the map come from the world (P-6.7, P-6.8): without one the process says
    what it waited for and exits 1 instead of planning on a room it does not know."""
    from anchoring.processes import start_router

    router, endpoint = start_router(tmp_path)
    with router:
        result = subprocess.run(
            anchoring_command("gesturer", "--connect", endpoint),
            capture_output=True,
            text=True,
            timeout=60,
            env={**os.environ, "ANCHORING_GESTURER_WORLD_WAIT_S": "1"},
        )
    assert result.returncode == 1, result.stderr
    assert "no robot description from the world" in result.stderr


def test_scenario_known_symbols_without_a_model_exit_2_naming_them(tmp_path):
    """The scenario's gesturer.known_symbols are checked against the model files (issue 14)."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text("gesturer: {agent_id: gesturer, known_symbols: [car, unicorn]}\n")
    result = subprocess.run(
        anchoring_command("gesturer", "--scenario", str(scenario)), capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2 and "unicorn" in result.stderr and "car" not in result.stderr.split(":")[-1]
    assert "known_symbols" in result.stderr and len(result.stderr.strip().splitlines()) == 1
