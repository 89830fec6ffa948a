"""The message contract: one typestore with ROS 2 standard types and the project's ``afford_msgs`` types.

The project types are defined once as ``.msg`` text in ``afford_data/msg`` and registered here, so every
writer embeds the same definitions and every reader decodes them. The helpers build and decode the
standard messages the recordings carry; image helpers share memory with numpy where the layout allows.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

AFFORD_PACKAGE = "afford_msgs"
NANOSECONDS = 1_000_000_000

# Image encodings the helpers handle: encoding -> (dtype, channels).
IMAGE_ENCODINGS: dict[str, tuple[np.dtype, int]] = {
    "rgb8": (np.dtype(np.uint8), 3),
    "bgr8": (np.dtype(np.uint8), 3),
    "mono8": (np.dtype(np.uint8), 1),
    "mono16": (np.dtype(np.uint16), 1),
    "16UC1": (np.dtype(np.uint16), 1),
    "32FC1": (np.dtype(np.float32), 1),
}
DEPTH_ENCODINGS = ("16UC1", "32FC1")
IMAGE_CODECS = ("raw", "png", "jpeg")
"""How a camera image may be stored: ``sensor_msgs/Image`` (raw) or ``sensor_msgs/CompressedImage``."""
JPEG_QUALITY = 90
PNG_COMPRESSION = 1
"""zlib level of PNG images: the fastest; the chunks' zstd compresses little further either way."""


class MessageError(ValueError):
    """A message that does not fit the contract (unknown encoding, wrong size)."""


def project_msg_definitions() -> dict[str, str]:
    """The ``afford_msgs`` message definitions, ``{"afford_msgs/msg/Name": text}``."""
    folder = resources.files("afford_data") / "msg"
    return {
        f"{AFFORD_PACKAGE}/msg/{entry.name.removesuffix('.msg')}": entry.read_text()
        for entry in sorted(folder.iterdir(), key=lambda e: e.name)
        if entry.name.endswith(".msg")
    }


@cache
def typestore() -> Typestore:
    """The ROS 2 Humble typestore with the project's types registered (built once per process)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in project_msg_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def msg_class(typename: str) -> type:
    """The dataclass of a message type, e.g. ``msg_class("sensor_msgs/msg/Image")``."""
    try:
        return typestore().types[typename]
    except KeyError:
        raise MessageError(f"unknown message type {typename!r}") from None


def msgdef(typename: str) -> str:
    """The ROS 2 ``.msg`` schema text (with dependencies) that MCAP embeds for ``typename``."""
    text, _ = typestore().generate_msgdef(typename, ros_version=2)
    return text


def serialize(message: Any, typename: str | None = None) -> bytes:
    """CDR bytes of a message (its type taken from the message when not given)."""
    return bytes(typestore().serialize_cdr(message, typename or message.__msgtype__))


def deserialize(data: bytes | memoryview, typename: str) -> Any:
    """Decode CDR bytes into a message dataclass."""
    return typestore().deserialize_cdr(data, typename)


# --- header and time ---------------------------------------------------------------------------------


def stamp(time_ns: int) -> Any:
    """A ``builtin_interfaces/msg/Time`` from integer nanoseconds."""
    sec, nanosec = divmod(int(time_ns), NANOSECONDS)
    return msg_class("builtin_interfaces/msg/Time")(sec=sec, nanosec=nanosec)


def stamp_ns(time_msg: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/msg/Time``."""
    return int(time_msg.sec) * NANOSECONDS + int(time_msg.nanosec)


def header(time_ns: int, frame_id: str) -> Any:
    """A ``std_msgs/msg/Header`` stamped at ``time_ns`` in ``frame_id``."""
    return msg_class("std_msgs/msg/Header")(stamp=stamp(time_ns), frame_id=frame_id)


# --- images ------------------------------------------------------------------------------------------


def image_from_array(array: np.ndarray, encoding: str, time_ns: int, frame_id: str) -> Any:
    """A ``sensor_msgs/msg/Image`` whose data is a flat byte view of ``array`` (no copy if contiguous).

    Depth is ``16UC1`` in millimetres (0 = no return) or ``32FC1`` in metres.
    """
    dtype, channels = _encoding(encoding)
    if array.dtype != dtype:
        raise MessageError(f"encoding {encoding} needs dtype {dtype}, got {array.dtype}")
    if array.ndim == 3 and channels == 1 and array.shape[2] == 1:
        array = array[:, :, 0]
    expected_ndim = 2 if channels == 1 else 3
    if array.ndim != expected_ndim or (channels > 1 and array.shape[2] != channels):
        raise MessageError(f"encoding {encoding} needs shape (H, W{'' if channels == 1 else f', {channels}'})"
                           f", got {array.shape}")
    array = np.ascontiguousarray(array)
    height, width = array.shape[:2]
    return msg_class("sensor_msgs/msg/Image")(
        header=header(time_ns, frame_id),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=0,
        step=width * channels * dtype.itemsize,
        data=array.reshape(-1).view(np.uint8),
    )


def image_message(array: np.ndarray, encoding: str, time_ns: int, frame_id: str, codec: str = "raw") -> Any:
    """An ``Image`` of ``array`` (``codec`` raw), or a ``CompressedImage`` of it as PNG (lossless) or JPEG
    (quality :data:`JPEG_QUALITY`), whose ``format`` says both as ``image_transport`` does
    (``"rgb8; jpeg compressed bgr8"``). Compressed images must be 8-bit colour or intensity."""
    if codec == "raw":
        return image_from_array(array, encoding, time_ns, frame_id)
    if codec not in IMAGE_CODECS:
        raise MessageError(f"image codec must be one of {', '.join(IMAGE_CODECS)}, got {codec!r}")
    if encoding not in ("rgb8", "mono8") or array.dtype != np.uint8:
        raise MessageError(f"only rgb8 and mono8 images are compressed, not {encoding} ({array.dtype})")
    import cv2  # only compressing processes pay for it

    pixels = cv2.cvtColor(array, cv2.COLOR_RGB2BGR) if encoding == "rgb8" else array
    stored = "bgr8" if encoding == "rgb8" else "mono8"
    options = ([cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY] if codec == "jpeg"
               else [cv2.IMWRITE_PNG_COMPRESSION, PNG_COMPRESSION])
    ok, data = cv2.imencode(".jpg" if codec == "jpeg" else ".png", pixels, options)
    if not ok:
        raise MessageError(f"{codec} encoding of a {array.shape} {encoding} image failed")
    return msg_class("sensor_msgs/msg/CompressedImage")(header=header(time_ns, frame_id),
                                                        format=f"{encoding}; {codec} compressed {stored}",
                                                        data=data.reshape(-1))


def array_from_image(message: Any) -> np.ndarray:
    """A numpy view of an ``Image``'s pixels: (H, W) for one channel, (H, W, C) otherwise."""
    dtype, channels = _encoding(message.encoding)
    height, width, step = int(message.height), int(message.width), int(message.step)
    data = np.asarray(message.data, dtype=np.uint8)
    row_bytes = width * channels * dtype.itemsize
    if step < row_bytes or data.size < step * height:
        raise MessageError(f"image data of {data.size} bytes too short for {width}x{height} "
                           f"{message.encoding} with step {step}")
    rows = data[: step * height].reshape(height, step)[:, :row_bytes]
    if not rows.flags.c_contiguous:
        rows = np.ascontiguousarray(rows)
    byteorder = ">" if message.is_bigendian else "<"
    pixels = rows.reshape(-1).view(dtype.newbyteorder(byteorder) if dtype.itemsize > 1 else dtype)
    shape = (height, width) if channels == 1 else (height, width, channels)
    return pixels.reshape(shape)


def depth_to_metres(message: Any) -> np.ndarray:
    """Depth in metres as float32 (NaN where there is no return) from a 16UC1 or 32FC1 image."""
    depth = array_from_image(message)
    if message.encoding == "16UC1":
        metres = depth.astype(np.float32) / 1000.0
        metres[depth == 0] = np.nan
        return metres
    if message.encoding == "32FC1":
        metres = depth.astype(np.float32, copy=True)
        metres[~np.isfinite(metres) | (metres <= 0)] = np.nan
        return metres
    raise MessageError(f"{message.encoding} is not a depth encoding; expected one of {DEPTH_ENCODINGS}")


def metres_to_depth_mm(metres: np.ndarray) -> np.ndarray:
    """16UC1 millimetres from metres (NaN, non-positive and out-of-range values become 0 = no return)."""
    mm = np.nan_to_num(np.asarray(metres, dtype=np.float64) * 1000.0, nan=0.0, posinf=0.0, neginf=0.0)
    mm = np.rint(mm)
    mm[(mm <= 0) | (mm > np.iinfo(np.uint16).max)] = 0
    return mm.astype(np.uint16)


def _encoding(encoding: str) -> tuple[np.dtype, int]:
    try:
        return IMAGE_ENCODINGS[encoding]
    except KeyError:
        raise MessageError(f"unsupported image encoding {encoding!r}; "
                           f"supported: {', '.join(IMAGE_ENCODINGS)}") from None


# --- geometry, camera, joints ------------------------------------------------------------------------


def pose(position: np.ndarray | tuple, quaternion_wxyz: np.ndarray | tuple) -> Any:
    """A ``geometry_msgs/msg/Pose``; the quaternion is given (w, x, y, z) as SAPIEN uses."""
    px, py, pz = (float(v) for v in position)
    qw, qx, qy, qz = (float(v) for v in quaternion_wxyz)
    return msg_class("geometry_msgs/msg/Pose")(
        position=msg_class("geometry_msgs/msg/Point")(x=px, y=py, z=pz),
        orientation=msg_class("geometry_msgs/msg/Quaternion")(x=qx, y=qy, z=qz, w=qw),
    )


def pose_arrays(pose_msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """(position xyz, quaternion wxyz) of a ``Pose`` as float64 arrays."""
    p, q = pose_msg.position, pose_msg.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.w, q.x, q.y, q.z])


def pose_stamped(time_ns: int, frame_id: str, position: Any, quaternion_wxyz: Any) -> Any:
    """A ``geometry_msgs/msg/PoseStamped``."""
    return msg_class("geometry_msgs/msg/PoseStamped")(
        header=header(time_ns, frame_id), pose=pose(position, quaternion_wxyz)
    )


def transform_stamped(time_ns: int, parent: str, child: str, translation: Any, quaternion_wxyz: Any) -> Any:
    """A ``geometry_msgs/msg/TransformStamped`` from ``parent`` to ``child``."""
    tx, ty, tz = (float(v) for v in translation)
    qw, qx, qy, qz = (float(v) for v in quaternion_wxyz)
    transform = msg_class("geometry_msgs/msg/Transform")(
        translation=msg_class("geometry_msgs/msg/Vector3")(x=tx, y=ty, z=tz),
        rotation=msg_class("geometry_msgs/msg/Quaternion")(x=qx, y=qy, z=qz, w=qw),
    )
    return msg_class("geometry_msgs/msg/TransformStamped")(
        header=header(time_ns, parent), child_frame_id=child, transform=transform
    )


def tf_message(transforms: list[Any]) -> Any:
    """A ``tf2_msgs/msg/TFMessage`` holding ``transforms``."""
    return msg_class("tf2_msgs/msg/TFMessage")(transforms=list(transforms))


def camera_info(time_ns: int, frame_id: str, width: int, height: int, fx: float, fy: float,
                cx: float, cy: float) -> Any:
    """A ``sensor_msgs/msg/CameraInfo`` for an undistorted pinhole camera (plumb_bob, zero distortion)."""
    k = np.array([fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0])
    p = np.array([fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    roi = msg_class("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0,
                                                         do_rectify=False)
    return msg_class("sensor_msgs/msg/CameraInfo")(
        header=header(time_ns, frame_id), height=height, width=width, distortion_model="plumb_bob",
        d=np.zeros(5), k=k, r=np.eye(3).reshape(-1), p=p, binning_x=0, binning_y=0, roi=roi,
    )


def intrinsics(info: Any) -> np.ndarray:
    """The 3×3 camera matrix of a ``CameraInfo``."""
    return np.asarray(info.k, dtype=np.float64).reshape(3, 3)


def joint_state(time_ns: int, names: list[str], positions: Any, velocities: Any = (),
                efforts: Any = ()) -> Any:
    """A ``sensor_msgs/msg/JointState``."""
    return msg_class("sensor_msgs/msg/JointState")(
        header=header(time_ns, ""), name=list(names),
        position=np.asarray(positions, dtype=np.float64),
        velocity=np.asarray(velocities, dtype=np.float64),
        effort=np.asarray(efforts, dtype=np.float64),
    )


def trial_event(time_ns: int, *, protocol: str, session: str, trial_index: int, phase: str,
                object_id: str = "", action: str = "", seed: int = 0, parameters_json: str = "{}") -> Any:
    """An ``afford_msgs/msg/TrialEvent`` for ``/afford/trial``."""
    return msg_class(f"{AFFORD_PACKAGE}/msg/TrialEvent")(
        header=header(time_ns, ""), protocol=protocol, session=session, trial_index=int(trial_index),
        phase=phase, object_id=object_id, action=action, seed=int(seed), parameters_json=parameters_json,
    )


TRIAL_PHASES = ("trial_start", "tool_view", "pre_capture", "action_start", "action_end", "post_capture", "trial_end")
