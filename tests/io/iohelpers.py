"""Shared builders for the I/O tests: a small trial's worth of contract messages, written for real."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import lz4.frame
import mcap.writer
import numpy as np
import pytest
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import breakup_chunk
from mcap.writer import Writer
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer

from afford_data import messages as m
from afford_data.reader import open_bag
from afford_data.writer import RecordingWriter

T0 = 1_700_000_000_000_000_000
FRAME_NS = 33_333_333
COLOR = "/camera/color/image_raw"
DEPTH = "/camera/depth/image_raw"


def trial_messages(frames: int = 30, height: int = 12, width: int = 16, seed: int = 0) -> list[tuple[str, int, Any]]:
    """``(topic, log_time, message)`` of a small trial: tf_static, trial events, RGB-D frames, camera info,
    joint states and an end-effector pose, in write order."""
    rng = np.random.default_rng(seed)
    items: list[tuple[str, int, Any]] = [
        ("/tf_static", T0, m.tf_message([m.transform_stamped(T0, "world", "camera_color_optical",
                                                              (0.5, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0))])),
        ("/afford/trial", T0, m.trial_event(T0, protocol="ridge2009", session="s", trial_index=0,
                                            phase="trial_start", object_id="ball", action="push", seed=7)),
    ]
    for i in range(frames):
        t = T0 + (i + 1) * FRAME_NS
        rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
        depth = rng.integers(300, 2000, (height, width), dtype=np.uint16)
        items += [
            (COLOR, t, m.image_from_array(rgb, "rgb8", t, "camera_color_optical")),
            (DEPTH, t, m.image_from_array(depth, "16UC1", t, "camera_color_optical")),
            ("/camera/color/camera_info", t, m.camera_info(t, "camera_color_optical", width, height,
                                                           20.0, 20.0, width / 2, height / 2)),
            ("/joint_states", t, m.joint_state(t, ["j1", "j2"], rng.normal(size=2), rng.normal(size=2))),
            ("/arm/ee_pose", t, m.pose_stamped(t, "world", rng.normal(size=3), (1.0, 0.0, 0.0, 0.0))),
        ]
    end = T0 + (frames + 1) * FRAME_NS
    items.append(("/afford/trial", end, m.trial_event(end, protocol="ridge2009", session="s", trial_index=0,
                                                       phase="trial_end")))
    return items


def write_recording(path: Path, items: list[tuple[str, int, Any]], **options: Any) -> Path:
    """Write ``items`` with :class:`RecordingWriter` and return the finished path."""
    with RecordingWriter(path, **options) as writer:
        for topic, t, message in items:
            writer.write(topic, message, t)
    return path


def read_all(path: Path, **options: Any) -> list[tuple[str, int, bytes]]:
    """Every message of a bag as ``(topic, log_time, CDR bytes)`` (CDR re-serialised for comparison)."""
    with open_bag(path, **options) as bag:
        return [(topic, t, m.serialize(message)) for topic, t, message in bag.messages()]


def as_written(items: list[tuple[str, int, Any]]) -> list[tuple[str, int, bytes]]:
    """``items`` as :func:`read_all` returns them: in log-time order (stable), CDR bytes."""
    return sorted(((topic, t, m.serialize(message)) for topic, t, message in items), key=lambda item: item[1])


def chunk_messages(path: Path) -> list[tuple[int, int, list[tuple[str, int, bytes]]]]:
    """``(chunk start, chunk end offset, [(topic, log_time, data)])`` per chunk, read with the ``mcap``
    package alone (the oracle the salvage tests compare against)."""
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
        assert summary is not None
        topics = {cid: channel.topic for cid, channel in summary.channels.items()}
        result = []
        for index in sorted(summary.chunk_indexes, key=lambda i: i.chunk_start_offset):
            stream.seek(index.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(stream))
            records = breakup_chunk(chunk, validate_crc=True)
            result.append((index.chunk_start_offset, index.chunk_start_offset + index.chunk_length,
                           [(topics[r.channel_id], r.log_time, r.data) for r in records
                            if type(r).__name__ == "Message"]))
        return result


def flip_bit(path: Path, offset: int, bit: int = 0) -> None:
    """Flip one bit of the file at ``path`` in place."""
    data = bytearray(path.read_bytes())
    data[offset] ^= 1 << bit
    path.write_bytes(bytes(data))


_BLOCK = bytes(1 << 20)


def zstd_bomb(size: int) -> bytes:
    """One zstd frame of ``size`` zero bytes (its header carries the size), compressed without holding them."""
    compressor = zstandard.ZstdCompressor(level=1).compressobj(size=size)
    return b"".join([*(compressor.compress(_BLOCK) for _ in range(size // len(_BLOCK))), compressor.flush()])


def lz4_bomb(size: int) -> bytes:
    """One lz4 frame of ``size`` zero bytes (its header carries the size), compressed without holding them."""
    compressor = lz4.frame.LZ4FrameCompressor()
    parts = [compressor.begin(source_size=size), *(compressor.compress(_BLOCK) for _ in range(size // len(_BLOCK)))]
    return b"".join([*parts, compressor.flush()])


def write_with_bomb(path: Path, items: list[tuple[str, int, Any]], victim: int, body: bytes | None, claim: int,
                    **options: Any) -> Path:
    """Write ``items`` like :func:`write_recording`, but chunk number ``victim`` gets ``body`` (default: its
    own compressed records) as its data and claims ``claim`` uncompressed bytes, its index and summary
    otherwise sound: the hostile file a decompression bomb is."""
    real = mcap.writer.Chunk
    numbers = itertools.count()

    def chunk(**fields: Any) -> Any:
        if next(numbers) == victim:
            fields.update(uncompressed_size=claim, **({"data": body} if body is not None else {}))
        return real(**fields)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(mcap.writer, "Chunk", chunk)
        return write_recording(path, items, **options)



def write_ros1(path: Path, items: list) -> Path:
    store = m.typestore()
    with Ros1Writer(path) as writer:
        connections = {}
        for topic, t, message in items:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, message.__msgtype__, typestore=store)
            writer.write(connections[topic], t, store.serialize_ros1(message, message.__msgtype__))
    return path


def write_ros2(path: Path, items: list) -> Path:
    store = m.typestore()
    with Ros2Writer(path, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connections = {}
        for topic, t, message in items:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, message.__msgtype__, typestore=store)
            writer.write(connections[topic], t, store.serialize_cdr(message, message.__msgtype__))
    return path


def unknown_type_mcap(path: Path) -> Path:
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start("ros2", "test")
        known = writer.register_schema("std_msgs/msg/Header", "ros2msg", m.msgdef("std_msgs/msg/Header").encode())
        unknown = writer.register_schema("foo_msgs/msg/Bar", "", b"")
        ok_channel = writer.register_channel("/ok", "cdr", known)
        bad_channel = writer.register_channel("/bar", "cdr", unknown)
        writer.add_message(ok_channel, T0, m.serialize(m.header(T0, "x")), T0)
        writer.add_message(bad_channel, T0, b"\x00\x01\x00\x00", T0)
        writer.finish()
    return path
