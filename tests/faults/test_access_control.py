"""Issue 18, item 3: every forged message of the probe is refused by the router's generated ACL
in the shipped configuration, and nobody without credentials gets in. One router process with
the files `anchoring security` writes; each case sends the forgery as a process that may reach
the router, checks that nothing moved, and sends the same message as its rightful sender to
show that the check can see a delivery."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from anchoring.processes import start_router
from anchoring.security import write_security_files
from protocol.access import Deployment
from protocol.bus_config import BusConfig
from protocol.messages import (
    Clock,
    ConversationEnd,
    ExperimenterResult,
    FollowPath,
    Header,
    IdleUntil,
    Point2D,
    ShowRequest,
    ShuffleObjects,
    TaskRequest,
)
from protocol.zenoh_bus import BusUnavailable, ZenohBus

QUIET_S = 0.3  # after the rightful message arrived: a forged copy, put before it, had this long more


@pytest.fixture(scope="module")
def deployment(tmp_path_factory):
    directory = tmp_path_factory.mktemp("secured")
    files = write_security_files(directory / "security", Deployment(("gesturer",), ("observer",)))
    router, endpoint = start_router(directory, config=files.router_config)
    buses: dict[str, ZenohBus] = {}

    def bus(user: str) -> ZenohBus:
        if user not in buses:
            buses[user] = ZenohBus(BusConfig(connect=[endpoint], zenoh_config_file=files.client(user)))
        return buses[user]

    try:
        yield endpoint, files, bus
    finally:
        for opened in buses.values():
            opened.close()
        router.stop()


def _poll(subscription, want: int, within_s: float) -> int:
    """Samples taken until ``want`` arrived or ``within_s`` passed, whichever is first."""
    deadline, count = time.monotonic() + within_s, 0
    while count < want and time.monotonic() < deadline:
        count += len(subscription.drain())
        time.sleep(0.01)
    return count


def _forged_copies(receiver: ZenohBus, key: str, rightful: ZenohBus, forger: ZenohBus, message) -> int:
    """How many copies of ``message`` put by ``forger`` on ``key`` reached ``receiver``: the
    rightful sender's copy before it shows the path works, the one after it bounds the wait."""
    subscription = receiver.subscribe(key)
    first = 0
    deadline = time.monotonic() + 10.0
    while not first and time.monotonic() < deadline:  # the subscription takes a moment to reach the router
        rightful.publish(key, message)
        first = _poll(subscription, 1, 0.2)
    assert first >= 1, f"the rightful sender could not put on {key}"
    forger.publish(key, message)
    rightful.publish(key, message)
    after = _poll(subscription, 1, 5.0) + _poll(subscription, 99, QUIET_S)
    subscription.close()
    return max(0, after - 1)


def _header(sender: str) -> Header:
    return Header(sender=sender, conversation_id="c1", seq=0, stamp_ns=0)


FORGERIES = [
    # (key builder, rightful sender, forger, receiver, message)
    (
        lambda k: k.task("observer"),
        "operator",
        "gesturer",
        "observer",
        TaskRequest(header=_header("operator"), task_id="t-1", action="pick_up", symbol="car"),
    ),
    (
        lambda k: k.link("gesturer"),
        "observer",
        "operator",
        "gesturer",
        ShowRequest(header=_header("observer"), symbol="car"),
    ),
    (
        lambda k: k.link("observer"),
        "gesturer",
        "view",
        "observer",
        ConversationEnd(header=_header("gesturer"), symbol="car", outcome="aborted", reason="forged"),
    ),
    (
        lambda k: k.cmd_path("observer"),
        "observer",
        "gesturer",
        "world",
        FollowPath(
            header=_header("observer"),
            command_id=1,
            waypoints=[Point2D(x_m=0.85, y_m=0.0)],
            linear_speed_m_s=0.3,
            angular_speed_rad_s=0.5,
        ),
    ),
    (
        lambda k: k.clock(),
        "world",
        "gesturer",
        "observer",
        Clock(header=_header("world"), tick=2, sim_time_ns=100_000_000, tick_period_ns=50_000_000),
    ),
    (
        lambda k: k.lockstep("observer"),
        "observer",
        "gesturer",
        "world",
        IdleUntil(header=_header("observer"), tick=0, until_ns=None, wake_seen=0),
    ),
]


@pytest.mark.parametrize("key_of, rightful, forger, receiver, message", FORGERIES, ids=lambda v: getattr(v, "kind", ""))
def test_a_forged_put_is_refused_and_the_rightful_one_delivered(
    deployment, key_of, rightful, forger, receiver, message
):
    _, _, bus = deployment
    key = key_of(bus(receiver).keys)
    assert _forged_copies(bus(receiver), key, bus(rightful), bus(forger), message) == 0, f"{forger} put on {key}"


def test_agents_cannot_read_truth(deployment):
    _, _, bus = deployment
    truth = bus("world").keys.truth_events()
    probes = {agent: bus(agent).subscribe(truth) for agent in ("gesturer", "observer")}
    sample = ShowRequest(header=_header("world"), symbol="car")  # any payload: nothing may arrive
    assert _forged_copies(bus("operator"), truth, bus("world"), bus("view"), sample) == 0
    assert {agent: probe.drain() for agent, probe in probes.items()} == {"gesturer": [], "observer": []}


def _served(bus: ZenohBus, key: str, answer, stop: threading.Event) -> threading.Thread:
    server = bus.serve(key)

    def run() -> None:
        while not stop.is_set():
            for request in server.drain():
                with request:
                    request.reply(answer)
            time.sleep(0.01)
        server.close()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def test_only_the_operator_uses_the_experimenter_and_robots_see_only_their_camera(deployment):
    _, _, bus = deployment
    keys = bus("world").keys
    stop = threading.Event()
    answer = ExperimenterResult(header=_header("world"), ok=True, reason="")
    threads = [_served(bus("world"), keys.experimenter(), answer, stop)]
    threads.append(_served(bus("world"), keys.camera("observer"), answer, stop))
    try:
        deadline = time.monotonic() + 10.0  # the queryables take a moment to reach the router
        while not bus("operator").request(keys.experimenter(), None, 0.5) and time.monotonic() < deadline:
            pass
        shuffle = ShuffleObjects(header=_header("gesturer"), seed=1)
        for user in ("gesturer", "observer"):
            assert bus(user).request(keys.experimenter(), shuffle, 1.0) == [], f"{user} used the experimenter"
        assert bus("gesturer").request(keys.camera("observer"), None, 1.0) == [], "the gesturer saw the OA's camera"
        assert [r.ok for r in bus("operator").request(keys.experimenter(), shuffle, 5.0)] == [True]
        assert len(bus("observer").request(keys.camera("observer"), None, 5.0)) == 1
    finally:
        stop.set()
        for thread in threads:
            thread.join(5.0)


def test_a_forged_presence_token_is_not_seen(deployment):
    """The probe's forged token (to take part in the lockstep as someone else) never appears; the
    forger's own token, declared after it on the same session, does."""
    _, _, bus = deployment
    watcher = bus("world").watch_presence(bus("world").keys.presence_all())
    forger = bus("gesturer")
    forger.declare_presence("observer2")
    forger.declare_presence("gesturer")
    alive: list[str] = []
    deadline = time.monotonic() + 5.0
    while "gesturer" not in alive and time.monotonic() < deadline:
        alive += [e.agent_id for e in watcher.drain() if e.alive]
        time.sleep(0.01)
    quiet = time.monotonic() + QUIET_S
    while time.monotonic() < quiet:
        alive += [e.agent_id for e in watcher.drain() if e.alive]
        time.sleep(0.01)
    assert alive == ["gesturer"]


@pytest.mark.parametrize("credentials", ["none", "wrong password"])
def test_nobody_without_credentials_gets_in(deployment, credentials, tmp_path: Path):
    endpoint, _, _ = deployment
    config = None
    if credentials == "wrong password":
        config = tmp_path / "wrong.json5"
        config.write_text('{transport: {auth: {usrpwd: {user: "observer", password: "guess"}}}}')
    with pytest.raises(BusUnavailable):
        ZenohBus(BusConfig(connect=[endpoint], zenoh_config_file=config))


def test_docs_security_shows_the_generated_grants():
    from protocol.access import grants_table

    docs = (Path(__file__).resolve().parents[2] / "docs" / "security.md").read_text(encoding="utf-8")
    assert grants_table(Deployment(("gesturer",), ("observer",))) in docs, "regenerate the table in docs/security.md"
