"""A trial whose required topics lost messages to a damaged chunk fails (or, with ``allow_failures``, is left
out and listed), even where the converter's own checks cannot see the loss: video frames lost at the end. An
undecodable message fails only a trial that needs its topic."""

from __future__ import annotations

from pathlib import Path

from mcap.writer import Writer

from afford_data import salvage
from afford_data.reader import McapBag, open_bag
from afford_data.tables import read_table
from afford_data.writer import RecordingWriter
from converters import ridge2009

COLOUR = "/camera/color/image_raw"


def with_final_events_apart(source: Path, target: Path) -> Path:
    """``source`` rewritten with the events after the video in a chunk of their own (as the recorder's
    post-capture images put them), so a damaged last video chunk loses trailing frames only."""
    with open_bag(source) as bag, RecordingWriter(target, fsync=False) as writer:
        video_done = False
        for topic, log_time, message in bag.messages():
            if topic == "/afford/trial" and message.phase == "action_end" and not video_done:
                writer.flush()
                video_done = True
            writer.write(topic, message, log_time)
    return target


def test_a_trial_that_lost_its_last_video_frames_fails(synthetic_trial, tmp_path: Path) -> None:
    synthetic_trial(tmp_path / "sound.mcap", "box", seed=1, trial_index=1)
    synthetic_trial(tmp_path / "raw.mcap", "cylinder", seed=2, trial_index=2)
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    (tmp_path / "sound.mcap").rename(inputs / "trial-00001.mcap")
    damaged = with_final_events_apart(tmp_path / "raw.mcap", inputs / "trial-00002.mcap")
    last_video = salvage.scan(damaged).chunks[-2]
    data = bytearray(damaged.read_bytes())
    data[last_video.data_offset + last_video.data_length // 2] ^= 0x10
    damaged.write_bytes(bytes(data))

    summary = ridge2009.convert([inputs], tmp_path / "table.parquet")
    reasons = {failure.source: failure.reason for failure in summary.failures}
    assert summary.converted == 1 and summary.exit_code == 1
    assert f"{COLOUR}" in reasons["inputs/trial-00002.mcap"], reasons
    assert f"chunk at byte {last_video.offset}: chunk CRC mismatch" in reasons["inputs/trial-00002.mcap"]
    assert len(read_table(tmp_path / "table.parquet")) == 1

    allowed = ridge2009.convert([inputs], tmp_path / "allowed.parquet", allow_failures=True)
    assert allowed.exit_code == 0 and [f.source for f in allowed.failures] == ["inputs/trial-00002.mcap"]
    assert len(read_table(tmp_path / "allowed.parquet")) == 1


def with_one_message_cut(source: Path, target: Path, topic: str) -> Path:
    """``source`` copied byte for byte, but its first message on ``topic`` cut to 8 bytes (it no longer decodes)."""
    with McapBag(source, None) as bag, open(target, "wb") as stream:
        writer = Writer(stream)
        writer.start("ros2", "test")
        scan = bag.scan
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in scan.schemas.items()}
        channels = {cid: writer.register_channel(c.topic, c.message_encoding, schemas[c.schema_id], c.metadata)
                    for cid, c in scan.channels.items()}
        cut = False
        for channel_id, sequence, log_time, publish_time, data in bag.raw_messages():
            if not cut and scan.channels[channel_id].topic == topic:
                data, cut = data[:8], True
            writer.add_message(channels[channel_id], log_time, bytes(data), publish_time, sequence)
        writer.finish()
    return target


def test_an_undecodable_message_fails_only_a_trial_that_needs_its_topic(synthetic_trial, tmp_path: Path) -> None:
    synthetic_trial(tmp_path / "raw.mcap", "box", seed=3)
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    with_one_message_cut(tmp_path / "raw.mcap", inputs / "truth-cut.mcap", "/groundtruth/camera/color/mask")
    with_one_message_cut(tmp_path / "raw.mcap", inputs / "info-cut.mcap", "/camera/color/camera_info")
    summary = ridge2009.convert([inputs], tmp_path / "table.parquet")
    assert summary.converted == 1 and [f.source for f in summary.failures] == ["inputs/info-cut.mcap"]
    assert "/camera/color/camera_info: 1 message does not decode" in summary.failures[0].reason
