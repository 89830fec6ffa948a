"""docs/real-robot.md end to end: a bag in the shape of a real robot's (ROS 1, recorded in the root namespace
so its names are relative, colour video through compressed_image_transport, an AMCL pose beside it) converts
through the shipped example topic map to the row of the recording it was made from; what a missing topic and
a map of the wrong type look like; and the contract each converter declares is what the recorder writes."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from rosbags.convert.converter import migrate_message
from rosbags.rosbag1 import Writer as Ros1Writer
from test_ridge2009_bags import ros1_typestore

from afford_data import messages
from afford_data.cli import main
from afford_data.reader import open_bag
from afford_data.tables import read_table
from afford_data.topicmap import load_topic_map, preview
from converters import mar2015, pipeline, ridge2009

EXAMPLE_MAP = Path(__file__).parents[2] / "docs" / "examples" / "topic-map-ridge2009.yaml"
COMPRESSED = "sensor_msgs/msg/CompressedImage"


def robot_names() -> dict[str, str]:
    """Contract topic → the rig's (relative) name: the example map inverted; unmapped topics keep their
    name, recorded relative."""
    renames = {target: foreign.lstrip("/") for foreign, target in load_topic_map(EXAMPLE_MAP).renames.items()}
    return {topic: renames.get(topic, topic.lstrip("/")) for topic in ridge2009.TOPICS}


def compress(image, image_format: str):
    """The ``CompressedImage`` that compressed_image_transport publishes for an ``rgb8`` image."""
    ok, data = cv2.imencode(f".{image_format}", cv2.cvtColor(messages.array_from_image(image), cv2.COLOR_RGB2BGR))
    assert ok
    return messages.msg_class(COMPRESSED)(header=image.header, format=f"rgb8; {image_format} compressed bgr8",
                                          data=data.ravel())


def write_robot_bag(source: Path, target: Path, *, image_format: str = "png", drop: tuple[str, ...] = ()) -> Path:
    """The contract topics of a recorded trial as the rig of the example map would record them."""
    ours, theirs, cache = messages.typestore(), ros1_typestore(), {}
    names = robot_names()
    with open_bag(source) as bag, Ros1Writer(target) as writer:
        connections = {}
        for topic, log_time, message in bag.messages([t for t in ridge2009.TOPICS if t not in drop]):
            if topic == ridge2009.VIDEO:
                message = compress(message, image_format)
            typename = message.__msgtype__
            if topic not in connections:
                connections[topic] = writer.add_connection(names[topic], typename, typestore=theirs,
                                                           latching=int(topic == ridge2009.TF_STATIC))
            converted = migrate_message(ours, theirs, typename, typename, cache, message)
            writer.write(connections[topic], log_time, theirs.serialize_ros1(converted, typename))
        amcl = writer.add_connection("amcl_pose", "geometry_msgs/msg/PoseWithCovarianceStamped", typestore=theirs)
        pose = theirs.types["geometry_msgs/msg/PoseWithCovarianceStamped"](
            header=theirs.types["std_msgs/msg/Header"](seq=0, stamp=messages.stamp(bag.time_span[0]), frame_id="map"),
            pose=theirs.types["geometry_msgs/msg/PoseWithCovariance"](
                pose=messages.pose_stamped(0, "map", (0, 0, 0), (1, 0, 0, 0)).pose, covariance=np.zeros(36)))
        writer.write(amcl, bag.time_span[0], theirs.serialize_ros1(pose, "geometry_msgs/msg/PoseWithCovarianceStamped"))
    return target


@pytest.fixture(scope="module")
def trial(tmp_path_factory: pytest.TempPathFactory, synthetic_trial) -> tuple[Path, dict]:
    """A synthetic ridge2009 trial recording and its row converted directly."""
    directory = tmp_path_factory.mktemp("robot")
    source = directory / "trial.mcap"
    synthetic_trial(source, "cylinder", seed=3, frames=24, still=6)
    out = directory / "direct.parquet"
    assert ridge2009.convert([source], out).ok
    (row,) = read_table(out).table.to_pylist()
    return source, row


def test_the_robot_bag_has_relative_names_and_compressed_video(trial, tmp_path: Path) -> None:
    bag_path = write_robot_bag(trial[0], tmp_path / "robot.bag")
    with open_bag(bag_path) as bag:
        assert bag.kind == "rosbag1"
        assert bag.topics["realsense/color/image_raw/compressed"] == COMPRESSED
        assert not any(topic.startswith("/") for topic in bag.topics)
    shown = preview(bag_path, EXAMPLE_MAP)
    assert shown["protocols"]["ridge2009"] == {"ready": True, "missing": []}
    assert {"topic": "realsense/color/image_raw/compressed", "as": ridge2009.VIDEO, "type": COMPRESSED} \
        in shown["renamed"]


def test_png_compressed_robot_bag_converts_to_the_recordings_row(trial, tmp_path: Path) -> None:
    bag_path = write_robot_bag(trial[0], tmp_path / "robot.bag")
    out = tmp_path / "robot.parquet"
    assert main(["convert", str(bag_path), "--protocol", "ridge2009", "--topic-map", str(EXAMPLE_MAP),
                 "--out", str(out)]) == 0
    assert read_table(out).table.to_pylist() == [trial[1]]


def test_jpeg_compressed_robot_bag_converts_with_the_same_object_features(trial, tmp_path: Path) -> None:
    bag_path = write_robot_bag(trial[0], tmp_path / "robot.bag", image_format="jpg")
    out = tmp_path / "robot.parquet"
    assert ridge2009.convert([bag_path], out, topic_map=EXAMPLE_MAP).ok
    (row,) = read_table(out).table.to_pylist()
    objects = [name for name in row if name.startswith("object_")]
    assert {name: row[name] for name in objects} == {name: trial[1][name] for name in objects}  # stereo: lossless
    assert row["effect_final_x"] == pytest.approx(trial[1]["effect_final_x"], abs=0.01)  # video: JPEG


def test_a_missing_required_topic_is_one_error_line_naming_it(trial, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture) -> None:
    bag_path = write_robot_bag(trial[0], tmp_path / "robot.bag", drop=(ridge2009.STEREO_DEPTH,))
    assert preview(bag_path, EXAMPLE_MAP)["protocols"]["ridge2009"]["missing"] == [ridge2009.STEREO_DEPTH]
    out = tmp_path / "robot.parquet"
    assert main(["convert", str(bag_path), "--protocol", "ridge2009", "--topic-map", str(EXAMPLE_MAP),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("afford: error: no trial converted (1 failed); robot.bag: "
                                               "missing required topic /stereo/depth/image_raw (has ")
    assert not out.exists()


def test_a_map_onto_a_topic_of_another_type_names_both(trial, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bag_path = write_robot_bag(trial[0], tmp_path / "robot.bag")
    text = EXAMPLE_MAP.read_text().replace("realsense/color/image_raw/compressed:", "amcl_pose:")
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text(text)
    assert main(["info", str(bag_path), "--topic-map", str(wrong)]) == 2
    assert capsys.readouterr().err == (
        f"afford: error: topic map {wrong}: amcl_pose (geometry_msgs/msg/PoseWithCovarianceStamped) cannot serve "
        "/camera/color/image_raw (sensor_msgs/msg/Image or sensor_msgs/msg/CompressedImage) (read by ridge2009)\n")
    with pytest.raises(pipeline.ConversionFailed, match="/camera/color/image_raw carries geometry_msgs/msg/"
                                                        "PoseWithCovarianceStamped, not sensor_msgs/msg/Image"):
        ridge2009.convert([bag_path], tmp_path / "robot.parquet", topic_map=wrong)


def assert_contract_written(module, trial_path: Path) -> None:
    with open_bag(trial_path) as bag:
        written = bag.topics
    assert {topic: written.get(topic) for topic in module.TOPICS} == \
        {topic: types[0] for topic, types in module.TOPICS.items()}
    assert {topic: written.get(topic) for topic in module.GROUNDTRUTH_TOPICS} == module.GROUNDTRUTH_TOPICS


def test_ridge2009s_contract_is_what_its_recorder_writes(quick_session: Path) -> None:
    assert_contract_written(ridge2009, sorted(quick_session.glob("trial-*.mcap"))[0])


def test_mar2015s_contract_is_what_its_recorder_writes(tmp_path: Path) -> None:
    recorder = pytest.importorskip("recorder.mar2015")
    session = recorder.record_session(tmp_path / "s", quick=True, seed=0, tools="hook", poses="front")
    assert_contract_written(mar2015, sorted(session.glob("trial-*.mcap"))[0])
