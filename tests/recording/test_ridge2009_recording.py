"""A quick ridge2009 session recorded once per module: the files follow the recording contract, the images
and depth agree with the ground truth, the same seed gives the same bytes (in one process or two), and bad
input is one clear line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from afford_data import messages, pipeline
from afford_data.errors import InputError
from afford_data.reader import open_bag
from recorder import ridge2009, variability
from recorder.objects import UnknownObject
from recorder.scene import EPOCH_NS
from recorder.sensors import depth_edges
from recorder.session import trial_seed

OPTIONS: dict[str, Any] = {"quick": True, "objects": "book,pepsi_can", "depth_noise": "off", "seed": 3}
SIZE = ridge2009.QUICK.resolution
TOPICS = {
    "/afford/trial": "afford_msgs/msg/TrialEvent",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/stereo/left/image_raw": "sensor_msgs/msg/Image",
    "/stereo/depth/image_raw": "sensor_msgs/msg/Image",
    "/stereo/left/camera_info": "sensor_msgs/msg/CameraInfo",
    "/camera/color/image_raw": "sensor_msgs/msg/Image",
    "/camera/color/camera_info": "sensor_msgs/msg/CameraInfo",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/arm/ee_pose": "geometry_msgs/msg/PoseStamped",
    "/groundtruth/objects": "afford_msgs/msg/ObjectState",
    "/groundtruth/stereo/mask": "sensor_msgs/msg/Image",
    "/groundtruth/stereo/depth": "sensor_msgs/msg/Image",
    "/groundtruth/camera/color/mask": "sensor_msgs/msg/Image",
}


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return ridge2009.record_session(tmp_path_factory.mktemp("ridge2009") / "session", **OPTIONS)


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


def raw_messages(path: Path) -> list[tuple[str, int, bytes]]:
    with AnyReader([path], default_typestore=messages.typestore()) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def test_the_session_holds_two_trials_and_session_json(session: Path) -> None:
    assert sorted(p.name for p in session.iterdir()) == ["session.json", "trial-00000.mcap", "trial-00001.mcap"]
    state = json.loads((session / "session.json").read_text())
    assert state["protocol"] == "ridge2009" and state["seed"] == 3 and state["trials_planned"] == 2
    assert [(t["object"], t["push"]) for t in state["trials"]] == [("book", 0), ("pepsi_can", 0)]
    assert ridge2009.Config.from_json(state["config"]).objects == ("book", "pepsi_can")


def test_every_trial_opens_in_anyreader_with_the_documented_topics(session: Path) -> None:
    for path in sorted(session.glob("trial-*.mcap")):
        with AnyReader([path], default_typestore=messages.typestore()) as reader:
            assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
            for connection, _, raw in reader.messages():
                reader.deserialize(raw, connection.msgtype)


def test_afford_doctor_passes_the_session(session: Path) -> None:
    failed = [c for c in pipeline.doctor(session) if not c.ok]
    assert not failed, failed


def test_mcap_metadata_carries_provenance_and_the_trial(session: Path) -> None:
    with open_bag(session / "trial-00001.mcap") as bag:
        metadata = dict(bag.metadata)
    assert "packages" in metadata["provenance"]
    assert metadata["trial"]["trial_index"] == "1" and metadata["trial"]["seed"] == str(trial_seed(3, 1))


def test_phases_come_in_order_with_the_parameters(trials) -> None:
    for index, trial in enumerate(trials):
        events = [m for _, m in trial["/afford/trial"]]
        assert [e.phase for e in events] == [
            "trial_start", "pre_capture", "action_start", "action_end", "post_capture", "trial_end"]
        assert {e.object_id for e in events} == {("book", "pepsi_can")[index]}
        parameters = json.loads(events[0].parameters_json)
        assert parameters["affordance"] == ("slide", "roll")[index]
        draw = parameters["variability"]["draw"]  # the push speed is the rig's, jittered by the trial's draw
        assert parameters["push"]["speed"] == pytest.approx(ridge2009.QUICK.push_speed * draw["push.speed_scale"])


def test_stamps_are_log_times_after_the_epoch(trials) -> None:
    for trial in trials:
        for topic, entries in trial.items():
            for log_time, message in entries:
                assert log_time >= EPOCH_NS
                if hasattr(message, "header"):
                    assert messages.stamp_ns(message.header.stamp) == log_time, topic


def test_images_have_the_configured_size_and_encoding(trials) -> None:
    expected = {"/stereo/left/image_raw": "mono8", "/stereo/depth/image_raw": "16UC1",
                "/groundtruth/stereo/depth": "32FC1", "/groundtruth/stereo/mask": "mono8",
                "/camera/color/image_raw": "rgb8", "/groundtruth/camera/color/mask": "mono8"}
    for trial in trials:
        for topic, encoding in expected.items():
            for _, image in trial[topic]:
                assert (image.encoding, image.width, image.height) == (encoding, *SIZE), topic
        infos = [m for _, m in trial["/camera/color/camera_info"]]
        assert len(infos) == len(trial["/camera/color/image_raw"]) == len(trial["/groundtruth/camera/color/mask"])
        assert (infos[0].width, infos[0].height) == SIZE


def test_depth_equals_the_ground_truth_with_noise_off(trials) -> None:
    for trial in trials:
        (_, depth), = trial["/stereo/depth/image_raw"]
        (_, truth), = trial["/groundtruth/stereo/depth"]
        metres = messages.array_from_image(truth)
        assert np.isfinite(metres).mean() > 0.99
        assert np.array_equal(messages.array_from_image(depth), messages.metres_to_depth_mm(metres))


def test_masks_cover_the_object_where_it_is(trials) -> None:
    for trial in trials:
        (_, mask), = trial["/groundtruth/stereo/mask"]
        assert (messages.array_from_image(mask) == 255).sum() > 200
        frames = [messages.array_from_image(m) for _, m in trial["/groundtruth/camera/color/mask"]]
        assert all(set(np.unique(f)) <= {0, 255} for f in frames)
        assert min((f == 255).sum() for f in frames) > 50


def test_video_rate_and_state_rate(trials) -> None:
    for trial in trials:
        video = np.diff([t for t, _ in trial["/camera/color/image_raw"]])
        assert np.allclose(video, 1e9 / ridge2009.QUICK.fps, atol=1)
        states = np.diff([t for t, _ in trial["/joint_states"]])
        assert np.allclose(states, 1e9 / ridge2009.STATE_RATE, atol=1)
        (_, joints) = trial["/joint_states"][0]
        assert len(joints.name) == 7 and len(joints.position) == 7


def test_static_transforms_name_the_documented_frames(trials) -> None:
    (_, tf), = trials[0]["/tf_static"]
    assert {(t.header.frame_id, t.child_frame_id) for t in tf.transforms} == {
        ("world", "table"), ("world", "stereo_optical"), ("world", "camera_color_optical"), ("world", "arm_base")}


def test_the_can_rolls_further_than_the_book_slides(trials) -> None:
    def travel(trial: dict[str, list[tuple[int, Any]]]) -> float:
        poses = [m.pose.position for _, m in trial["/groundtruth/objects"]]
        return float(np.hypot(poses[-1].x - poses[0].x, poses[-1].y - poses[0].y))

    book, can = (travel(t) for t in trials)
    assert can > 1.5 * book > 0.1


def test_rerunning_a_finished_session_records_nothing(session: Path) -> None:
    before = {p.name: p.stat().st_mtime_ns for p in session.glob("trial-*.mcap")}
    ridge2009.record_session(session, **OPTIONS)
    assert {p.name: p.stat().st_mtime_ns for p in session.glob("trial-*.mcap")} == before


def test_the_same_seed_gives_the_same_bytes_in_another_process_and_folder(session: Path, tmp_path: Path) -> None:
    twin = ridge2009.record_session(tmp_path / "another-name", workers=2, **OPTIONS)  # no folder name in the bytes
    for name in ("trial-00000.mcap", "trial-00001.mcap"):
        assert raw_messages(twin / name) == raw_messages(session / name), name


def test_a_different_seed_gives_a_different_placement() -> None:
    config = ridge2009.make_config(quick=True)
    first = ridge2009.Push(config, "book", trial_seed(3, 0), render=False).start_pose
    again = ridge2009.Push(config, "book", trial_seed(3, 0), render=False).start_pose
    other = ridge2009.Push(config, "book", trial_seed(4, 0), render=False).start_pose
    assert np.array_equal(first.p, again.p) and np.array_equal(first.q, again.q)
    assert not np.allclose(first.p, other.p)
    for pose in (first, other):  # table frame, near the start: the placement's bounds (3 cm) and the rig's 3 mm
        assert np.all(np.abs(pose.p[:2] - ridge2009.OBJECT_START) < 0.045)


def test_default_and_quick_configs() -> None:
    assert ridge2009.DEFAULT.trials == 160 and ridge2009.DEFAULT.fps == 30
    assert ridge2009.DEFAULT.resolution == (640, 480)
    assert ridge2009.make_config(fps=60, resolution="800x600").resolution == (800, 600)
    assert ridge2009.QUICK.trials == 8


@pytest.mark.parametrize(("options", "error", "fragment"), [
    ({"objects": "book,teapot"}, UnknownObject, "unknown object id 'teapot'"),
    ({"objects": "tennis_ball"}, InputError, "not one of the ridge2009 objects"),
    ({"pushes": 0}, InputError, "--pushes"),
    ({"fps": 25}, InputError, "--fps"),
    ({"resolution": "640by480"}, InputError, "--resolution"),
    ({"colour": "red"}, InputError, "unexpected keyword"),
])
def test_bad_options_are_input_errors(tmp_path: Path, options: dict[str, Any], error: type, fragment: str) -> None:
    with pytest.raises(error, match=fragment):
        ridge2009.record_session(tmp_path / "s", **options)
    assert not (tmp_path / "s" / "session.json").exists()


def afford(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "afford_data.cli", *args], capture_output=True, text=True,
                          timeout=300, env={**os.environ, **(env or {})})


def one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode != 0
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    return lines[0]


def test_cli_bad_input_is_one_line(tmp_path: Path) -> None:
    assert "unknown protocol 'nosuch'" in one_error_line(afford("record", "nosuch", "--out", str(tmp_path / "a")))
    assert "unknown object id 'teapot'" in one_error_line(
        afford("record", "ridge2009", "--out", str(tmp_path / "b"), "--objects", "teapot"))
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert "cannot write to output directory" in one_error_line(
        afford("record", "ridge2009", "--quick", "--out", str(blocker / "c")))


def test_cli_without_a_vulkan_device_says_how_to_install_lavapipe(tmp_path: Path) -> None:
    nowhere = str(tmp_path / "none.json")
    result = afford("record", "ridge2009", "--quick", "--out", str(tmp_path / "s"),
                    env={"VK_ICD_FILENAMES": nowhere, "VK_DRIVER_FILES": nowhere})
    line = one_error_line(result)
    assert result.returncode == 2
    assert "lavapipe" in line and "bookworm-backports" in line and "make setup" in line


def _listed(session: Path) -> bool:
    """Whether session.json lists a finished trial yet."""
    try:
        return bool(json.loads((session / "session.json").read_text())["trials"])
    except (OSError, ValueError, KeyError):
        return False


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A CLI session (depth noise on) interrupted with SIGINT during its second trial, then rerun."""
    out = tmp_path_factory.mktemp("cli") / "session"
    arguments = ["record", "ridge2009", "--quick", "--out", str(out), "--objects", "tea_box,book,cd_box"]
    process = subprocess.Popen([sys.executable, "-m", "afford_data.cli", *arguments], stderr=subprocess.PIPE,
                               text=True)
    deadline = time.monotonic() + 240
    while not _listed(out) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    finished = sorted(p.name for p in out.glob("trial-*.mcap"))
    state = json.loads((out / "session.json").read_text())
    checks = [c for name in finished for c in pipeline.doctor(out / name)]
    mtime = (out / "trial-00000.mcap").stat().st_mtime_ns
    rerun = afford(*arguments)
    return {"out": out, "returncode": process.returncode, "stderr": stderr, "finished": finished,
            "state": state, "checks": checks, "mtime": mtime, "rerun": rerun}


def test_ctrl_c_keeps_the_finished_trials(interrupted: dict[str, Any]) -> None:
    assert interrupted["returncode"] == 130, interrupted["stderr"]
    assert interrupted["stderr"].strip().splitlines()[-1] == "afford: error: interrupted; finished work was kept"
    assert interrupted["finished"] == ["trial-00000.mcap"]
    assert [t["file"] for t in interrupted["state"]["trials"]] == ["trial-00000.mcap"]
    assert all(c.ok for c in interrupted["checks"])


def test_a_rerun_finishes_the_interrupted_session(interrupted: dict[str, Any]) -> None:
    out = interrupted["out"]
    assert interrupted["rerun"].returncode == 0, interrupted["rerun"].stderr
    assert sorted(p.name for p in out.iterdir()) == ["session.json", *(f"trial-{i:05d}.mcap" for i in range(3))]
    assert (out / "trial-00000.mcap").stat().st_mtime_ns == interrupted["mtime"]


def test_noisy_depth_stays_within_the_noise_model(interrupted: dict[str, Any]) -> None:
    with open_bag(interrupted["out"] / "trial-00000.mcap") as bag:
        images = {topic: message for topic, _, message in bag.messages(
            ["/stereo/depth/image_raw", "/groundtruth/stereo/depth"])}
    depth = messages.depth_to_metres(images["/stereo/depth/image_raw"])
    truth = messages.array_from_image(images["/groundtruth/stereo/depth"])
    # The default variability (paper) measures depth through disparity (recorder.variability.stereo_depth).
    noise = variability.load_model("ridge2009", "paper").sensor("stereo")
    camera = ridge2009.stereo_camera(ridge2009.QUICK)
    fb = camera.width / 2 / np.tan(np.deg2rad(camera.fovx_deg) / 2) * noise.baseline_m
    valid = np.isfinite(depth)
    sigma = truth[valid] ** 2 / fb * np.hypot(noise.matching_sigma_px, noise.subpixel_px / np.sqrt(12))
    assert np.all(np.abs(depth[valid] - truth[valid]) <= 6 * sigma + 0.0005)  # 0.5 mm: rounding to mm
    assert np.std(depth[valid] - truth[valid]) > 0.5 * np.mean(sigma)
    holes = ~valid & np.isfinite(truth)
    explained = depth_edges(truth, noise.edge_jump_m, noise.edge_width) | (truth > noise.max_range_m - 0.02)
    assert holes.sum() > 0 and np.all(explained[holes])
