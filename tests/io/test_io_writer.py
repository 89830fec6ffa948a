"""The recording writer: contract round trips, interoperability with rosbags and mcap, crash safety."""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from iohelpers import COLOR, DEPTH, T0, as_written, read_all, trial_messages, write_recording
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosHistory, QosReliability
from rosbags.rosbag2 import Reader as Rosbag2Reader

from afford_data import messages as m
from afford_data.reader import open_bag
from afford_data.writer import RecordingWriter, part_path

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
finite = st.floats(-1e6, 1e6, allow_nan=False)
times = st.integers(1, 2**31 * 10**9 - 1)  # int32 seconds
names = st.text(st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=12)


def round_trip(message: object, typename: str | None = None) -> tuple[str, object]:
    """Write one message at a fixed time and read it back: ``(typename on the reader, message)``."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "one.mcap"
        with RecordingWriter(path) as writer:
            writer.write("/x", message, T0, typename)
        with open_bag(path) as bag:
            [(topic, t, back)] = list(bag.messages())
            assert (topic, t) == ("/x", T0)
            return bag.topics["/x"], back


ENCODINGS = sorted(m.IMAGE_ENCODINGS)


@SETTINGS
@given(st.sampled_from(ENCODINGS), st.integers(1, 6), st.integers(1, 6), st.data())
def test_image_round_trip(encoding: str, height: int, width: int, data: st.DataObject) -> None:
    dtype, channels = m.IMAGE_ENCODINGS[encoding]
    shape = (height, width) if channels == 1 else (height, width, channels)
    pixels = data.draw(arrays(dtype, shape))
    typename, back = round_trip(m.image_from_array(pixels, encoding, T0, "cam"))
    assert typename == "sensor_msgs/msg/Image"
    assert back.encoding == encoding
    np.testing.assert_array_equal(m.array_from_image(back), pixels)


@SETTINGS
@given(times, names, st.integers(1, 4000), st.integers(1, 4000), finite, finite, finite, finite)
def test_camera_info_round_trip(t: int, frame: str, w: int, h: int, fx: float, fy: float, cx: float,
                                cy: float) -> None:
    message = m.camera_info(t, frame, w, h, fx, fy, cx, cy)
    _, back = round_trip(message)
    assert m.serialize(back) == m.serialize(message)
    np.testing.assert_array_equal(m.intrinsics(back), m.intrinsics(message))
    assert back.header.frame_id == frame and m.stamp_ns(back.header.stamp) == t


vectors = st.tuples(finite, finite, finite)
quaternions = st.tuples(finite, finite, finite, finite)


@SETTINGS
@given(times, names, vectors, quaternions)
def test_pose_stamped_round_trip(t: int, frame: str, position: tuple, quaternion: tuple) -> None:
    message = m.pose_stamped(t, frame, position, quaternion)
    _, back = round_trip(message)
    got_position, got_quaternion = m.pose_arrays(back.pose)
    np.testing.assert_array_equal(got_position, position)
    np.testing.assert_array_equal(got_quaternion, quaternion)
    assert m.stamp_ns(back.header.stamp) == t


@SETTINGS
@given(st.lists(st.tuples(times, names, names, vectors, quaternions), max_size=4))
def test_tf_message_round_trip(transforms: list) -> None:
    message = m.tf_message([m.transform_stamped(*args) for args in transforms])
    _, back = round_trip(message)
    assert m.serialize(back) == m.serialize(message)
    assert [t.child_frame_id for t in back.transforms] == [args[2] for args in transforms]


@SETTINGS
@given(times, st.lists(st.tuples(names, finite, finite, finite), max_size=5))
def test_joint_state_round_trip(t: int, joints: list) -> None:
    message = m.joint_state(t, [j[0] for j in joints], [j[1] for j in joints], [j[2] for j in joints],
                            [j[3] for j in joints])
    _, back = round_trip(message)
    assert list(back.name) == [j[0] for j in joints]
    np.testing.assert_array_equal(back.position, [j[1] for j in joints])
    np.testing.assert_array_equal(back.effort, [j[3] for j in joints])


@SETTINGS
@given(times, names, names, st.integers(0, 2**32 - 1), st.sampled_from(m.TRIAL_PHASES), names, names,
       st.integers(0, 2**64 - 1))
def test_trial_event_round_trip(t: int, protocol: str, session: str, index: int, phase: str, obj: str,
                                action: str, seed: int) -> None:
    message = m.trial_event(t, protocol=protocol, session=session, trial_index=index, phase=phase,
                            object_id=obj, action=action, seed=seed, parameters_json='{"offset": 1}')
    typename, back = round_trip(message)
    assert typename == "afford_msgs/msg/TrialEvent"
    assert (back.protocol, back.session, back.trial_index, back.phase, back.object_id, back.action, back.seed) == (
        protocol, session, index, phase, obj, action, seed)


@SETTINGS
@given(times, names, st.booleans(), finite, finite, finite, finite)
def test_project_types_round_trip(t: int, target: str, valid: bool, u: float, v: float, a: float, c: float) -> None:
    status = m.msg_class("afford_msgs/msg/TrackerStatus")(
        header=m.header(t, "cam"), target=target, valid=valid, center_u=u, center_v=v, axis_major=a,
        axis_minor=a / 2, angle=0.5, confidence=c)
    _, back = round_trip(status)
    assert m.serialize(back) == m.serialize(status)
    twist = m.msg_class("geometry_msgs/msg/Twist")(linear=m.msg_class("geometry_msgs/msg/Vector3")(x=u, y=v, z=a),
                                                   angular=m.msg_class("geometry_msgs/msg/Vector3")(x=0, y=0, z=c))
    state = m.msg_class("afford_msgs/msg/ObjectState")(header=m.header(t, "world"), object_id=target,
                                                        pose=m.pose((u, v, a), (1, 0, 0, 0)), twist=twist)
    _, back = round_trip(state)
    assert m.serialize(back) == m.serialize(state)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_trial_round_trip_every_compression(tmp_path: Path, compression: str) -> None:
    items = trial_messages()
    path = write_recording(tmp_path / "trial.mcap", items, compression=compression, chunk_size=2048)
    assert read_all(path) == as_written(items)
    with open(path, "rb") as stream:
        summary = make_reader(stream, validate_crcs=True).get_summary()
        assert summary is not None
        assert {c.compression for c in summary.chunk_indexes} == {"" if compression == "none" else compression}


def test_file_opens_in_anyreader_with_types_values_and_qos(tmp_path: Path) -> None:
    items = trial_messages(frames=5)
    path = write_recording(tmp_path / "trial.mcap", items)
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types[COLOR] == "sensor_msgs/msg/Image"
        assert types["/tf_static"] == "tf2_msgs/msg/TFMessage"
        assert types["/afford/trial"] == "afford_msgs/msg/TrialEvent"
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert [(topic, t) for topic, t, _ in got] == [(topic, t) for topic, t, _ in as_written(items)]
    first_depth = next(msg for topic, _, msg in got if topic == DEPTH)
    np.testing.assert_array_equal(m.array_from_image(first_depth), m.array_from_image(items[3][2]))
    assert [q.durability for q in qos["/tf_static"]] == [QosDurability.TRANSIENT_LOCAL]
    assert qos["/tf_static"][0].depth == 1
    for topic, profiles in qos.items():
        assert len(profiles) == 1 and profiles[0].reliability == QosReliability.RELIABLE
        assert profiles[0].history == QosHistory.KEEP_LAST
        if topic != "/tf_static":
            assert profiles[0].durability == QosDurability.VOLATILE


def test_summary_is_what_ros2_bag_info_reads(tmp_path: Path) -> None:
    items = trial_messages(frames=5)
    path = write_recording(tmp_path / "trial.mcap", items, metadata={"session": {"protocol": "ridge2009"}})
    with open(path, "rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        metadata = {record.name: record.metadata for record in reader.iter_metadata()}
        assert sum(1 for _ in reader.iter_messages()) == len(items)
    assert header.profile == "ros2"
    assert summary.statistics.message_count == len(items)
    assert summary.statistics.message_start_time == T0
    assert summary.chunk_indexes and all(index.message_index_offsets for index in summary.chunk_indexes)
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert all(s.name.count("/msg/") == 1 for s in summary.schemas.values())
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
    assert metadata == {"session": {"protocol": "ridge2009"}}
    with open(path, "rb") as stream:  # chunk, data-section and summary CRCs
        assert sum(1 for _ in StreamReader(stream, validate_crcs=True).records) > len(items)
    with Rosbag2Reader(path) as bag:  # the rosbag2 storage view `ros2 bag info` gives
        assert bag.message_count == len(items)
        assert bag.duration == items[-1][1] - T0 + 1
        assert bag.topics[COLOR].msgcount == 5


def test_part_file_renamed_only_on_clean_close(tmp_path: Path) -> None:
    path = tmp_path / "trial.mcap"
    with RecordingWriter(path) as writer:
        writer.write("/afford/trial", trial_messages(frames=0)[1][2], T0)
        assert part_path(path).exists() and not path.exists()
    assert path.exists() and not part_path(path).exists()


def test_exception_leaves_a_sound_part_file(tmp_path: Path) -> None:
    path = tmp_path / "trial.mcap"
    items = trial_messages(frames=3)
    with pytest.raises(RuntimeError, match="simulator died"), RecordingWriter(path) as writer:
        for topic, t, message in items:
            writer.write(topic, message, t)
        raise RuntimeError("simulator died")
    assert not path.exists()
    with open_bag(part_path(path)) as bag:
        assert bag.report.complete
    assert read_all(part_path(path)) == as_written(items)


def test_open_chunk_is_flushed_every_second_of_log_time(tmp_path: Path) -> None:
    path = tmp_path / "trial.mcap"
    items = trial_messages(frames=90)  # 3 s at 30 Hz
    writer = RecordingWriter(path, chunk_size=1 << 30)  # only the time rule ends chunks
    for topic, t, message in items:
        writer.write(topic, message, t)
    on_disk = read_all(part_path(path))
    last = items[-1][1]
    assert {item for item in as_written(items) if item[1] <= last - 1_000_000_000} <= set(on_disk)
    writer.close()


def test_metadata_and_writer_errors(tmp_path: Path) -> None:
    with RecordingWriter(tmp_path / "a.mcap", metadata={"session": {"seed": "1"}}) as writer:
        writer.add_metadata("trial", {"object": "ball"})
        with pytest.raises(TypeError, match="str to str"):
            writer.add_metadata("bad", {"seed": 1})  # type: ignore[dict-item]
        with pytest.raises(ValueError, match="absolute"):
            writer.write("camera", m.header(T0, ""), T0)
        writer.write("/h", m.header(T0, ""), T0)
        with pytest.raises(ValueError, match="carries std_msgs/msg/Header"):
            writer.write("/h", m.stamp(T0), T0)
        with pytest.raises(ValueError, match="positive"):
            writer.write("/h", m.header(T0, ""), 0)
    with open_bag(tmp_path / "a.mcap") as bag:
        assert bag.metadata == [("session", {"seed": "1"}), ("trial", {"object": "ball"})]
    with pytest.raises(ValueError, match="compression"):
        RecordingWriter(tmp_path / "b.mcap", compression="gzip")  # type: ignore[arg-type]


SIGNAL_SCRIPT = textwrap.dedent("""
    import os, signal, sys
    from afford_data import messages as m
    from afford_data.writer import RecordingWriter, finish_on_signals
    path, signame = sys.argv[1], sys.argv[2]
    with RecordingWriter(path) as writer, finish_on_signals(writer):
        for i in range(1000):
            t = 1_700_000_000_000_000_000 + i * 10_000_000
            writer.write("/h", m.header(t, "f"), t)
            if i == 500:
                os.kill(os.getpid(), getattr(signal, signame))
    print("not reached")
""")


@pytest.mark.parametrize(("signame", "code"), [("SIGTERM", 128 + signal.SIGTERM), ("SIGINT", -signal.SIGINT)])
def test_signal_finishes_the_part_file(tmp_path: Path, signame: str, code: int) -> None:
    path = tmp_path / "trial.mcap"
    done = subprocess.run([sys.executable, "-c", SIGNAL_SCRIPT, str(path), signame], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == code, done.stderr
    assert "not reached" not in done.stdout
    assert not path.exists()
    with open_bag(part_path(path)) as bag:
        assert bag.report.complete, bag.report
        assert bag.message_counts == {"/h": 501}


BUSY_SCRIPT = textwrap.dedent("""
    import sys
    import numpy as np
    from afford_data import messages as m
    from afford_data.writer import RecordingWriter, finish_on_signals
    frame = np.zeros((480, 640, 3), np.uint8)
    with RecordingWriter(sys.argv[1], compression="lz4") as writer, finish_on_signals(writer):
        for i in range(100_000):
            t = 1_700_000_000_000_000_000 + i * 33_333_333
            writer.write("/camera/color/image_raw", m.image_from_array(frame, "rgb8", t, "cam"), t)
            if i == 3:
                print("writing", flush=True)
""")


def test_signal_during_a_write_is_handled_after_it(tmp_path: Path) -> None:
    path = tmp_path / "trial.mcap"
    process = subprocess.Popen([sys.executable, "-c", BUSY_SCRIPT, str(path)], stdout=subprocess.PIPE, text=True)
    assert process.stdout is not None and process.stdout.readline() == "writing\n"
    time.sleep(0.3)
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=60) == 128 + signal.SIGTERM
    with open_bag(part_path(path)) as bag:
        assert bag.report.complete, bag.report
        assert bag.message_counts[COLOR] > 4


def test_a_second_writer_on_the_same_path_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "trial.mcap"
    items = trial_messages(frames=3)
    with RecordingWriter(path) as first:
        with pytest.raises(FileExistsError, match="another writer has it open"):
            RecordingWriter(path)
        for topic, t, message in items:
            first.write(topic, message, t)
    assert read_all(path) == as_written(items)  # the refused writer truncated nothing


def test_a_leftover_part_file_is_never_truncated(tmp_path: Path) -> None:
    path = tmp_path / "trial.mcap"
    part_path(path).write_bytes(b"salvage me")
    with pytest.raises(FileExistsError):
        RecordingWriter(path)
    assert part_path(path).read_bytes() == b"salvage me"


ANY_WRITER_SCRIPT = textwrap.dedent("""
    import os, signal, sys
    from afford_data import messages as m
    from afford_data.writer import RecordingWriter, finish_on_signals
    with finish_on_signals():
        with RecordingWriter(sys.argv[1]) as writer:  # opened inside: found among the open writers
            for i in range(1000):
                t = 1_700_000_000_000_000_000 + i * 10_000_000
                writer.write("/h", m.header(t, "f"), t)
                if i == 300:
                    os.kill(os.getpid(), signal.SIGTERM)
    print("not reached")
""")


def test_signal_finishes_every_open_writer(tmp_path: Path) -> None:
    path = tmp_path / "trial.mcap"
    done = subprocess.run([sys.executable, "-c", ANY_WRITER_SCRIPT, str(path)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    assert "not reached" not in done.stdout
    with open_bag(part_path(path)) as bag:
        assert bag.report.complete, bag.report
        assert bag.message_counts == {"/h": 301}
