"""A small mar2015 session recorded once per module: the files follow the recording contract and the topic
table, the kinematics published for the tool view land on the tool, the cube stays in view and is pulled,
not teleported, and bad input is one clear line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from afford_data import cli, messages
from afford_data.errors import InputError
from afford_data.reader import open_bag
from converters.perception.geometry import pose_matrix, project
from recorder import mar2015, tools
from recorder.scene import EPOCH_NS
from recorder.tools import UnknownToolPose

OPTIONS: dict[str, Any] = {"quick": True, "tools": "hook,Stick", "poses": "left", "seed": 4}
"""Two tools of the default tool set (``paper``; our own tools' physics is test_mar2015_physics.py's)."""
TOPICS = {
    "/afford/trial": "afford_msgs/msg/TrialEvent",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/camera/left/image_raw": "sensor_msgs/msg/Image",
    "/camera/left/camera_info": "sensor_msgs/msg/CameraInfo",
    "/hand/pose": "geometry_msgs/msg/PoseStamped",
    "/tool/tooltip": "geometry_msgs/msg/PoseStamped",
    "/groundtruth/cube": "afford_msgs/msg/ObjectState",
    "/groundtruth/camera/left/mask": "sensor_msgs/msg/Image",
}
PULL_PHASES = ["pre_capture", "action_start", "action_end", "post_capture"]
CAUGHT = 0.12
"""A caught cube comes most of the 20 cm drag (m; the paper's hook carries it 13 to 15 cm here); a tool that
comes down on it tips it over, about its 5 cm edge."""


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return mar2015.record_session(tmp_path_factory.mktemp("mar2015") / "session", **OPTIONS)


@pytest.fixture(scope="module")
def trials(session: Path) -> list[dict[str, list[tuple[int, Any]]]]:
    """Every trial's messages by topic: (log time, decoded message)."""
    decoded = []
    for path in sorted(session.glob("trial-*.mcap")):
        by_topic: dict[str, list[tuple[int, Any]]] = {}
        with open_bag(path) as bag:
            for topic, log_time, message in bag.messages():
                by_topic.setdefault(topic, []).append((log_time, message))
        decoded.append(by_topic)
    return decoded


def test_the_session_holds_one_trial_per_tool_pose(session: Path) -> None:
    assert sorted(p.name for p in session.iterdir()) == ["session.json", "trial-00000.mcap", "trial-00001.mcap"]
    state = json.loads((session / "session.json").read_text())
    assert state["protocol"] == "mar2015" and state["seed"] == 4 and state["trials_planned"] == 2
    assert [(t["tool"], t["pose"], t["images"]) for t in state["trials"]] == [("hook", "left", 23),
                                                                              ("Stick", "left", 23)]


def test_every_trial_opens_in_anyreader_with_the_documented_topics(session: Path) -> None:
    for path in sorted(session.glob("trial-*.mcap")):
        with AnyReader([path], default_typestore=messages.typestore()) as reader:
            assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
            assert all(t >= EPOCH_NS for _, t, _ in reader.messages())


def test_events_mark_the_tool_view_and_eleven_pulls_with_their_parameters(trials: list[dict]) -> None:
    for index, trial in enumerate(trials):
        events = [message for _, message in trial["/afford/trial"]]
        assert [e.phase for e in events] == ["trial_start", "tool_view", *PULL_PHASES * 11, "trial_end"]
        assert {(e.protocol, e.trial_index, e.action, e.object_id) for e in events} == {("mar2015", index, "pull",
                                                                                         "cube")}
        parameters = json.loads(events[0].parameters_json)
        assert parameters["tool"] == ("hook", "Stick")[index] and parameters["pose"] == "left"
        assert parameters["offsets_m"] == [round(cm / 100, 2) for cm in range(-5, 6)]
        assert parameters["cube"]["size"] == tools.TOOL_SETS["paper"].cube.size and parameters["tool_set"] == "paper"
        pulls = [json.loads(e.parameters_json) for e in events if e.phase == "pre_capture"]
        assert [(p["pull"], p["offset_m"]) for p in pulls] == list(enumerate(parameters["offsets_m"]))


def test_images_come_with_camera_info_and_the_eye_pose(trials: list[dict]) -> None:
    for trial in trials:
        images = trial["/camera/left/image_raw"]
        assert len(images) == len(trial["/camera/left/camera_info"]) == 23
        eye_at = {t for t, tf in trial["/tf"] for s in tf.transforms if s.child_frame_id == "camera_left_optical"}
        assert {t for t, _ in images} <= eye_at
        for _, image in images:
            assert (image.width, image.height, image.encoding) == (*mar2015.QUICK.resolution, "rgb8")
            assert image.header.frame_id == "camera_left_optical"
        static = trial["/tf_static"][0][1].transforms
        assert {(s.header.frame_id, s.child_frame_id) for s in static} == {("world", "table"), ("hand", "tooltip")}


def test_the_published_tooltip_and_hand_project_onto_the_tool(trials: list[dict]) -> None:
    for trial in trials:
        (view_time, _), = [(t, e) for t, e in trial["/afford/trial"] if e.phase == "tool_view"]
        info = trial["/camera/left/camera_info"][0][1]
        mask = next(messages.array_from_image(m) for t, m in trial["/groundtruth/camera/left/mask"] if t == view_time)
        for topic in ("/tool/tooltip", "/hand/pose"):
            (stamp, pose), = trial[topic]
            assert stamp == view_time and pose.header.frame_id == "camera_left_optical"
            u, v = project(messages.intrinsics(info), pose_matrix(pose.pose)[None, :3, 3])[0].round().astype(int)
            window = mask[max(0, v - 2):v + 3, max(0, u - 2):u + 3]
            assert window.max() == 255, f"{topic} projects off the tool at ({u}, {v})"


def test_the_cube_is_in_view_before_and_after_every_pull(trials: list[dict]) -> None:
    for trial in trials:
        masks = [messages.array_from_image(m) for _, m in trial["/groundtruth/camera/left/mask"]][1:]
        areas = np.array([(mask > 0).sum() for mask in masks])
        assert len(areas) == 22 and areas.min() > 150


def test_the_cube_is_dragged_not_teleported_and_put_back(trials: list[dict]) -> None:
    hook = trials[0]
    track = [(t, np.array([m.pose.position.x, m.pose.position.y])) for t, m in hook["/groundtruth/cube"]]
    events = hook["/afford/trial"]
    starts = [t for t, e in events if e.phase == "action_start"]
    ends = [t for t, e in events if e.phase == "post_capture"]
    pulled = 0
    for start, end in zip(starts, ends, strict=True):
        during = np.array([p for t, p in track if start <= t <= end])
        assert np.linalg.norm(np.diff(during, axis=0), axis=1).max() < 0.02
        pulled += np.linalg.norm(during[-1] - during[0]) > CAUGHT
    assert pulled >= 5, "the left hook catches the cube from at least half the offsets"
    homes = np.array([p for t, p in track if t in set(starts)])
    assert np.ptp(homes, axis=0).max() < 0.03, "the cube is put back near its home before every pull"


@pytest.mark.parametrize(("options", "error", "message"), [
    ({"tools": "hook,hammer"}, UnknownToolPose, "unknown tool 'hammer'; known tools: flatTop, Stick, Lstick"),
    ({"poses": "left,up"}, UnknownToolPose, "unknown pose 'up'; known poses: left, front, right"),
    ({"tools": "hook,hook"}, InputError, "--tools lists a name twice"),
    ({"trials_per_pose": 0}, InputError, "--trials-per-pose must be at least 1"),
    ({"resolution": "big"}, InputError, "--resolution must look like 640x480"),
    ({"pull_speed": 3.0}, InputError, "--pull-speed must be between"),
    ({"grasp_turn": 50.0}, InputError, "--grasp-turn must be between 0 and 45 degrees, got 50.0"),
    ({"tracker_noise": -0.01}, InputError, "--tracker-noise must be between 0 and 0.03 m, got -0.01"),
])
def test_bad_options_are_one_clear_error(tmp_path: Path, options: dict, error: type, message: str) -> None:
    with pytest.raises(error, match=message) as raised:
        mar2015.record_session(tmp_path / "s", quick=True, **options)
    assert "\n" not in str(raised.value)
    assert not (tmp_path / "s").exists()


def test_an_unknown_tool_on_the_command_line_is_one_line_and_exit_2(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["record", "mar2015", "--out", str(tmp_path / "s"), "--quick", "--tools", "spoon"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "unknown tool 'spoon'" in err


def test_rerecording_a_trial_gives_the_same_bytes(session: Path, tmp_path: Path) -> None:
    again = tmp_path / session.name  # the session name is in every event
    again.mkdir()
    (again / "session.json").write_bytes((session / "session.json").read_bytes())
    mar2015.record_session(again, **OPTIONS)
    assert (again / "trial-00001.mcap").read_bytes() == (session / "trial-00001.mcap").read_bytes()
