"""A second OS process for the two-process bus test: echoes link messages, serves info.

Run as ``python -m tests.protocol.peer_process ENDPOINT``. Malformed input is answered
with a ProtocolError and never stops it.
"""

import sys

from protocol.bus_config import BusConfig
from protocol.codec import DecodeError
from protocol.messages import AgentInfo, Header, ProtocolError
from protocol.shutdown import stop_on_signals
from protocol.zenoh_bus import ZenohBus


def main(endpoint: str) -> None:
    stop = stop_on_signals()
    with ZenohBus(BusConfig(mode="client", connect=[endpoint])) as bus:
        keys = bus.keys
        inbox = bus.subscribe(keys.link("peer"))
        info = bus.serve(keys.info("peer"))
        bus.serve(keys.info("silent"))  # never answered: the requester's timeout must fire
        bus.declare_presence("peer")
        seq = 0
        print("peer ready", flush=True)
        seen = bus.doorbell.rings
        while not stop.is_set():
            seen = bus.wait_for_input(0.2, seen)
            for sample in inbox.drain():
                seq += 1
                header = Header(sender="peer", seq=seq, stamp_ns=0)
                try:
                    message = sample.decode("link")
                    bus.publish(keys.link("tester"), message)
                except DecodeError as error:
                    bus.publish(
                        keys.link("tester"),
                        ProtocolError(header=header, code=error.code, detail=error.detail, field_path=error.field_path),
                    )
            for request in info.drain():
                with request:
                    request.reply(
                        AgentInfo(
                            header=Header(sender="peer", seq=seq, stamp_ns=0),
                            agent_id="peer",
                            role="tool",
                            protocol_version=1,
                            supported_versions=[1],
                        )
                    )


if __name__ == "__main__":
    main(sys.argv[1])
