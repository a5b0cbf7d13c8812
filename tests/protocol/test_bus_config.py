"""Bus configuration: defaults that stay on loopback, and file < environment < flags."""

import pytest

from protocol.bus_config import DEFAULT_ENDPOINT, BusConfigError, load_bus_config, to_zenoh_json5


def test_defaults_are_loopback_client_without_multicast():
    config = load_bus_config()
    assert (config.mode, config.connect, config.multicast_scouting) == ("client", [DEFAULT_ENDPOINT], False)
    assert to_zenoh_json5(config)["scouting/multicast/enabled"] == "false"


def test_precedence_file_then_env_then_flags(tmp_path):
    path = tmp_path / "bus.yaml"
    path.write_text("mode: peer\nconnect: [tcp/127.0.0.1:1]\nroot: fromfile\n")
    env = {"ANCHORING_ZENOH_CONNECT": "tcp/127.0.0.1:2,tcp/127.0.0.1:3", "ANCHORING_ROOT": "fromenv"}
    config = load_bus_config(path, env, {"root": "fromflag", "mode": None})
    assert config.mode == "peer"
    assert config.connect == ["tcp/127.0.0.1:2", "tcp/127.0.0.1:3"]
    assert config.root == "fromflag"


def test_bad_values_name_the_field(tmp_path):
    with pytest.raises(BusConfigError, match="mode"):
        load_bus_config(None, {"ANCHORING_ZENOH_MODE": "satellite"})
    path = tmp_path / "bus.yaml"
    path.write_text("conect: []\n")
    with pytest.raises(BusConfigError, match="conect"):
        load_bus_config(path)
