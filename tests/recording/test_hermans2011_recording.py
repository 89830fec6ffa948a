"""A quick hermans2011 session recorded once per module: the files carry the documented topics, every picture
shows its object centred and at one magnification whatever the zoom, and the same seed gives the same bytes."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sapien
from rosbags.highlevel import AnyReader

from afford_data import messages
from afford_data.errors import InputError
from afford_data.reader import open_bag
from recorder import hermans2011
from recorder import hermans2011_objects as objects

OPTIONS: dict[str, Any] = {"quick": True, "instances": "ball_01,book_02", "views": 2, "seed": 5}


def documented_topics() -> dict[str, str]:
    """The topic table of recorder/hermans2011.py's docstring: topic -> full type name."""
    rows = re.findall(r"^\| ``(/[^`]+)`` \| (\S+)/(\S+)", hermans2011.__doc__ or "", flags=re.MULTILINE)
    return {topic: f"{package}/msg/{name}" for topic, package, name in rows}


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return hermans2011.record_session(tmp_path_factory.mktemp("hermans2011") / "session", **OPTIONS)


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


def at(stream: list[tuple[int, Any]], time_ns: int) -> Any:
    return next(message for t, message in stream if t == time_ns)


def test_every_trial_opens_in_anyreader_with_the_documented_topics(session: Path) -> None:
    topics = documented_topics()
    assert len(topics) == 9 and topics["/odom"] == "nav_msgs/msg/Odometry"
    state = json.loads((session / "session.json").read_text())
    assert [t["instance"] for t in state["trials"]] == ["ball_01", "book_02"]
    assert [t["images"] for t in state["trials"]] == [2, 2]
    for path in sorted(session.glob("trial-*.mcap")):
        with AnyReader([path], default_typestore=messages.typestore()) as reader:
            assert {c.topic: c.msgtype for c in reader.connections} == topics
            counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts["/camera/color/image_raw"] == counts["/camera/pose"] == 2


def test_the_trial_events_carry_the_instance_and_its_23_attributes(trials: list[dict]) -> None:
    for trial, instance_id in zip(trials, ("ball_01", "book_02"), strict=True):
        events = [message for _, message in trial["/afford/trial"]]
        phases = [e.phase for e in events]
        assert phases == ["trial_start", *["action_start", "action_end", "pre_capture"] * 2, "trial_end"]
        parameters = json.loads(events[0].parameters_json)
        assert events[0].object_id == parameters["instance"] == instance_id
        assert parameters["attributes"] == objects.get(instance_id).attributes()
        assert set(parameters["attributes"]) == set(objects.ATTRIBUTES) and len(parameters["views"]) == 2


def test_every_picture_shows_its_object_centred_at_one_magnification(trials: list[dict]) -> None:
    width, height = hermans2011.QUICK.resolution
    for trial in trials:
        instance_id = json.loads(trial["/afford/trial"][0][1].parameters_json)["instance"]
        lower, upper = objects.get(instance_id).bounds
        magnifications, fovs = [], []
        for time_ns, image in trial["/camera/color/image_raw"]:
            info, camera = at(trial["/camera/color/camera_info"], time_ns), at(trial["/camera/pose"], time_ns)
            truth = at(trial["/groundtruth/objects"], time_ns)
            centre = sapien.Pose(*messages.pose_arrays(truth.pose)) * sapien.Pose((lower + upper) / 2)
            local = (sapien.Pose(*messages.pose_arrays(camera.pose)).inv() * centre).p
            k = messages.intrinsics(info)
            u, v = k[0, 0] * local[0] / local[2] + k[0, 2], k[1, 1] * local[1] / local[2] + k[1, 2]
            assert abs(u - (width - 1) / 2) < 0.06 * width and abs(v - (height - 1) / 2) < 0.06 * width
            magnifications.append(k[0, 0] / np.linalg.norm(local) * hermans2011.REFERENCE_WIDTH / width)
            fovs.append(at(trial["/ptz/state"], time_ns).position[2])
            mask = messages.array_from_image(at(trial["/groundtruth/camera/color/mask"], time_ns)) > 0
            rows, columns = np.nonzero(mask)
            assert len(rows) > 100 and abs(columns.mean() - u) < 0.1 * width
            assert image.width == width and image.encoding == "rgb8"
        assert abs(fovs[0] - fovs[1]) > np.deg2rad(0.5)  # the views zoomed differently ...
        assert np.allclose(magnifications, hermans2011.MAGNIFICATION_PX_PER_M, rtol=0.08)  # ... to one scale


def test_the_robot_drove_between_the_views_on_its_wheels(trials: list[dict]) -> None:
    for trial in trials:
        odometry = [message for _, message in trial["/odom"]]
        start, end = (np.array([o.pose.pose.position.x, o.pose.pose.position.y]) for o in (odometry[0],
                                                                                            odometry[-1]))
        assert np.linalg.norm(end - start) > 0.5
        wheels = np.array([m.position[:2] for _, m in trial["/joint_states"]])
        assert np.all(np.abs(wheels[-1] - wheels[0]) > 5.0)  # radians: the wheels turned


def test_the_same_seed_gives_the_same_bytes(session: Path, tmp_path: Path) -> None:
    twin = hermans2011.record_session(tmp_path / "another-name", **{**OPTIONS, "instances": "ball_01"})
    assert raw_messages(twin / "trial-00000.mcap") == raw_messages(session / "trial-00000.mcap")


def test_default_and_quick_configs() -> None:
    assert hermans2011.DEFAULT.images == 375 and hermans2011.DEFAULT.trials == len(objects.library())
    per_category: dict[str, int] = {}
    for instance_id, views in hermans2011.paper_views().items():
        category = objects.get(instance_id).category
        per_category[category] = per_category.get(category, 0) + views
    assert all(55 <= n <= 67 for n in per_category.values())
    assert hermans2011.QUICK.trials == 6 and hermans2011.QUICK.images == 12
    assert {objects.get(i).category for i in hermans2011.QUICK.instance_ids} == set(objects.by_category())
    assert hermans2011.QUICK_REPRODUCTION == {}


@pytest.mark.parametrize(("options", "fragment"), [
    ({"instances": "ball_01,teapot"}, "unknown hermans2011 object 'teapot'"),
    ({"instances": "ball_01,ball_01"}, "lists an instance twice"),
    ({"views": 0}, "--views"),
    ({"resolution": "640by480"}, "--resolution"),
    ({"colour": "red"}, "unexpected keyword"),
])
def test_bad_options_are_input_errors(tmp_path: Path, options: dict[str, Any], fragment: str) -> None:
    with pytest.raises(InputError, match=fragment):
        hermans2011.record_session(tmp_path / "s", quick=True, **options)
    assert not (tmp_path / "s").exists()

