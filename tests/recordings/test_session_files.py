"""Recording files: written and read back unchanged, truncated files recovered, the golden file."""

import io

from protocol.codec import decode
from recordings.info import info_dict, info_text
from recordings.reader import read_recording
from recordings.session_writer import SessionWriter
from recordings.validate import validate_recording
from tests.recordings.golden import DATA, golden_bytes, golden_samples


def test_golden_file_reads_to_its_expected_info():
    recording = read_recording(DATA / "golden.mcap")
    text = info_text(recording).replace(str(DATA / "golden.mcap"), "golden.mcap")
    assert text == (DATA / "golden.info.txt").read_text()


def test_writing_the_golden_samples_again_gives_the_same_content(tmp_path):
    path = tmp_path / "again.mcap"
    path.write_bytes(golden_bytes())
    again, golden = read_recording(path), read_recording(DATA / "golden.mcap")
    assert [(m.key, m.log_time_ns, m.publish_time_ns, m.data) for m in again.messages] == [
        (m.key, m.log_time_ns, m.publish_time_ns, m.data) for m in golden.messages
    ]


def test_round_trip_keeps_every_message_in_order_with_stamps(tmp_path):
    path = tmp_path / "s.mcap"
    path.write_bytes(golden_bytes())
    recording = read_recording(path)
    samples = golden_samples()
    assert recording.complete and recording.error is None
    assert [m.data for m in recording.messages] == [s.payload for s in samples]
    for message, sample in zip(recording.messages, samples):
        assert message.log_time_ns == sample.received_wall_ns
        if message.undecodable:
            assert message.publish_time_ns == sample.received_wall_ns
        else:
            assert message.publish_time_ns == decode(sample.payload, sample.encoding).header.stamp_ns
            assert message.encoding == sample.encoding


def test_undecodable_payload_recorded_raw_and_flagged():
    recording = read_recording(DATA / "golden.mcap")
    (raw,) = [m for m in recording.messages if m.undecodable]
    assert raw.data == b"{not json" and raw.key == "anchoring/link/gesturer"
    report = validate_recording(recording)
    assert report.ok and report.checked == 22 and report.undecodable["anchoring/link/gesturer"] == 1


def test_validate_catches_a_message_that_breaks_its_schema(tmp_path):
    """A file written by another tool, with a message its embedded schema rejects."""
    from mcap.writer import Writer

    from protocol.schemas import schema_for

    path = tmp_path / "bad.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema_id = writer.register_schema("anchoring.Clock", "jsonschema", schema_for("anchoring.Clock").encode())
        channel_id = writer.register_channel("anchoring/world/clock", "json", schema_id)
        writer.add_message(channel_id, log_time=1, data=b'{"tick": -1}', publish_time=1)
        writer.finish()
    report = validate_recording(read_recording(path))
    assert not report.ok and report.failures["anchoring/world/clock"] == 1


def test_truncated_file_yields_what_was_flushed(tmp_path):
    stream = io.BytesIO()
    stream.close = lambda: None
    now = [0.0]
    writer = SessionWriter(stream, flush_period_s=0.5, clock=lambda: now[0])
    samples = golden_samples()
    for index, sample in enumerate(samples):
        now[0] = index * 0.1  # a chunk is finished every 0.5 s of "wall" time
        writer.write(sample)
    flushed = stream.getvalue()  # as a killed recorder leaves it: no summary, no footer
    path = tmp_path / "cut.mcap"
    path.write_bytes(flushed)
    recording = read_recording(path)
    assert not recording.complete and recording.error
    assert len(samples) - 6 <= len(recording.messages) < len(samples)
    assert [m.data for m in recording.messages] == [s.payload for s in samples[: len(recording.messages)]]
    assert info_dict(recording)["complete"] is False
