"""A trial carried by a ROS 1 bag or a rosbag2 bag under another rig's topic names converts, through a
topic map, to the same row as the MCAP recording it was copied from."""

from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.convert.converter import migrate_message
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from afford_data import messages
from afford_data.reader import open_bag
from afford_data.tables import read_table
from converters import ridge2009

# A rig of our own invention: its names for the topics the ridge2009 converter reads.
FOREIGN = {
    "/afford/trial": "/rig/trial_events",
    "/tf_static": "/tf_static",
    "/stereo/left/image_raw": "/bumblebee/left/image_rect",
    "/stereo/depth/image_raw": "/bumblebee/depth/image",
    "/stereo/left/camera_info": "/bumblebee/left/camera_info",
    "/camera/color/image_raw": "/flea/image_raw",
    "/camera/color/camera_info": "/flea/camera_info",
}


def ros1_typestore():
    store = get_typestore(Stores.ROS1_NOETIC)
    types = get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage")
    for name, text in messages.project_msg_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def write_ros1(source: Path, target: Path) -> Path:
    """The trial's contract topics as ROS 1 Noetic messages (Header.seq, CameraInfo.K, ...) in a .bag."""
    ours, theirs, cache = messages.typestore(), ros1_typestore(), {}
    with open_bag(source) as bag, Ros1Writer(target) as writer:
        connections = {}
        for topic, log_time, message in bag.messages(list(FOREIGN)):
            typename = message.__msgtype__
            if topic not in connections:
                connections[topic] = writer.add_connection(FOREIGN[topic], typename, typestore=theirs,
                                                           latching=int(topic == "/tf_static"))
            converted = migrate_message(ours, theirs, typename, typename, cache, message)
            writer.write(connections[topic], log_time, theirs.serialize_ros1(converted, typename))
    return target


def write_ros2(source: Path, target: Path) -> Path:
    """The trial's contract topics as CDR messages in a rosbag2 SQLite bag."""
    store = messages.typestore()
    with open_bag(source) as bag, Ros2Writer(target, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connections = {}
        for topic, log_time, message in bag.messages(list(FOREIGN)):
            typename = message.__msgtype__
            if topic not in connections:
                connections[topic] = writer.add_connection(FOREIGN[topic], typename, typestore=store)
            writer.write(connections[topic], log_time, store.serialize_cdr(message, typename))
    return target


@pytest.fixture(scope="module")
def topic_map(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("maps") / "rig.yaml"
    lines = [f"  {theirs}: {ours}" for ours, theirs in FOREIGN.items() if ours != theirs]
    path.write_text("version: 1\ntopics:\n" + "\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("kind", ["ros1", "rosbag2"])
def test_foreign_bag_converts_to_the_same_row(quick_results, topic_map: Path, tmp_path: Path, kind: str) -> None:
    source, analysis, _ = quick_results[0]
    bag = write_ros1(source, tmp_path / "trial.bag") if kind == "ros1" else write_ros2(source, tmp_path / "trial")
    with open_bag(bag) as opened:
        assert opened.kind == ("rosbag1" if kind == "ros1" else "rosbag2")
        assert "/flea/image_raw" in opened.topics
    out = tmp_path / "table.parquet"
    summary = ridge2009.convert([bag], out, topic_map=topic_map)
    assert summary.ok, str(summary)
    assert read_table(out).table.to_pylist() == [analysis.row]


def test_foreign_bag_without_its_topic_map_names_the_missing_topics(quick_results, tmp_path: Path) -> None:
    source, _, _ = quick_results[0]
    bag = write_ros2(source, tmp_path / "trial")
    with pytest.raises(ridge2009.pipeline.ConversionFailed, match="missing required topics /afford/trial"):
        ridge2009.convert([bag], tmp_path / "table.parquet")
