"""`anchoring gesturer`: its flags are the settings module's flags; bad input fails clearly."""

from __future__ import annotations

import argparse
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
        anchoring_command("gesturer", "--config", str(bad), "--workspace", "-2,2,-2,2"),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2 and "kappa" in result.stderr


def test_missing_map_bounds_exit_2():
    result = subprocess.run(
        anchoring_command("gesturer", "--workspace", "1,2,3"), capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2 and "--workspace" in result.stderr
