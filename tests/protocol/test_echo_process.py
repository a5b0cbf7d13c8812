"""`anchoring echo` as its own process prints what is published, decoded, survives bad input,
and exits cleanly on SIGTERM."""

import pytest

from anchoring.processes import ManagedProcess, anchoring_command, start_router
from protocol.bus_config import BusConfig
from protocol.messages import Header, ShowRequest
from protocol.zenoh_bus import ZenohBus

pytestmark = pytest.mark.process


def _until_printed(echo: ManagedProcess, text: str, publish, timeout_s: float = 30.0) -> None:
    """Publish again until the echo prints ``text`` (its subscription may not be routed yet)."""
    for _ in range(int(timeout_s / 0.2)):
        publish()
        try:
            echo.wait_for(lambda: text in echo.output(), 0.2, repr(text))
            return
        except TimeoutError:
            continue
    raise TimeoutError(f"echo never printed {text!r}:\n{echo.output()}")


def test_echo_prints_decoded_messages_and_errors(tmp_path):
    router, endpoint = start_router(tmp_path)
    echo = ManagedProcess("echo", anchoring_command("echo", "link/*", "--connect", endpoint), tmp_path / "echo.log")
    try:
        with ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
            message = ShowRequest(
                header=Header(sender="observer", conversation_id="c9", seq=1, stamp_ns=3), symbol="car"
            )
            _until_printed(echo, "[anchoring.ShowRequest]", lambda: bus.publish(bus.keys.link("gesturer"), message))
            _until_printed(
                echo, "!! not_json", lambda: bus.publish_raw(bus.keys.link("gesturer"), b"\xff garbage", None)
            )
        assert echo.alive()
        out = echo.output()
        assert "anchoring/link/gesturer  [anchoring.ShowRequest]" in out and '"symbol": "car"' in out
        assert echo.stop() == 0  # SIGTERM: a clean exit
    finally:
        echo.stop()
        router.stop()
