"""Topic maps: ROS 1 relative names, collisions, the type check against a protocol's contract, the preview
``afford info BAG --topic-map M`` shows and the list ``afford convert --protocol P --list-topics`` prints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Ros1Writer

from afford_data import messages
from afford_data.cli import main
from afford_data.errors import InputError
from afford_data.reader import open_bag
from afford_data.topicmap import TopicMap, contract_text, load_topic_map, preview, type_errors
from converters import mar2015, ridge2009

EPOCH_NS = 1_700_000_000_000_000_000
POSE_COV = "geometry_msgs/msg/PoseWithCovarianceStamped"


def amcl_pose(stamp_ns: int):
    store = messages.typestore()
    pose = messages.pose_stamped(stamp_ns, "map", (1.0, 2.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    with_cov = store.types["geometry_msgs/msg/PoseWithCovariance"](pose=pose.pose, covariance=np.zeros(36))
    return store.types[POSE_COV](header=pose.header, pose=with_cov)


def write_relative_bag(path: Path) -> Path:
    """A ROS 1 bag recorded in the root namespace: relative names, as ``rosbag record`` may store them."""
    store = messages.typestore()
    image = messages.image_from_array(np.zeros((4, 6, 3), np.uint8), "rgb8", EPOCH_NS, "camera")
    items = [("kinect/rgb/image_color", image), ("tf_static", messages.tf_message([])),
             ("amcl_pose", amcl_pose(EPOCH_NS))]
    with Ros1Writer(path) as writer:
        for index, (topic, message) in enumerate(items):
            connection = writer.add_connection(topic, message.__msgtype__, typestore=store)
            writer.write(connection, EPOCH_NS + index, store.serialize_ros1(message, message.__msgtype__))
    return path


def write_map(path: Path, topics: dict[str, str]) -> Path:
    path.write_text("version: 1\ntopics:\n" + "".join(f"  {k}: {v}\n" for k, v in topics.items()))
    return path


def test_relative_names_are_taken_from_the_root_namespace() -> None:
    topic_map = TopicMap({"groundtruth": "ground_truth/pose", "/kinect/rgb": "/camera/color/image_raw"})
    assert topic_map.renames == {"/groundtruth": "/ground_truth/pose", "/kinect/rgb": "/camera/color/image_raw"}
    assert topic_map.apply(["groundtruth", "tf_static", "/odom", "kinect/rgb"]) == {
        "groundtruth": "/ground_truth/pose", "tf_static": "/tf_static", "/odom": "/odom",
        "kinect/rgb": "/camera/color/image_raw"}


def test_a_rosbag1_with_relative_names_reads_under_absolute_ones(tmp_path: Path) -> None:
    bag_path = write_relative_bag(tmp_path / "robot.bag")
    with open_bag(bag_path) as bag:
        assert "kinect/rgb/image_color" in bag.topics  # without a map: the names as recorded
    map_path = write_map(tmp_path / "map.yaml", {"kinect/rgb/image_color": "/camera/color/image_raw"})
    with open_bag(bag_path, topic_map=map_path) as bag:
        assert bag.topics == {"/camera/color/image_raw": "sensor_msgs/msg/Image",
                              "/tf_static": "tf2_msgs/msg/TFMessage", "/amcl_pose": POSE_COV}
        [(_, pixels)] = list(bag.images("/camera/color/image_raw"))
        assert pixels.shape == (4, 6, 3)
        assert [topic for topic, _, _ in bag.messages(["/tf_static", "/amcl_pose"])] == ["/tf_static", "/amcl_pose"]


@pytest.mark.parametrize(("renames", "topics", "match"), [
    ({"~image": "/camera/color/image_raw"}, [], "private name"),
    ({"image": "/a", "/image": "/b"}, [], "names /image twice"),
    ({"": "/a"}, [], "non-empty strings"),
    ({"/a": 3}, [], "non-empty strings"),
    ({"kinect/rgb": "/camera/color/image_raw"}, ["kinect/rgb", "camera/color/image_raw"],
     "kinect/rgb maps onto /camera/color/image_raw, which the bag already has \\(as camera/color/image_raw\\)"),
    ({}, ["odom", "/odom"], "the bag has both odom and /odom"),
])
def test_refused_maps_and_collisions(renames: dict, topics: list[str], match: str) -> None:
    with pytest.raises(InputError, match=match):
        TopicMap(renames).apply(topics)


def test_two_topics_may_swap_names() -> None:
    assert TopicMap({"/a": "/b", "b": "a"}).apply(["/a", "/b"]) == {"/a": "/b", "/b": "/a"}


def test_type_errors_name_both_types() -> None:
    contract = ridge2009.TOPICS
    assert type_errors({ridge2009.VIDEO: "sensor_msgs/msg/CompressedImage"}, contract) == []
    assert type_errors({ridge2009.VIDEO: POSE_COV}, contract, {ridge2009.VIDEO: "/amcl_pose"}) == [
        f"/amcl_pose ({POSE_COV}) cannot serve /camera/color/image_raw "
        "(sensor_msgs/msg/Image or sensor_msgs/msg/CompressedImage)"]
    assert type_errors({ridge2009.STEREO_INFO: "sensor_msgs/msg/Image"}, contract) == [
        "/stereo/left/camera_info carries sensor_msgs/msg/Image, not sensor_msgs/msg/CameraInfo"]


def test_preview_shows_the_renamed_topics_and_what_each_protocol_still_lacks(tmp_path: Path) -> None:
    bag_path = write_relative_bag(tmp_path / "robot.bag")
    map_path = write_map(tmp_path / "map.yaml", {"kinect/rgb/image_color": "/camera/color/image_raw",
                                                 "kinect/rgb/camera_info": "/camera/color/camera_info"})
    shown = preview(bag_path, map_path)
    assert shown["renamed"] == [
        {"topic": "amcl_pose", "as": "/amcl_pose", "type": POSE_COV},
        {"topic": "kinect/rgb/image_color", "as": "/camera/color/image_raw", "type": "sensor_msgs/msg/Image"},
        {"topic": "tf_static", "as": "/tf_static", "type": "tf2_msgs/msg/TFMessage"}]
    assert shown["not_in_bag"] == ["/kinect/rgb/camera_info"]
    assert shown["protocols"]["ridge2009"] == {
        "ready": False, "missing": [t for t in ridge2009.TOPICS if t not in ("/tf_static", ridge2009.VIDEO)]}
    assert shown["protocols"]["mar2015"]["missing"] == [t for t in mar2015.TOPICS if t != "/tf_static"]


def test_info_refuses_a_map_onto_a_topic_of_another_type(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bag_path = write_relative_bag(tmp_path / "robot.bag")
    map_path = write_map(tmp_path / "map.yaml", {"amcl_pose": "/camera/color/image_raw"})
    with pytest.raises(InputError):
        preview(bag_path, map_path)
    assert main(["info", str(bag_path), "--topic-map", str(map_path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"afford: error: topic map {map_path}: amcl_pose ({POSE_COV}) cannot serve /camera/color/image_raw "
                   "(sensor_msgs/msg/Image or sensor_msgs/msg/CompressedImage) (read by ridge2009)\n")


def test_info_with_a_topic_map_prints_the_preview(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bag_path = write_relative_bag(tmp_path / "robot.bag")
    map_path = write_map(tmp_path / "map.yaml", {"kinect/rgb/image_color": "/camera/color/image_raw"})
    assert main(["info", str(bag_path), "--topic-map", str(map_path)]) == 0
    out = capsys.readouterr().out
    assert "topic_map:" in out and "topic=kinect/rgb/image_color, as=/camera/color/image_raw" in out


def test_list_topics_prints_the_contract_and_the_ground_truth(capsys: pytest.CaptureFixture) -> None:
    assert main(["convert", "--protocol", "ridge2009", "--list-topics"]) == 0
    out = capsys.readouterr().out
    assert out == contract_text("ridge2009") + "\n"
    reads, truth = out.split("simulator-only ground truth")
    for topic, types in ridge2009.TOPICS.items():
        assert f"{topic} " in reads and " or ".join(types) in reads
    assert all(topic in truth and topic not in reads for topic in ridge2009.GROUNDTRUTH_TOPICS)
    assert "/camera/color/image_raw" in reads and "sensor_msgs/msg/CompressedImage" in reads


def test_convert_without_inputs_names_what_is_missing(capsys: pytest.CaptureFixture) -> None:
    assert main(["convert", "--protocol", "ridge2009"]) == 2
    assert capsys.readouterr().err == "afford: error: convert: the following arguments are required: INPUT, --out\n"


def test_the_example_topic_map_loads() -> None:
    example = Path(__file__).parents[2] / "docs" / "examples" / "topic-map-ridge2009.yaml"
    renames = load_topic_map(example).renames
    assert set(renames.values()) <= set(ridge2009.TOPICS)
