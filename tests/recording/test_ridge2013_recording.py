"""A quick ridge2013 session recorded once per module: the trials and the calibration follow the topic contract
of recorder/ridge2013.py, the tracker reads the fingertip in its own frame within its noise, the labels are
the pose changes', and the same seed gives the same bytes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sapien
from rosbags.highlevel import AnyReader

from afford_data import messages
from afford_data.errors import InputError
from recorder import objects, ridge2013, variability
from recorder.session import SESSION_FILE, TrialTask, session_id, trial_seed

SEED = 5
WIDTH, HEIGHT = ridge2013.QUICK.resolution
FRAME = ridge2013.FRAMES["camera"]
TRIAL_TOPICS = {
    "/afford/trial": "afford_msgs/msg/TrialEvent",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/camera/color/image_raw": "sensor_msgs/msg/Image",
    "/camera/depth/image_raw": "sensor_msgs/msg/Image",
    "/camera/color/camera_info": "sensor_msgs/msg/CameraInfo",
    "/tracker/pose": "geometry_msgs/msg/PoseStamped",
    "/groundtruth/objects": "afford_msgs/msg/ObjectState",
    "/groundtruth/mask": "sensor_msgs/msg/Image",
    "/groundtruth/contact": "geometry_msgs/msg/PointStamped",
    "/groundtruth/fingertip": "geometry_msgs/msg/PoseStamped",
    "/groundtruth/tracker_to_camera": "geometry_msgs/msg/TransformStamped",
}
CALIBRATION_TOPICS = {**{t: TRIAL_TOPICS[t] for t in (
    "/afford/trial", "/tf_static", "/camera/color/image_raw", "/camera/depth/image_raw", "/camera/color/camera_info",
    "/tracker/pose", "/groundtruth/mask", "/groundtruth/fingertip", "/groundtruth/tracker_to_camera")},
    "/groundtruth/marker": "geometry_msgs/msg/PointStamped"}
TRACKER_SIGMA = variability.load_model("ridge2013", "paper").sensor("tracker").position_m
PERIOD_NS = 1_000_000_000 / ridge2013.TRACKER_RATE

Messages = dict[str, list[tuple[int, Any]]]


def read(path: Path) -> tuple[dict[str, str], Messages]:
    """(topic → type, topic → [(log time, message)]) of one file, through rosbags."""
    types: dict[str, str] = {}
    by_topic: Messages = {}
    with AnyReader([path]) as reader:
        for connection in reader.connections:
            types[connection.topic] = connection.msgtype
        for connection, log_time, raw in reader.messages():
            by_topic.setdefault(connection.topic, []).append((log_time, reader.deserialize(raw, connection.msgtype)))
    return types, by_topic


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return ridge2013.record_session(tmp_path_factory.mktemp("ridge2013") / "session", quick=True, seed=SEED)


@pytest.fixture(scope="module")
def trials(session: Path) -> list[tuple[dict[str, str], Messages]]:
    return [read(path) for path in sorted(session.glob("trial-*.mcap"))]


def events(by_topic: Messages) -> dict[str, tuple[int, dict[str, Any]]]:
    return {message.phase: (log_time, json.loads(message.parameters_json))
            for log_time, message in by_topic["/afford/trial"]}


def tracker_to_camera(by_topic: Messages) -> sapien.Pose:
    transform = by_topic["/groundtruth/tracker_to_camera"][0][1]
    assert (transform.header.frame_id, transform.child_frame_id) == (FRAME, "tracker_source")
    t, q = transform.transform.translation, transform.transform.rotation
    return sapien.Pose([t.x, t.y, t.z], [q.w, q.x, q.y, q.z])


def positions(samples: list[tuple[int, Any]]) -> np.ndarray:
    return np.array([messages.pose_arrays(message.pose)[0] for _, message in samples])


def test_quick_session_has_every_object_and_region_and_a_calibration(session: Path) -> None:
    state = json.loads((session / SESSION_FILE).read_text())
    assert [entry["object"] for entry in state["trials"]] == list(ridge2013.OBJECTS)
    assert sorted(entry["push_region"] for entry in state["trials"]) == sorted(ridge2013.REGIONS)
    assert all(entry["label"] in ridge2013.LABELS for entry in state["trials"])
    assert (session / ridge2013.CALIBRATION_FILE).is_file()


def test_trials_carry_the_contract_topics_with_their_types(trials: list[tuple[dict[str, str], Messages]]) -> None:
    model = variability.load_model("ridge2013", "paper")
    for index, (types, by_topic) in enumerate(trials):
        assert types == TRIAL_TOPICS
        phases = events(by_topic)
        assert list(phases) == ["trial_start", "pre_capture", "action_start", "action_end", "post_capture",
                                "trial_end"]
        captures = [phases["pre_capture"][0], phases["post_capture"][0]]
        for topic in ("/camera/color/image_raw", "/camera/depth/image_raw", "/camera/color/camera_info",
                      "/groundtruth/mask", "/groundtruth/objects"):
            assert [log_time for log_time, _ in by_topic[topic]] == captures, topic
        colour, depth = by_topic["/camera/color/image_raw"][0][1], by_topic["/camera/depth/image_raw"][0][1]
        assert (colour.encoding, colour.width, colour.height, colour.header.frame_id) == ("rgb8", WIDTH, HEIGHT, FRAME)
        assert (depth.encoding, depth.width, depth.height, depth.header.frame_id) == ("16UC1", WIDTH, HEIGHT, FRAME)
        millimetres = messages.array_from_image(depth)
        assert 0 < np.mean(millimetres == 0) < 0.2  # a few missing returns, the table and object measured
        assert 500 <= np.median(millimetres[millimetres > 0]) <= 2000
        mask = messages.array_from_image(by_topic["/groundtruth/mask"][0][1])
        assert mask.any() and not mask.all()
        tf = by_topic["/tf_static"][0][1].transforms
        assert {(t.header.frame_id, t.child_frame_id) for t in tf} >= {("world", FRAME)}
        parameters = phases["trial_end"][1]
        assert {"object", "push_region", "seed", "variability", "label", "pose_change"} <= set(parameters)
        expected = model.draw(variability.stream(trial_seed(SEED, index), "draw"))
        assert parameters["variability"] == {"level": "paper", "draw": expected}


def test_tracker_samples_at_60_hz_during_the_push(trials: list[tuple[dict[str, str], Messages]]) -> None:
    for _, by_topic in trials:
        phases = events(by_topic)
        stamps = np.array([log_time for log_time, _ in by_topic["/tracker/pose"]])
        assert stamps[0] == phases["action_start"][0] and stamps[-1] <= phases["action_end"][0]
        assert phases["action_end"][0] - stamps[-1] < PERIOD_NS
        assert np.all(np.abs(np.diff(stamps) - PERIOD_NS) <= 1)
        assert len(stamps) >= 20
        assert {message.header.frame_id for _, message in by_topic["/tracker/pose"]} == {"tracker_source"}
        assert [t for t, _ in by_topic["/groundtruth/fingertip"]] == stamps.tolist()


def test_tracker_in_the_camera_frame_follows_the_fingertip_within_its_noise(
        trials: list[tuple[dict[str, str], Messages]]) -> None:
    for _, by_topic in trials:
        to_camera = tracker_to_camera(by_topic).to_transformation_matrix()
        tracked = positions(by_topic["/tracker/pose"]) @ to_camera[:3, :3].T + to_camera[:3, 3]
        truth = positions(by_topic["/groundtruth/fingertip"])
        error = tracked - truth
        assert np.sqrt(np.mean(error**2)) == pytest.approx(TRACKER_SIGMA, rel=0.35)  # per axis RMS
        assert np.abs(error).max() < 5 * TRACKER_SIGMA
        # The push runs approximately straight through the true contact point.
        contact = by_topic["/groundtruth/contact"][0][1].point
        assert np.min(np.linalg.norm(truth - [contact.x, contact.y, contact.z], axis=1)) < 0.006
        assert np.linalg.norm(truth[-1] - truth[0]) > 0.08


def test_labels_are_the_pose_changes(trials: list[tuple[dict[str, str], Messages]]) -> None:
    labels = []
    for _, by_topic in trials:
        (_, before), (_, after) = by_topic["/groundtruth/objects"]
        poses = [sapien.Pose(*(list(a) for a in messages.pose_arrays(state.pose))) for state in (before, after)]
        parameters = events(by_topic)["trial_end"][1]
        round_object = ridge2013.axisymmetric(objects.get(parameters["object"], ridge2013.OBJECT_LIBRARY))
        label, change = ridge2013.label(*poses, axisymmetric=round_object)
        assert parameters["label"] == label and parameters["pose_change"] == change
        labels.append(label)
        assert change["displacement_m"] > 0.01  # every push moved its object
    assert len(set(labels)) >= 2


def test_label_thresholds() -> None:
    rest = sapien.Pose([0.1, 0.0, 0.8])

    def turned(yaw_deg: float, tilt_deg: float = 0.0, shift: float = 0.05) -> sapien.Pose:
        yaw, tilt = np.deg2rad(yaw_deg), np.deg2rad(tilt_deg)
        q_yaw = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        q_tilt = sapien.Pose(q=[np.cos(tilt / 2), 0.0, np.sin(tilt / 2), 0.0])
        return sapien.Pose([0.1 + shift, 0.0, 0.8], q_yaw) * q_tilt

    assert ridge2013.label(rest, turned(3.0))[0] == "forward_translation"
    assert ridge2013.label(rest, turned(25.0))[0] == "left_rotation"
    assert ridge2013.label(rest, turned(-25.0))[0] == "right_rotation"
    assert ridge2013.label(rest, turned(40.0, tilt_deg=85.0))[0] == "forward_topple"
    assert ridge2013.label(rest, turned(25.0), axisymmetric=True)[0] == "forward_translation"
    assert ridge2013.axisymmetric(objects.get("yoghurt_bottle", ridge2013.OBJECT_LIBRARY))
    assert not ridge2013.axisymmetric(objects.get("biscuit_box", ridge2013.OBJECT_LIBRARY))


def test_same_seed_gives_the_same_bytes(session: Path, tmp_path: Path) -> None:
    state = json.loads((session / SESSION_FILE).read_text())
    again = tmp_path / "trial-00001.mcap"
    ridge2013.record_trial(TrialTask("ridge2013", state["config"], session_id("ridge2013", SEED), SEED, 1, str(again),
                                     state["provenance"]))
    assert again.read_bytes() == (session / "trial-00001.mcap").read_bytes()


def test_calibration_holds_the_control_points(session: Path) -> None:
    types, by_topic = read(session / ridge2013.CALIBRATION_FILE)
    assert types == CALIBRATION_TOPICS
    points = [(log_time, json.loads(message.parameters_json)) for log_time, message in by_topic["/afford/trial"]
              if message.phase == "calibration_point"]
    assert [p["point_index"] for _, p in points] == list(range(len(ridge2013.CALIBRATION_POINTS)))
    assert len(points) >= 8
    frames = [log_time for log_time, _ in by_topic["/camera/color/image_raw"]]
    stamps = np.array([log_time for log_time, _ in by_topic["/tracker/pose"]])
    tracked = positions(by_topic["/tracker/pose"])
    to_camera = tracker_to_camera(by_topic).to_transformation_matrix()
    for index, (start, _) in enumerate(points):
        end = frames[index]
        burst = (stamps >= start) & (stamps <= end)
        assert burst.sum() == ridge2013.CALIBRATION_SAMPLES
        # The burst's mean, through the true transform, is the marker centre the camera sees.
        centre = tracked[burst].mean(axis=0) @ to_camera[:3, :3].T + to_camera[:3, 3]
        marker = by_topic["/groundtruth/marker"][index][1].point
        assert np.linalg.norm(centre - [marker.x, marker.y, marker.z]) < 3 * TRACKER_SIGMA
        # The marker is visible: bright green pixels on the sensor's mask.
        rgb = messages.array_from_image(by_topic["/camera/color/image_raw"][index][1]).astype(int)
        mask = messages.array_from_image(by_topic["/groundtruth/mask"][index][1]) > 0
        green = (rgb[..., 1] > 180) & (rgb[..., 0] < 120)
        assert (green & mask).sum() >= 10 and (green & ~mask).sum() == 0


def test_config_cycles_regions_and_refuses_bad_options() -> None:
    config = ridge2013.make_config()
    assert config.trials == 135
    for object_id in ridge2013.OBJECTS:
        regions = [config.trial(i)[1] for i in range(config.trials) if config.trial(i)[0] == object_id]
        assert len(regions) == 27 and set(regions[:5]) == set(ridge2013.REGIONS)
    with pytest.raises(InputError, match="not one of the ridge2013 objects"):
        ridge2013.make_config(objects="teapot")
    with pytest.raises(InputError, match="--variability"):
        ridge2013.make_config(variability="some")
    with pytest.raises(InputError, match="--pushes"):
        ridge2013.make_config(pushes=0)


class _Silent:
    def event(self, episode: Any, phase: str) -> None: ...

    def stepped(self, episode: Any) -> None: ...


def test_variability_none_is_the_clean_rig() -> None:
    config = ridge2013.make_config(quick=True, variability="none")
    push = ridge2013.Push(config, "marshmallow_box", "centre", trial_seed(SEED, 1), render=False)
    push.run(_Silent())
    assert np.allclose(push.start_pose.p[:2], [0.10, 0.0]) and push.start_pose.q.tolist() == [1.0, 0.0, 0.0, 0.0]
    view = np.subtract(ridge2013.CAMERA_TARGET, ridge2013.CAMERA_EYE)[:2]
    assert np.allclose(push.line.direction[:2], view / np.linalg.norm(view), atol=1e-3)
    assert push.outcome[0] == "forward_translation"  # square to the camera, pushed through its centre
    assert push.draw == variability.load_model("ridge2013", "none").nominal()
