"""GesturerSettings: defaults < file < environment < flags, with clear errors."""

from __future__ import annotations

import argparse

import pytest

from agents.gesturer.policy import GesturerPolicy
from agents.gesturer.settings import (
    GesturerSettings,
    SettingsError,
    add_settings_arguments,
    load_settings,
    settings_from_args,
)
from tests.described import gesturer_body


def test_precedence_file_env_flags(tmp_path):
    config = tmp_path / "ga.yaml"
    config.write_text(
        "hold_s: 2.0\nkappa: 40\ntimeouts: {please_point_s: 100}\nbus: {mode: peer, connect: ['tcp/10.0.0.1:7447']}\n"
    )
    env = {
        "ANCHORING_GESTURER_KAPPA": "50",
        "ANCHORING_GESTURER_TIMEOUTS__OBSERVATION_RESULT_S": "45",
        "ANCHORING_ZENOH_CONNECT": "tcp/10.0.0.2:7447",
    }
    settings = load_settings(config, env, {"kappa": 55.0, "hold_s": None}, {"mode": "client"})
    assert settings.hold_s == 2.0  # file (flag given as None is skipped)
    assert settings.kappa == 55.0  # flag over env over file
    assert settings.timeouts.please_point_s == 100.0 and settings.timeouts.observation_result_s == 45.0
    assert settings.timeouts.ready_to_point_s == 900.0  # default kept beside a nested override
    assert settings.bus.mode == "client" and settings.bus.connect == ["tcp/10.0.0.2:7447"]


def test_flags_through_argparse(tmp_path):
    parser = argparse.ArgumentParser()
    add_settings_arguments(parser)
    args = parser.parse_args(["--agent-id", "ga2", "--hold-s", "1.5", "--connect", "tcp/127.0.0.1:7448"])
    settings = settings_from_args(args, {})
    assert (settings.agent_id, settings.hold_s, settings.bus.connect) == ("ga2", 1.5, ["tcp/127.0.0.1:7448"])


@pytest.mark.parametrize(
    ("text", "env", "match"),
    [
        ("hold_s: -1\n", {}, "hold_s"),
        ("holds_s: 1\n", {}, "holds_s"),
        ("hold_s: 70\n", {}, "hold_s"),
        ("timeouts: {show_reply_budget_s: 12}\n", {}, "show_reply_budget_s"),
        ("- a list\n", {}, "mapping"),
        ("", {"ANCHORING_GESTURER_KAPPA": "much"}, "kappa"),
        ("", {"ANCHORING_GESTURER_BUS__MODE": "peer"}, "ANCHORING_ZENOH"),
        ("bus: {mode: sideways}\n", {}, "mode"),
    ],
)
def test_bad_settings_name_the_field(tmp_path, text, env, match):
    config = tmp_path / "ga.yaml"
    config.write_text(text)
    with pytest.raises(SettingsError, match=match):
        load_settings(config, env)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(SettingsError, match="cannot read"):
        load_settings(tmp_path / "nope.yaml")


def test_policy_config_carries_the_settings():
    settings = GesturerSettings(hold_s=1.0, max_attempts=2)
    config = settings.policy_config(frozenset({"car"}), gesturer_body())
    assert (config.hold_s, config.max_attempts, config.known_symbols) == (1.0, 2, frozenset({"car"}))
    assert config.timeouts.please_point_s == settings.timeouts.please_point_s
    GesturerPolicy(config)  # accepted by the policy
