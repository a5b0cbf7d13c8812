"""The observer's one settings model: defaults < file < environment < flags."""

from __future__ import annotations

import argparse

import pytest

from agents.observer.policy_state import DialogueLimits
from agents.observer.settings import SettingsError, add_settings_arguments, load_settings, settings_from_args


def test_defaults_follow_the_protocol():
    settings = load_settings()
    assert settings.dialogue_limits() == DialogueLimits()
    assert (settings.dialogue.attempts_per_round, settings.dialogue.max_rounds) == (3, 3)
    assert settings.bus.connect == ["tcp/127.0.0.1:7447"] and not settings.bus.multicast_scouting
    assert settings.resolved_store_path().name == "observer-anchors.json"


def test_file_then_environment_then_flags(tmp_path):
    config = tmp_path / "observer.yaml"
    config.write_text(
        "agent_id: oa1\nlinear_speed_m_s: 0.3\ndialogue:\n  max_rounds: 2\n  ready_timeout_s: 100\n"
        "bus:\n  connect: [tcp/10.0.0.1:7447]\n"
    )
    env = {
        "ANCHORING_OBSERVER_LINEAR_SPEED_M_S": "0.4",
        "ANCHORING_OBSERVER_DIALOGUE__MAX_ROUNDS": "4",
        "ANCHORING_ZENOH_CONNECT": "tcp/10.0.0.2:7447",
        "UNRELATED": "x",
    }
    parser = argparse.ArgumentParser()
    add_settings_arguments(parser)
    args = parser.parse_args(
        [
            "--config",
            str(config),
            "--rounds",
            "5",
            "--store",
            str(tmp_path / "a.json"),
            "--gesturer",
            "ga1",
            "--gesturer",
            "ga2",
        ]
    )
    settings = settings_from_args(args, env)
    assert settings.agent_id == "oa1"  # file
    assert settings.linear_speed_m_s == 0.4  # env over file
    assert settings.dialogue.max_rounds == 5  # flag over env over file
    assert settings.dialogue.ready_timeout_s == 100.0  # file, nested merge kept it
    assert settings.bus.connect == ["tcp/10.0.0.2:7447"]  # bus env over file
    assert settings.gesturer_ids == ["ga1", "ga2"] and settings.resolved_store_path() == tmp_path / "a.json"
    assert settings.dialogue_limits().max_rounds == 5


@pytest.mark.parametrize(
    "env, match",
    [
        ({"ANCHORING_OBSERVER_DIALOGUE__MAX_ROUNDS": "0"}, "dialogue.max_rounds"),
        ({"ANCHORING_OBSERVER_AGENT_ID": "World!"}, "agent_id"),
        ({"ANCHORING_OBSERVER_NO_SUCH_FIELD": "1"}, "no_such_field"),
        ({"ANCHORING_OBSERVER_BUS__MODE": "peer"}, "ANCHORING_ZENOH"),
    ],
)
def test_bad_values_name_the_field(env, match):
    with pytest.raises(SettingsError, match=match):
        load_settings(env=env)


def test_unreadable_or_non_mapping_file(tmp_path):
    with pytest.raises(SettingsError, match="cannot read"):
        load_settings(tmp_path / "missing.yaml")
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n- 2\n")
    with pytest.raises(SettingsError, match="mapping"):
        load_settings(listed)
