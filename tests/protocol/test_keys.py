"""Key builders give valid Zenoh key expressions, and subscribers' wildcards match what they should."""

import pytest
import zenoh

from protocol.keys import RESERVED_AGENT_IDS, Keys
from protocol.zenoh_bus import congestion_control


def _all_keys(keys: Keys, agent: str) -> dict[str, str]:
    return {
        "clock": keys.clock(),
        "lockstep": keys.lockstep(agent),
        "ips": keys.ips(agent),
        "camera": keys.camera(agent),
        "cmd_path": keys.cmd_path(agent),
        "cmd_joints": keys.cmd_joints(agent),
        "state_motion": keys.state_motion(agent),
        "state_joints": keys.state_joints(agent),
        "pick": keys.pick(agent),
        "truth_state": keys.truth_state(),
        "truth_events": keys.truth_events(),
        "experimenter": keys.experimenter(),
        "world_scene": keys.world_scene(),
        "world_tf": keys.world_tf(),
        "link": keys.link(agent),
        "task": keys.task(agent),
        "task_result": keys.task_result(agent),
        "presence": keys.presence(agent),
        "info": keys.info(agent),
        "viz": keys.viz(agent, "plan/success"),
        "log": keys.log(agent),
    }


@pytest.mark.parametrize("root", ["anchoring", "lab-2/anchoring"])
def test_every_key_is_a_canonical_zenoh_key(root):
    for name, key in _all_keys(Keys(root), "gesturer").items():
        assert str(zenoh.KeyExpr(key)) == key, name
        assert "*" not in key and "$" not in key, name


def _matches(expr: str, key: str) -> bool:
    return zenoh.KeyExpr(expr).intersects(zenoh.KeyExpr(key))


def test_wildcards_match_their_family_and_nothing_else():
    keys = Keys()
    everything = [k for agent in ("gesturer", "observer") for k in _all_keys(keys, agent).values()]
    expectations = {
        keys.lockstep_all(): {keys.lockstep("gesturer"), keys.lockstep("observer")},
        keys.ips_all(): {keys.ips("gesturer"), keys.ips("observer")},
        keys.cmd_all(): {keys.cmd_path(a) for a in ("gesturer", "observer")}
        | {keys.cmd_joints(a) for a in ("gesturer", "observer")},
        keys.state_all("observer"): {keys.state_motion("observer"), keys.state_joints("observer")},
        keys.truth_all(): {keys.truth_state(), keys.truth_events()},
        keys.link_all(): {keys.link("gesturer"), keys.link("observer")},
        keys.presence_all(): {keys.presence("gesturer"), keys.presence("observer")},
        keys.viz_all("gesturer"): {keys.viz("gesturer", "plan/success")},
        keys.tasks_all(): {keys.task(a) for a in ("gesturer", "observer")}
        | {keys.task_result(a) for a in ("gesturer", "observer")},
    }
    for expr, expected in expectations.items():
        assert {k for k in everything if _matches(expr, k)} == expected, expr
    assert all(_matches(keys.everything(), k) for k in everything)
    assert not _matches(Keys("other").everything(), keys.clock())


def test_family_and_agent_of_every_key():
    keys = Keys()
    for name, key in _all_keys(keys, "observer").items():
        family = keys.family_of(key)
        if name == "presence":
            assert family is None  # liveliness tokens carry no messages
            continue
        assert family is not None, name
        if name in ("world_scene", "world_tf"):
            assert family == "viz" and keys.agent_of(key) is None, name
        if name not in ("clock", "truth_state", "truth_events", "experimenter", "world_scene", "world_tf"):
            assert keys.agent_of(key) == "observer", name


@pytest.mark.parametrize("bad", ["", "Gesturer", "a/b", "a*", "1robot", "x" * 65, *sorted(RESERVED_AGENT_IDS)])
def test_bad_agent_ids_rejected(bad):
    with pytest.raises(ValueError):
        Keys().link(bad)


@pytest.mark.parametrize("bad", ["", "a//b", "a/*", "/a", "a/"])
def test_bad_roots_rejected(bad):
    with pytest.raises(ValueError):
        Keys(bad)


def test_lockstep_messages_and_truth_events_wait_for_room_and_streams_may_drop():
    """P-1.9: a dropped truth event is a pick the recording never shows (occluders seed 8)."""
    keys = Keys("anchoring")
    block, drop = zenoh.CongestionControl.BLOCK, zenoh.CongestionControl.DROP
    assert congestion_control(keys, keys.truth_events()) == block
    assert congestion_control(keys, keys.link("observer")) == block
    assert congestion_control(keys, keys.clock()) == block
    assert congestion_control(keys, keys.truth_state()) == drop
    assert congestion_control(keys, keys.ips("observer")) == drop
