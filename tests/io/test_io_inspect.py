"""``afford info`` and ``afford doctor`` on recordings: a good one passes, each kind of damage fails its check."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from iohelpers import (
    COLOR,
    DEPTH,
    FRAME_NS,
    T0,
    flip_bit,
    trial_messages,
    unknown_type_mcap,
    write_recording,
    write_ros1,
)

from afford_data import messages as m
from afford_data import salvage
from afford_data.errors import InputError
from afford_data.inspect import check_recording, describe_bag

RATES = {COLOR: 30.0, DEPTH: 30.0}


def failing(checks: list) -> dict[str, str]:
    return {check.name: check.detail for check in checks if not check.ok}


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("inspect") / "trial.mcap"
    return write_recording(path, trial_messages(frames=20), chunk_size=4096,
                           metadata={"session": {"protocol": "ridge2009", "seed": "3"}})


def test_describe_bag(good: Path) -> None:
    description = describe_bag(good)
    json.dumps(description)
    assert description["format"] == "mcap" and description["profile"] == "ros2"
    assert description["complete"] is True and "damage" not in description
    assert description["messages"] == 3 + 20 * 5
    assert description["start_ns"] == T0 and description["duration_s"] == pytest.approx(21 * FRAME_NS / 1e9)
    topics = {entry["topic"]: entry for entry in description["topics"]}
    assert topics[COLOR] == {"topic": COLOR, "type": "sensor_msgs/msg/Image", "messages": 20}
    assert description["metadata"] == {"session": {"protocol": "ridge2009", "seed": "3"}}
    assert description["compression"] == ["zstd"]


def test_info_says_messages_were_not_decoded_and_doctor_decodes_them(good: Path, tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture) -> None:
    from afford_data import cli

    ros1 = write_ros1(tmp_path / "trial.bag", trial_messages(frames=4))
    for path in (good, ros1):
        assert describe_bag(path)["messages_decoded"] == "not checked (afford doctor decodes every message)"
    assert cli.main(["info", str(good)]) == 0
    assert "messages_decoded: not checked (afford doctor decodes every message)" in capsys.readouterr().out
    assert "messages decode" in {check.name for check in check_recording(good)}


def test_describe_damaged_and_foreign_bags(good: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    description = describe_bag(cut)
    assert description["complete"] is False and description["damage"]["skipped_bytes"] > 0
    ros1 = describe_bag(write_ros1(tmp_path / "trial.bag", trial_messages(frames=4)))
    assert ros1["format"] == "rosbag1" and ros1["messages"] == 3 + 4 * 5


def test_good_recording_passes_every_check(good: Path) -> None:
    checks = check_recording(good, RATES)
    assert failing(checks) == {}
    assert {c.name for c in checks} == {"magic", "chunk CRCs", "data section CRC", "summary", "schemas",
                                        "log time order", "rate gaps", "depth encoding", "depth range",
                                        "header stamps", "messages decode", "readable"}


def test_truncated_recording_fails_structure_checks(good: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good.read_bytes()[: salvage.scan(good).data_end_offset])
    assert set(failing(check_recording(cut))) == {"magic", "data section CRC", "summary", "readable"}


def test_flipped_bit_fails_crc_checks(good: Path, tmp_path: Path) -> None:
    damaged = tmp_path / "flip.mcap"
    damaged.write_bytes(good.read_bytes())
    chunk = salvage.scan(good).chunks[2]
    flip_bit(damaged, chunk.data_offset + chunk.data_length // 2)
    failed = failing(check_recording(damaged))
    assert set(failed) == {"chunk CRCs", "data section CRC", "summary", "readable"}
    total = len(salvage.scan(good).chunks)
    assert failed["chunk CRCs"] == f"{total - 1} of {total} chunks sound"


def test_gaps_against_nominal_rate(tmp_path: Path) -> None:
    dropped = range(T0 + 9 * FRAME_NS, T0 + 13 * FRAME_NS)  # four colour frames
    items = [item for item in trial_messages(frames=20) if not (item[0] == COLOR and item[1] in dropped)]
    path = write_recording(tmp_path / "gappy.mcap", items)
    failed = failing(check_recording(path, RATES))
    assert set(failed) == {"rate gaps"}
    assert "/camera/color/image_raw: 1 gaps, longest 166.7 ms" in failed["rate gaps"]
    assert "/missing: 0 messages" in failing(check_recording(path, {**RATES, "/missing": 10.0}))["rate gaps"]


def depth_frame(t: int, pixels: np.ndarray, encoding: str) -> tuple:
    return (DEPTH, t, m.image_from_array(pixels, encoding, t, "cam"))


def test_depth_encoding_and_range(tmp_path: Path) -> None:
    t = T0 + FRAME_NS
    metres = np.full((4, 4), 0.8, dtype=np.float32)
    good = write_recording(tmp_path / "ok.mcap", [depth_frame(t, metres, "32FC1"),
                                                  depth_frame(t + FRAME_NS, np.full((4, 4), 800, np.uint16), "16UC1")])
    assert failing(check_recording(good)) == {}
    wrong = write_recording(tmp_path / "mono.mcap", [depth_frame(t, np.full((4, 4), 8, np.uint8), "mono8")])
    assert set(failing(check_recording(wrong))) == {"depth encoding"}
    metres_as_mm = write_recording(tmp_path / "units.mcap", [depth_frame(t, np.full((4, 4), 1, np.uint16), "16UC1")])
    assert "outside" in failing(check_recording(metres_as_mm))["depth range"]
    empty = write_recording(tmp_path / "empty.mcap", [depth_frame(t, np.zeros((4, 4), np.uint16), "16UC1")])
    assert "no valid pixel" in failing(check_recording(empty))["depth range"]


def test_header_stamps_and_log_time_order(tmp_path: Path) -> None:
    t = T0 + FRAME_NS
    stamps_backwards = write_recording(tmp_path / "stamps.mcap", [
        ("/arm/ee_pose", t, m.pose_stamped(t + 5, "world", (0, 0, 0), (1, 0, 0, 0))),
        ("/arm/ee_pose", t + 1, m.pose_stamped(t, "world", (0, 0, 0), (1, 0, 0, 0))),
    ])
    assert set(failing(check_recording(stamps_backwards))) == {"header stamps"}
    time_backwards = write_recording(tmp_path / "order.mcap", [
        ("/arm/ee_pose", t + 1, m.pose_stamped(t + 1, "world", (0, 0, 0), (1, 0, 0, 0))),
        ("/arm/ee_pose", t, m.pose_stamped(t, "world", (0, 0, 0), (1, 0, 0, 0))),
    ])
    assert "1 times backwards" in failing(check_recording(time_backwards))["log time order"]


def test_unknown_type_fails_schemas(tmp_path: Path) -> None:
    failed = failing(check_recording(unknown_type_mcap(tmp_path / "unknown.mcap")))
    assert "/bar: unknown message type foo_msgs/msg/Bar" in failed["schemas"]


def test_not_a_bag_raises(tmp_path: Path) -> None:
    path = tmp_path / "junk.mcap"
    path.write_bytes(b"junk" * 10)
    with pytest.raises(InputError, match="wrong magic"):
        check_recording(path)
    with pytest.raises(InputError, match="wrong magic"):
        describe_bag(path)


def test_a_check_with_nothing_to_check_says_skipped(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from afford_data import cli

    items = [(topic, t, message) for topic, t, message in trial_messages(frames=3)
             if topic in ("/joint_states", "/tf_static")]
    bag = write_ros1(tmp_path / "arm.bag", items)  # an arm without a camera
    skipped = {c.name for c in check_recording(bag) if c.skipped}
    assert skipped == {"depth encoding", "depth range"}
    assert cli.main(["doctor", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "skip  depth range: no depth image to check" in out and "ok    depth range" not in out
    assert out.splitlines()[-1].endswith(" passed, 2 skipped, 0 failed")
    assert not {c.name for c in check_recording(write_ros1(tmp_path / "rgbd.bag", trial_messages(frames=3)))
                if c.skipped}
