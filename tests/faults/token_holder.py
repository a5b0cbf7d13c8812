"""A stand-in process for the fault tests: declares liveliness tokens (agent ids on the command
line) with a short lease, prints ``holding``, and keeps them until SIGTERM.

Run as ``python -m tests.faults.token_holder ENDPOINT LEASE_MS AGENT [AGENT ...]``.
"""

import sys
import tempfile
from pathlib import Path

from protocol.bus_config import BusConfig
from protocol.shutdown import stop_on_signals
from protocol.zenoh_bus import ZenohBus


def main(endpoint: str, lease_ms: int, agents: list[str]) -> None:
    stop = stop_on_signals()
    with tempfile.TemporaryDirectory() as directory:
        config = Path(directory) / "lease.json5"  # the router drops us this long after we go silent
        config.write_text(f"{{transport: {{link: {{tx: {{lease: {lease_ms}, keep_alive: 4}}}}}}}}")
        with ZenohBus(BusConfig(connect=[endpoint], zenoh_config_file=config)) as bus:
            for agent in agents:
                bus.declare_presence(agent)
            print("holding", flush=True)
            while not stop.wait(0.1):
                pass


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3:])
