"""Round trips of every message helper through CDR, and the image helpers' zero-copy behaviour."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from afford_data import messages
from afford_data.messages import MessageError

TIMES = st.integers(min_value=1, max_value=(2**31 - 1) * messages.NANOSECONDS)  # Time.sec is int32
FRAMES = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_/", min_size=0, max_size=20)
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _cdr_round_trip(message):
    return messages.deserialize(messages.serialize(message), message.__msgtype__)


@pytest.mark.parametrize("encoding", list(messages.IMAGE_ENCODINGS))
@given(data=st.data())
@settings(max_examples=25, deadline=None)
def test_image_round_trip(encoding: str, data: st.DataObject) -> None:
    dtype, channels = messages.IMAGE_ENCODINGS[encoding]
    height = data.draw(st.integers(1, 12))
    width = data.draw(st.integers(1, 12))
    shape = (height, width) if channels == 1 else (height, width, channels)
    elements = st.floats(allow_nan=False, allow_infinity=False, width=32) if dtype.kind == "f" else None
    array = data.draw(hnp.arrays(dtype, shape, elements=elements))
    time_ns = data.draw(TIMES)
    message = messages.image_from_array(array, encoding, time_ns, "camera_optical")
    decoded = _cdr_round_trip(message)
    assert decoded.encoding == encoding
    assert messages.stamp_ns(decoded.header.stamp) == time_ns
    np.testing.assert_array_equal(messages.array_from_image(decoded), array)


def test_image_shares_memory_with_the_array() -> None:
    depth = np.arange(12, dtype=np.uint16).reshape(3, 4)
    message = messages.image_from_array(depth, "16UC1", 5, "depth")
    assert np.shares_memory(message.data, depth)
    assert np.shares_memory(messages.array_from_image(message), depth)


def test_image_with_padded_rows_decodes() -> None:
    image = messages.msg_class("sensor_msgs/msg/Image")(
        header=messages.header(1, "f"), height=2, width=2, encoding="mono8", is_bigendian=0, step=4,
        data=np.array([1, 2, 0, 0, 3, 4, 0, 0], dtype=np.uint8))
    np.testing.assert_array_equal(messages.array_from_image(image), [[1, 2], [3, 4]])


def test_image_errors_name_the_problem() -> None:
    with pytest.raises(MessageError, match="unsupported image encoding 'yuv422'"):
        messages.image_from_array(np.zeros((2, 2), np.uint8), "yuv422", 1, "f")
    with pytest.raises(MessageError, match="needs dtype uint16"):
        messages.image_from_array(np.zeros((2, 2), np.uint8), "16UC1", 1, "f")
    short = messages.image_from_array(np.zeros((2, 2), np.uint8), "mono8", 1, "f")
    short.data = short.data[:3]
    with pytest.raises(MessageError, match="too short"):
        messages.array_from_image(short)


@given(metres=hnp.arrays(np.float32, (4, 5), elements=st.floats(0.0, 60.0, width=32)))
def test_depth_16uc1_mm_round_trip(metres: np.ndarray) -> None:
    mm = messages.metres_to_depth_mm(metres)
    decoded = messages.depth_to_metres(messages.image_from_array(mm, "16UC1", 1, "d"))
    valid = mm > 0
    assert np.all(np.isnan(decoded[~valid]))
    np.testing.assert_allclose(decoded[valid], metres[valid], atol=0.0005 + 1e-6)


def test_depth_32fc1_marks_invalid_as_nan() -> None:
    metres = np.array([[1.5, 0.0], [np.inf, -1.0]], dtype=np.float32)
    decoded = messages.depth_to_metres(messages.image_from_array(metres, "32FC1", 1, "d"))
    assert decoded[0, 0] == pytest.approx(1.5)
    assert np.isnan(decoded[0, 1]) and np.isnan(decoded[1, 0]) and np.isnan(decoded[1, 1])
    with pytest.raises(MessageError, match="not a depth encoding"):
        messages.depth_to_metres(messages.image_from_array(np.zeros((1, 1), np.uint8), "mono8", 1, "d"))


@given(time_ns=TIMES, frame=FRAMES, width=st.integers(1, 4096), height=st.integers(1, 4096),
       fx=st.floats(1, 5000), fy=st.floats(1, 5000), cx=st.floats(0, 4096), cy=st.floats(0, 4096))
def test_camera_info_round_trip(time_ns, frame, width, height, fx, fy, cx, cy) -> None:
    decoded = _cdr_round_trip(messages.camera_info(time_ns, frame, width, height, fx, fy, cx, cy))
    assert (decoded.width, decoded.height, decoded.header.frame_id) == (width, height, frame)
    np.testing.assert_allclose(messages.intrinsics(decoded), [[fx, 0, cx], [0, fy, cy], [0, 0, 1]])


QUATERNIONS = hnp.arrays(np.float64, 4, elements=st.floats(-1, 1)).filter(lambda q: np.linalg.norm(q) > 0.1)
VECTORS = hnp.arrays(np.float64, 3, elements=st.floats(-100, 100))


@given(time_ns=TIMES, frame=FRAMES, position=VECTORS, quaternion=QUATERNIONS)
def test_pose_stamped_round_trip(time_ns, frame, position, quaternion) -> None:
    quaternion = quaternion / np.linalg.norm(quaternion)
    decoded = _cdr_round_trip(messages.pose_stamped(time_ns, frame, position, quaternion))
    got_position, got_quaternion = messages.pose_arrays(decoded.pose)
    np.testing.assert_array_equal(got_position, position)
    np.testing.assert_array_equal(got_quaternion, quaternion)
    assert messages.stamp_ns(decoded.header.stamp) == time_ns


@given(time_ns=TIMES, children=st.lists(FRAMES, min_size=0, max_size=4), translation=VECTORS,
       quaternion=QUATERNIONS)
def test_tf_message_round_trip(time_ns, children, translation, quaternion) -> None:
    transforms = [messages.transform_stamped(time_ns, "world", c, translation, quaternion) for c in children]
    decoded = _cdr_round_trip(messages.tf_message(transforms))
    assert [t.child_frame_id for t in decoded.transforms] == children
    for t in decoded.transforms:
        assert t.header.frame_id == "world"
        assert (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z) == tuple(translation)
        assert t.transform.rotation.w == quaternion[0]


@given(time_ns=TIMES, positions=st.lists(FINITE, min_size=0, max_size=8))
def test_joint_state_round_trip(time_ns, positions) -> None:
    names = [f"joint_{i}" for i in range(len(positions))]
    decoded = _cdr_round_trip(messages.joint_state(time_ns, names, positions, positions))
    assert list(decoded.name) == names
    np.testing.assert_array_equal(decoded.position, positions)
    np.testing.assert_array_equal(decoded.velocity, positions)


@given(time_ns=TIMES, phase=st.sampled_from(messages.TRIAL_PHASES), index=st.integers(0, 2**32 - 1),
       seed=st.integers(0, 2**64 - 1), text=st.text(max_size=30))
def test_trial_event_round_trip(time_ns, phase, index, seed, text) -> None:
    event = messages.trial_event(time_ns, protocol="ridge2009", session=text, trial_index=index, phase=phase,
                                 object_id="book", action="push", seed=seed, parameters_json='{"a": 1}')
    decoded = _cdr_round_trip(event)
    assert (decoded.phase, decoded.trial_index, decoded.seed, decoded.session) == (phase, index, seed, text)
    assert decoded.__msgtype__ == "afford_msgs/msg/TrialEvent"


def test_project_types_are_embedded_as_ros2_text() -> None:
    text = messages.msgdef("afford_msgs/msg/TrialEvent")
    assert text.startswith("std_msgs/Header header")
    assert "MSG: std_msgs/Header" in text
    assert set(messages.project_msg_definitions()) == {
        "afford_msgs/msg/TrialEvent", "afford_msgs/msg/TrackerStatus", "afford_msgs/msg/ObjectState"}


def test_unknown_type_is_a_clear_error() -> None:
    with pytest.raises(MessageError, match="unknown message type 'nope/msg/Nope'"):
        messages.msg_class("nope/msg/Nope")
