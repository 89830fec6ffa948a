"""The uniform reader: one API over our MCAPs, rosbag2 (.db3, directories) and ROS 1 bags; bad input."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from iohelpers import (
    COLOR,
    DEPTH,
    T0,
    as_written,
    read_all,
    trial_messages,
    unknown_type_mcap,
    write_recording,
    write_ros1,
    write_ros2,
)
from mcap.writer import Writer
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.typesys import Stores, get_typestore

from afford_data import messages as m
from afford_data.errors import InputError
from afford_data.reader import open_bag
from afford_data.topicmap import TopicMap, load_topic_map


@pytest.fixture(scope="module")
def items() -> list:
    return trial_messages(frames=8)


def test_ros1_db3_directory_and_mcap_give_the_same_messages(tmp_path: Path, items: list) -> None:
    expected = as_written(items)
    mcap = write_recording(tmp_path / "trial.mcap", items)
    ros1 = write_ros1(tmp_path / "trial.bag", items)
    ros2 = write_ros2(tmp_path / "rosbag2", items)
    for path in (mcap, ros1, ros2, ros2 / "rosbag2.db3"):
        assert read_all(path) == expected, path
        with open_bag(path) as bag:
            assert bag.topics == {topic: message.__msgtype__ for topic, _, message in items}
            assert sum(bag.message_counts.values()) == len(items)
            assert bag.time_span == (T0, items[-1][1])
            assert bag.report.complete
    with open_bag(ros1) as bag:
        assert bag.kind == "rosbag1"


def test_genuine_ros1_types_are_migrated_to_the_contract(tmp_path: Path) -> None:
    noetic = get_typestore(Stores.ROS1_NOETIC)
    info = m.camera_info(T0, "cam", 64, 48, 50.0, 51.0, 32.0, 24.0)
    ros1_info = noetic.types["sensor_msgs/msg/CameraInfo"](
        header=noetic.types["std_msgs/msg/Header"](seq=7, stamp=info.header.stamp, frame_id="cam"),
        height=48, width=64, distortion_model="plumb_bob", D=info.d, K=info.k, R=info.r, P=info.p,
        binning_x=0, binning_y=0, roi=noetic.types["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
    with Ros1Writer(tmp_path / "noetic.bag") as writer:
        connection = writer.add_connection("/info", "sensor_msgs/msg/CameraInfo", typestore=noetic)
        writer.write(connection, T0, noetic.serialize_ros1(ros1_info, "sensor_msgs/msg/CameraInfo"))
    with open_bag(tmp_path / "noetic.bag") as bag:
        [(_, _, back)] = list(bag.messages())
    np.testing.assert_array_equal(m.intrinsics(back), m.intrinsics(info))
    assert m.serialize(back) == m.serialize(info)


def test_topic_and_time_filters(tmp_path: Path, items: list) -> None:
    path = write_recording(tmp_path / "trial.mcap", items, chunk_size=1024)
    start, end = T0 + 3 * 33_333_333, T0 + 6 * 33_333_333
    with open_bag(path) as bag:
        got = [(topic, t) for topic, t, _ in bag.messages([COLOR, "/afford/trial"], start, end)]
        assert got == [(topic, t) for topic, t, _ in as_written(items)
                       if topic in (COLOR, "/afford/trial") and start <= t < end]
        assert [t for t, _ in bag.images(DEPTH, start_ns=start)] == [t for topic, t, _ in items
                                                                     if topic == DEPTH and t >= start]
        with pytest.raises(InputError, match="has no topic /nope"):
            list(bag.messages(["/nope"]))
        with pytest.raises(InputError, match="not an image"):
            list(bag.images("/joint_states"))


def test_log_time_order_across_interleaved_chunks(tmp_path: Path) -> None:
    path = tmp_path / "shuffled.mcap"
    rng = np.random.default_rng(3)
    times = rng.permutation(200) + 1
    expected = []
    with open(path, "wb") as stream:
        writer = Writer(stream, chunk_size=300)
        writer.start("ros2", "test")
        schema = writer.register_schema("std_msgs/msg/Header", "ros2msg", m.msgdef("std_msgs/msg/Header").encode())
        channels = [writer.register_channel(f"/t{i}", "cdr", schema) for i in range(3)]
        for i, step in enumerate(times):
            t = T0 + int(step) * 1000
            header = m.header(t, str(i))
            writer.add_message(channels[i % 3], t, m.serialize(header), t)
            expected.append((f"/t{i % 3}", t, m.serialize(header)))
        writer.finish()
    got = read_all(path)
    assert [t for _, t, _ in got] == sorted(t for _, t, _ in expected)
    assert sorted(got) == sorted(expected)


def test_images_decode_to_numpy(tmp_path: Path) -> None:
    rgb = np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)
    depth = np.arange(20, dtype=np.uint16).reshape(4, 5) * 100
    png = m.msg_class("sensor_msgs/msg/CompressedImage")(
        header=m.header(T0, "cam"), format="rgb8; png compressed bgr8",
        data=np.frombuffer(cv2.imencode(".png", rgb[:, :, ::-1])[1].tobytes(), dtype=np.uint8))
    path = write_recording(tmp_path / "images.mcap", [
        (COLOR, T0, m.image_from_array(rgb, "rgb8", T0, "cam")),
        (DEPTH, T0, m.image_from_array(depth, "16UC1", T0, "cam")),
        ("/camera/color/image_raw/compressed", T0, png),
    ])
    with open_bag(path) as bag:
        [(_, got_rgb)] = list(bag.images(COLOR))
        [(_, got_depth)] = list(bag.images(DEPTH))
        [(_, got_png)] = list(bag.images("/camera/color/image_raw/compressed"))
    np.testing.assert_array_equal(got_rgb, rgb)
    np.testing.assert_array_equal(got_depth, depth)
    np.testing.assert_array_equal(got_png, rgb)


def test_topic_map_renames(tmp_path: Path, items: list) -> None:
    foreign = [("/kinect/rgb/image_color" if topic == COLOR else topic, t, message) for topic, t, message in items]
    path = write_ros1(tmp_path / "kinect.bag", foreign)
    map_file = tmp_path / "kinect.yaml"
    map_file.write_text("version: 1\ntopics:\n  /kinect/rgb/image_color: /camera/color/image_raw\n"
                        "  /kinect/absent: /camera/depth/extra\n")
    assert read_all(path, topic_map=map_file) == as_written(items)
    with open_bag(path, topic_map=load_topic_map(map_file)) as bag:
        assert COLOR in bag.topics and "/kinect/rgb/image_color" not in bag.topics
        assert len(list(bag.images(COLOR))) == 8


@pytest.mark.parametrize(("text", "match"), [
    ("topics: [a, b]", "must be a mapping"),
    ("topics:\n  /a:\n", "no target for /a"),
    ("topics:\n  /a: ~b\n", "private name"),
    ("topics:\n  /a: /c\n  /b: /c\n", "several topics map onto /c"),
    ("topics: {}\nextra: 1\n", "unknown keys extra"),
    ("version: 2\ntopics: {}\n", "version 2"),
    ("topics: {/a: [", "not valid YAML"),
])
def test_malformed_topic_maps(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "map.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        load_topic_map(path)


def test_topic_map_collision_and_missing_file(tmp_path: Path, items: list) -> None:
    path = write_recording(tmp_path / "trial.mcap", items)
    with pytest.raises(InputError, match="already has"):
        open_bag(path, topic_map=TopicMap({COLOR: DEPTH}))
    with pytest.raises(InputError, match="cannot read topic map"):
        open_bag(path, topic_map=tmp_path / "absent.yaml")


def test_unknown_message_type(tmp_path: Path) -> None:
    path = unknown_type_mcap(tmp_path / "unknown.mcap")
    with open_bag(path) as bag:
        assert [topic for topic, _, _ in bag.messages(["/ok"])] == ["/ok"]
        with pytest.raises(InputError, match="cannot decode /bar: unknown message type foo_msgs/msg/Bar"):
            list(bag.messages())


def test_foreign_definition_is_decoded_from_the_embedded_schema(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start("ros2", "test")
        schema = writer.register_schema("foo_msgs/msg/Bar", "ros2msg", b"int32 a\nstring b\n")
        channel = writer.register_channel("/bar", "cdr", schema)
        writer.add_message(channel, T0, b"\x00\x01\x00\x00" + b"\x05\x00\x00\x00" + b"\x03\x00\x00\x00hi\x00", T0)
        writer.finish()
    with open_bag(path) as bag:
        [(_, _, message)] = list(bag.messages())
    assert (message.a, message.b) == (5, "hi")


@pytest.mark.parametrize(("name", "content", "match"), [
    ("empty.mcap", b"", "is empty"),
    ("random.mcap", bytes(np.random.default_rng(1).integers(0, 256, 4096, dtype=np.uint8)), "wrong magic"),
    ("random.bin", b"\x13" * 100, "unrecognised content"),
    ("wrong.mcap", b"\x89MCAP1\r\n" + bytes(100), "wrong magic"),
    ("cut.mcap", b"\x89MCA", "cut inside the MCAP magic"),
    ("fake.bag", b"not a bag at all", "no #ROSBAG V2.0 header"),
    ("fake.db3", b"not sqlite", "not a rosbag2 SQLite file"),
])
def test_bad_files(tmp_path: Path, name: str, content: bytes, match: str) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(InputError, match=match):
        open_bag(path)


@pytest.mark.parametrize("suffix", [".db3", ".mcap"])
def test_ros1_bag_given_as_ros2(tmp_path: Path, items: list, suffix: str) -> None:
    bag = write_ros1(tmp_path / "trial.bag", items[:3])
    renamed = bag.rename(tmp_path / f"trial{suffix}")
    with pytest.raises(InputError, match="is a ROS 1 bag, not a ROS 2"):
        open_bag(renamed)


def test_directories_and_missing_paths(tmp_path: Path, items: list) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("hi")
    with pytest.raises(InputError, match="directory without a bag"):
        open_bag(tmp_path / "empty")
    with pytest.raises(InputError, match="does not exist"):
        open_bag(tmp_path / "absent.mcap")
    crashed = tmp_path / "crashed"  # a rosbag2 recording killed before it wrote metadata.yaml
    crashed.mkdir()
    write_recording(crashed / "crashed_0.mcap", items)
    assert read_all(crashed) == as_written(items)
    write_recording(crashed / "crashed_1.mcap", items)
    with pytest.raises(InputError, match="several bag files"):
        open_bag(crashed)


def test_broken_rosbag2_directory(tmp_path: Path, items: list) -> None:
    path = write_ros2(tmp_path / "rosbag2", items[:3])
    (path / "rosbag2.db3").write_bytes(b"SQLite format 3\x00" + bytes(200))
    with pytest.raises(InputError, match=r"cannot read .* as a rosbag2 bag"):
        open_bag(path)
