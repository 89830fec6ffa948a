"""mar2015 converter: each recorded trial (one tool-pose, eleven pulls) becomes one row of 75 tool features
and an 11-value affordance vector.

Tool features (section II-B): the tooltip and the hand centre, known from the kinematics, are projected into
the tool-view image; the tool blob is segmented seeded at the tooltip's pixel, turned so that the
hand-to-tooltip direction points up, cut to the part from the tooltip to 3/4 of the way to the hand, and
described by the 75 contour features (:mod:`converters.contour_features`).

Effects (section II-C, spec §6.1): for each pull, the cube is found by its colour in the eye images before
and after it, each blob centre is projected through the camera model onto the horizontal plane through the
cube's centre (its size is known), and the effect is the planar distance between the two positions (m).

Topics read (the mar2015 table of docs/INTERNAL-API.md; ``/groundtruth/…`` never): ``/afford/trial``,
``/tf_static``, ``/tf``, ``/camera/left/image_raw``, ``/camera/left/camera_info``, ``/hand/pose``,
``/tool/tooltip``. Images are told apart by the phase of the latest ``/afford/trial`` event at or before
them: ``tool_view``, or ``pre_capture``/``post_capture`` of pull ``pull`` (from the event's parameters;
counted in order where absent) at ``offset_m``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from afford_data import messages
from afford_data.reader import Bag, image_pixels
from afford_data.schemas import MAR2015
from converters import pipeline
from converters.contour_features import (
    FEATURE_NAMES,
    ContourFeatureConfig,
    contour_features,
    segment_tool,
    tool_end_mask,
)
from converters.mar2015_cube import CubeNotFound, CubeTemplate, blob_centre, cube_mask, table_position
from converters.mar2015_frames import TransformBuffer
from converters.perception.geometry import FrameError, apply, pose_matrix, project

PROTOCOL = "mar2015"
VERSION = "1"
TRIAL = "/afford/trial"
TF_STATIC = "/tf_static"
TF = "/tf"
IMAGE = "/camera/left/image_raw"
INFO = "/camera/left/camera_info"
HAND = "/hand/pose"
TOOLTIP = "/tool/tooltip"
TFS, POSE = ("tf2_msgs/msg/TFMessage",), ("geometry_msgs/msg/PoseStamped",)
TOPICS = {TRIAL: ("afford_msgs/msg/TrialEvent",), TF_STATIC: TFS, TF: TFS,
          IMAGE: ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"), INFO: ("sensor_msgs/msg/CameraInfo",),
          HAND: POSE, TOOLTIP: POSE}
"""The topics read and the message types each may carry (the first is the recorder's)."""
REQUIRED_TOPICS = tuple(TOPICS)
GROUNDTRUTH_TOPICS = {"/groundtruth/cube": "afford_msgs/msg/ObjectState",
                      "/groundtruth/camera/left/mask": "sensor_msgs/msg/Image"}
"""Simulator truth the recorder writes beside them, for the tests; never read here."""
TABLE_FRAME = "table"
DEFAULT_FRAME = "camera_left_optical"
"""The eye's optical frame, assumed when an image's header names none."""
OFFSETS_CM = tuple(range(-5, 6))
CAPTURE_PHASES = ("tool_view", "pre_capture", "post_capture")
EFFECT_COLUMNS = MAR2015.view_columns("effect")


@dataclass(frozen=True)
class Params:
    """Every tuning parameter of the conversion (part of the row cache key and the provenance)."""

    keep_fraction: float = 0.75
    tolerance: float = 12.0
    background_distance: float = 40.0
    search_radius: int = 8
    features: ContourFeatureConfig = field(default_factory=ContourFeatureConfig)
    cube: CubeTemplate = field(default_factory=CubeTemplate)
    cube_size_m: float = 0.035
    """The cube's edge when a trial's parameters do not state it."""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return asdict(self)


PARAMS = Params()


def convert(inputs: list[Path], out: Path, *, topic_map: Path | None = None, workers: int = 1,
            executor: str = "local", address: str | None = None,
            allow_failures: bool = False, force: bool = False) -> pipeline.ConversionSummary:
    """Convert mar2015 recordings or bags into the feature table ``out``.

    Returns a :class:`converters.pipeline.ConversionSummary` whose ``exit_code`` is 1 when a trial failed
    (0 with ``allow_failures``); raises :class:`converters.pipeline.ConversionFailed` (exit 2) when no
    trial converts, and InputError for unreadable inputs or topic maps, or an existing ``out`` made from
    other inputs (unless ``force``).
    """
    return pipeline.run(CONVERTER, inputs, out, topic_map=topic_map, workers=workers, executor=executor,
                        address=address, allow_failures=allow_failures, force=force)


@dataclass(frozen=True)
class Capture:
    """One eye image with what is needed to measure in it."""

    log_time: int
    pixels: np.ndarray
    frame: str


@dataclass(frozen=True)
class ToolView:
    """The tool view as measured: the blob, and the tooltip and hand pixels it was cut by."""

    mask: np.ndarray
    tooltip_px: np.ndarray
    hand_px: np.ndarray
    features: np.ndarray


@dataclass(frozen=True)
class TrialAnalysis:
    """Everything measured on one trial: the row, and the intermediate results tests compare with truth."""

    row: dict[str, Any]
    tool: ToolView
    cube_before: np.ndarray
    """(11, 2) table-frame cube position before each pull (offsets −5 … +5 cm)."""
    cube_after: np.ndarray
    """(11, 2) table-frame cube position after each pull."""


def convert_trial(bag: Bag, window: pipeline.TrialWindow) -> dict[str, Any]:
    """The row of one trial; raises :class:`converters.pipeline.TrialError` with the reason it cannot."""
    return analyse_trial(bag, window).row


def analyse_trial(bag: Bag, window: pipeline.TrialWindow, params: Params = PARAMS) -> TrialAnalysis:
    """Gather one trial's messages and measure its tool features and effects (see :func:`convert_trial`)."""
    frames = TransformBuffer()
    for _, _, message in bag.messages([TF_STATIC]):
        frames.add_static(message)
    events: list[tuple[int, Any]] = []
    captures: list[Capture] = []
    poses: dict[str, list[tuple[int, Any]]] = {HAND: [], TOOLTIP: []}
    info = None
    for topic, log_time, message in bag.messages([TRIAL, TF, IMAGE, INFO, HAND, TOOLTIP], window.start_ns,
                                                 window.end_ns):
        if topic == TRIAL:
            events.append((log_time, message))
        elif topic == TF:
            frames.add(log_time, message)
        elif topic == IMAGE:
            captures.append(Capture(log_time, image_pixels(message, topic, log_time),
                                    message.header.frame_id.lstrip("/") or DEFAULT_FRAME))
        elif topic == INFO:
            info = info or message
        else:
            poses[topic].append((log_time, message))
    start = _start_event(events)
    if info is None:
        raise pipeline.TrialError(f"no {INFO} in the trial")
    camera = messages.intrinsics(info)
    roles = _roles(events, captures)
    tool = _tool_view(roles, poses, frames, camera, params)
    trial_parameters = _parameters(start)
    size = float(trial_parameters.get("cube", {}).get("size", params.cube_size_m))
    before, after = _cube_positions(roles, frames, camera, size, params)
    effects = np.hypot(*(after - before).T)
    tool_name = trial_parameters.get("tool", "")
    pose = trial_parameters.get("pose", "")
    row: dict[str, Any] = {
        "sample_id": f"{start.session}/{int(start.trial_index):05d}",
        "protocol": PROTOCOL,
        "session": start.session,
        "trial_index": int(start.trial_index),
        "tool": tool_name,
        "pose": pose,
        "tool_pose": trial_parameters.get("tool_pose", f"{tool_name}/{pose}"),
        "seed": int(start.seed),
    }
    row.update({f"tool_{name}": float(value) for name, value in zip(FEATURE_NAMES, tool.features, strict=True)})
    row.update({column: float(value) for column, value in zip(EFFECT_COLUMNS, effects, strict=True)})
    return TrialAnalysis(row=row, tool=tool, cube_before=before, cube_after=after)


CONVERTER = pipeline.Converter(
    protocol=PROTOCOL, schema=MAR2015, version=VERSION, params=PARAMS.as_dict(),
    required_topics=REQUIRED_TOPICS, convert_trial=convert_trial, topic_types=TOPICS,
)


def _start_event(events: list[tuple[int, Any]]) -> Any:
    if not events:
        raise pipeline.TrialError(f"no {TRIAL} event in the trial")
    start = next((event for _, event in events if event.phase == "trial_start"), events[0][1])
    if start.protocol and start.protocol != PROTOCOL:
        raise pipeline.TrialError(f"recorded with protocol {start.protocol!r}, not {PROTOCOL!r}")
    return start


@dataclass
class _Roles:
    """The trial's images by role: the tool view, and per pull (offset in cm) its before and after images."""

    tool_view: Capture | None = None
    pulls: dict[int, dict[str, Capture]] = field(default_factory=dict)


def _roles(events: list[tuple[int, Any]], captures: list[Capture]) -> _Roles:
    """Sort the images by the latest phase event at or before each (of events at the same time, a capture
    phase: an action may start at the instant of its capture)."""
    times = [log_time for log_time, _ in events]
    roles = _Roles()
    labels = _pull_labels(events)
    for capture in captures:
        at = int(np.searchsorted(times, capture.log_time, side="right")) - 1
        if at < 0:
            continue
        while at > 0 and times[at - 1] == times[at] and events[at][1].phase not in CAPTURE_PHASES:
            at -= 1
        phase = events[at][1].phase
        if phase == "tool_view":
            roles.tool_view = roles.tool_view or capture
        elif phase in ("pre_capture", "post_capture") and labels[at] is not None:
            roles.pulls.setdefault(labels[at], {}).setdefault(phase, capture)
    return roles


def _pull_labels(events: list[tuple[int, Any]]) -> list[int | None]:
    """The approach offset (cm) of the pull each event belongs to, None outside pulls."""
    labels: list[int | None] = []
    ordinal, current = -1, None
    for _, event in events:
        parameters = _parameters(event)
        if event.phase == "pre_capture":
            ordinal += 1
            offsets = parameters.get("offsets_m", [cm / 100 for cm in OFFSETS_CM])
            index = int(parameters.get("pull", ordinal))
            offset = parameters.get("offset_m", offsets[index] if index < len(offsets) else None)
            current = None if offset is None else round(float(offset) * 100)
        elif event.phase in ("trial_start", "tool_view", "trial_end"):
            current = None
        labels.append(current)
    return labels


def _tool_view(roles: _Roles, poses: dict[str, list[tuple[int, Any]]], frames: TransformBuffer,
               camera: np.ndarray, params: Params) -> ToolView:
    view = roles.tool_view
    if view is None:
        raise pipeline.TrialError(f"no tool-view image (an {IMAGE} after a tool_view event)")
    tooltip, hand = (_pixel(topic, poses[topic], view, frames, camera) for topic in (TOOLTIP, HAND))
    try:
        mask = segment_tool(view.pixels, tooltip, tolerance=params.tolerance,
                            background_distance=params.background_distance, search_radius=params.search_radius)
        features = contour_features(tool_end_mask(mask, tooltip, hand, keep_fraction=params.keep_fraction),
                                    params.features)
    except ValueError as error:
        raise pipeline.TrialError(f"tool view: {error}") from None
    return ToolView(mask=mask, tooltip_px=tooltip, hand_px=hand, features=features)


def _pixel(topic: str, stamped: list[tuple[int, Any]], view: Capture, frames: TransformBuffer,
           camera: np.ndarray) -> np.ndarray:
    """The image position of a PoseStamped's origin as it was at the tool view."""
    earlier = [message for log_time, message in stamped if log_time <= view.log_time]
    if not earlier:
        raise pipeline.TrialError(f"no {topic} at or before the tool view")
    message = earlier[-1]
    point = pose_matrix(message.pose)[:3, 3]
    frame = message.header.frame_id.lstrip("/") or view.frame
    if frame != view.frame:
        point = apply(_lookup(frames, view.frame, frame, view.log_time), point[None])[0]
    if point[2] <= 0:
        raise pipeline.TrialError(f"{topic} is behind the camera at the tool view")
    return project(camera, point[None])[0]


def _cube_positions(roles: _Roles, frames: TransformBuffer, camera: np.ndarray, size: float,
                    params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The cube's table-frame positions before and after each of the eleven pulls."""
    missing = [cm for cm in OFFSETS_CM if len(roles.pulls.get(cm, {})) < 2]
    if missing:
        raise pipeline.TrialError(f"the trial lacks the before/after images of the pulls at "
                                  f"{', '.join(f'{cm:+d}' for cm in missing)} cm")
    positions = np.zeros((2, len(OFFSETS_CM), 2))
    for column, cm in enumerate(OFFSETS_CM):
        for which, phase in enumerate(("pre_capture", "post_capture")):
            capture = roles.pulls[cm][phase]
            try:
                centre = blob_centre(cube_mask(capture.pixels, params.cube))
                table_from_camera = _lookup(frames, TABLE_FRAME, capture.frame, capture.log_time)
                positions[which, column] = table_position(centre, camera, table_from_camera, size / 2)
            except CubeNotFound as error:
                raise pipeline.TrialError(f"pull at {cm:+d} cm, {phase}: {error}") from None
    return positions[0], positions[1]


def _parameters(event: Any) -> dict[str, Any]:
    try:
        parameters = json.loads(event.parameters_json or "{}")
    except json.JSONDecodeError as error:
        raise pipeline.TrialError(f"the {event.phase} event's parameters_json is not JSON: {error}") from None
    if not isinstance(parameters, dict):
        raise pipeline.TrialError(f"the {event.phase} event's parameters_json is not a JSON object")
    return parameters


def _lookup(frames: TransformBuffer, target: str, source: str, log_time: int) -> np.ndarray:
    try:
        return frames.lookup(target, source, log_time)
    except FrameError as error:
        raise pipeline.TrialError(f"no transform from {source} to {target} at {log_time}: {error}") from None
