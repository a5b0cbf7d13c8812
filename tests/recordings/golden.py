"""The golden session: a small, fully deterministic recording (fixed times, fixed content).

``python -m tests.recordings.golden`` rewrites tests/data/golden.mcap and golden.info.txt;
the tests check that the code still writes those exact bytes and reads that exact summary.
"""

import io
from pathlib import Path

from protocol.bus import Received
from protocol.codec import encode
from protocol.keys import Keys
from protocol.messages import Clock, Header, ShowReply, ShowRequest
from recordings.session_writer import SessionWriter

DATA = Path(__file__).resolve().parents[1] / "data"
T0_NS = 1_760_000_000_000_000_000


def golden_samples() -> list[Received]:
    keys = Keys()
    samples = []
    for tick in range(20):
        clock = Clock(
            header=Header(sender="world", seq=tick, stamp_ns=tick * 50_000_000),
            tick=tick,
            sim_time_ns=tick * 50_000_000,
            tick_period_ns=50_000_000,
        )
        samples.append(Received(keys.clock(), *encode(clock), T0_NS + tick * 50_000_000))
    request = ShowRequest(
        header=Header(sender="observer", conversation_id="observer-1", seq=0, stamp_ns=100_000_000), symbol="car"
    )
    samples.append(Received(keys.link("gesturer"), *encode(request), T0_NS + 120_000_000))
    reply = ShowReply(
        header=Header(sender="gesturer", conversation_id="observer-1", seq=0, stamp_ns=150_000_000),
        symbol="car",
        accepted=True,
    )
    samples.append(Received(keys.link("observer"), *encode(reply), T0_NS + 160_000_000))
    samples.append(
        Received(keys.link("gesturer"), b"{not json", "application/json;anchoring.ShowRequest", T0_NS + 170_000_000)
    )
    return sorted(samples, key=lambda s: s.received_wall_ns)


def golden_bytes() -> bytes:
    buffer = io.BytesIO()

    class _Keep(io.BytesIO):
        def close(self) -> None:  # keep the bytes readable after the writer closes its stream
            buffer.write(self.getvalue())

    writer = SessionWriter(_Keep(), flush_period_s=1e9, clock=lambda: 0.0)
    writer.add_metadata("anchoring.session", {"package_version": "golden", "git_revision": "golden"})
    for sample in golden_samples():
        writer.write(sample)
    writer.close()
    return buffer.getvalue()


if __name__ == "__main__":
    from recordings.info import info_text
    from recordings.reader import read_recording

    (DATA / "golden.mcap").write_bytes(golden_bytes())
    (DATA / "golden.info.txt").write_text(
        info_text(read_recording(DATA / "golden.mcap")).replace(str(DATA / "golden.mcap"), "golden.mcap")
    )
    print("rewrote", DATA / "golden.mcap")
