"""ridge2013 converter: each recorded push becomes one row of 35 pre-push (``object``) and 35 post-push
(``effect``) action-grounded shape features (section II).

The session's calibration bag (``calibration.mcap`` beside the trials, :mod:`converters.ridge2013_calibration`)
gives the tracker → camera transform once per directory of trials. Per trial, the pre- and post-push depth
captures are segmented (pass-through filter, RANSAC table plane, Euclidean clustering:
:mod:`converters.ridge2013_scene`); the fingertip trajectory, mapped into the camera frame, is fitted with a
3-D line whose entry into the pre-push object cloud is the contact point; the action frame stands there (y
along the push parallel to the table, z up, x to the pusher's left: left-handed), and both clouds — the
post-push one too, in the same pre-push frame, as the paper transforms both — are described by seven cells'
centroids and plane normals (:mod:`converters.ridge2013_geometry`). The reduced feature set of section IV-C
is the centroid columns, :data:`afford_data.schemas.RIDGE2013_REDUCED`.

Topics read in the trials (``/groundtruth/…`` never): ``/afford/trial``, ``/camera/depth/image_raw``,
``/camera/color/camera_info``, ``/tracker/pose``; the calibration bag also ``/camera/color/image_raw``.
Captures are told apart by the latest ``pre_capture`` / ``post_capture`` event at or before them.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from afford_data import messages
from afford_data.errors import InputError
from afford_data.reader import Bag
from afford_data.schemas import RIDGE2013
from converters import pipeline
from converters import ridge2013_calibration as calibration
from converters.perception.geometry import apply, pose_matrix
from converters.perception.segmentation import SegmentationError
from converters.ridge2013_geometry import (
    ActionFrame,
    GeometryError,
    Line,
    action_frame,
    cell_features,
    contact_point,
    fit_line,
)
from converters.ridge2013_scene import ObjectCloud, SceneParams, object_cloud

PROTOCOL = "ridge2013"
VERSION = "1"
TRIAL = "/afford/trial"
DEPTH = "/camera/depth/image_raw"
INFO = "/camera/color/camera_info"
TRACKER = "/tracker/pose"
IMAGE = "sensor_msgs/msg/Image"
TOPICS = {TRIAL: ("afford_msgs/msg/TrialEvent",), DEPTH: (IMAGE,), INFO: ("sensor_msgs/msg/CameraInfo",),
          TRACKER: ("geometry_msgs/msg/PoseStamped",)}
"""The topics read in a trial and the message types each may carry (the first is the recorder's)."""
REQUIRED_TOPICS = tuple(TOPICS)
GROUNDTRUTH_TOPICS = {"/groundtruth/objects": "afford_msgs/msg/ObjectState", "/groundtruth/mask": IMAGE,
                      "/groundtruth/contact": "geometry_msgs/msg/PointStamped",
                      "/groundtruth/fingertip": "geometry_msgs/msg/PoseStamped",
                      "/groundtruth/tracker_to_camera": "geometry_msgs/msg/TransformStamped"}
"""Simulator truth the recorder writes beside them, for the tests; never read here."""
CAPTURE_PHASES = ("pre_capture", "post_capture")


@dataclass(frozen=True)
class Params:
    """Every tuning parameter of the conversion (part of the row cache key and the provenance)."""

    scene: SceneParams = field(default_factory=SceneParams)
    marker: calibration.MarkerParams = field(default_factory=calibration.MarkerParams)
    contact_radius_m: float = 0.015
    """Object points this close to the push line are where it may enter the cloud (a fingertip's radius of
    about 8 mm around the sensor's line, and the line's uncertainty)..."""
    contact_band_m: float = 0.005
    """... unless more than this behind the surface fitted to the front-most of them."""
    min_tracker_samples: int = 5

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return dataclasses.asdict(self)


PARAMS = Params()


def convert(inputs: list[Path], out: Path, *, topic_map: Path | None = None, workers: int = 1,
            executor: str = "local", address: str | None = None,
            allow_failures: bool = False, force: bool = False) -> pipeline.ConversionSummary:
    """Convert ridge2013 recordings or bags into the feature table ``out``; each directory of trials needs its
    calibration bag (``calibration.mcap``) beside them.

    Returns a :class:`converters.pipeline.ConversionSummary` whose ``exit_code`` is 1 when a trial failed
    (0 with ``allow_failures``); raises :class:`converters.pipeline.ConversionFailed` (exit 2) when no
    trial converts, and InputError for unreadable inputs, topic maps or calibrations, a directory of trials
    without its calibration, or an existing ``out`` made from other inputs (unless ``force``).
    """
    calibrations = calibrate_inputs(inputs, topic_map, PARAMS)
    return pipeline.run(calibrated_converter(calibrations), inputs, out, topic_map=topic_map, workers=workers,
                        executor=executor, address=address, allow_failures=allow_failures, force=force)


def calibrate_inputs(inputs: list[Path], topic_map: Path | None,
                     params: Params = PARAMS) -> dict[str, calibration.Calibration]:
    """``{trial directory: its calibration}`` for the directories the inputs' trials lie in (a session
    directory, or the directory of a trial bag given alone); inputs that do not exist are left to the
    pipeline's error."""
    found: dict[str, calibration.Calibration] = {}
    for given in map(Path, inputs):
        if not given.exists():
            continue
        session = given.is_dir() and not (given / "metadata.yaml").is_file()
        directory = (given if session else given.parent).resolve()
        if str(directory) in found or (not session and given.name in calibration.NAMES):
            continue
        path = calibration.find(directory)
        if path is None:
            raise InputError(f"{given}: no calibration bag ({' or '.join(calibration.NAMES)}) in {directory}; "
                             "ridge2013 maps the tracker into the camera through the session's control points")
        map_arg = str(topic_map) if topic_map is not None else None
        found[str(directory)] = calibration.calibrate(path, map_arg, params.marker, f"{directory.name}/{path.name}")
    return found


def calibrated_converter(calibrations: Mapping[str, calibration.Calibration]) -> pipeline.Converter:
    """The converter of one run: the calibrations in its parameters (so in the cache key and the provenance)
    and in its trial function."""
    summaries = [calibrations[directory].summary() for directory in sorted(calibrations)]
    return dataclasses.replace(CONVERTER, params={**PARAMS.as_dict(), "calibrations": summaries},
                               convert_trial=partial(convert_trial, calibrations=dict(calibrations)))


def convert_trial(bag: Bag, window: pipeline.TrialWindow,
                  calibrations: Mapping[str, calibration.Calibration]) -> dict[str, Any]:
    """The row of one trial; raises :class:`converters.pipeline.TrialError` with the reason it cannot."""
    directory = str(Path(bag.path).resolve().parent)
    if directory not in calibrations:
        raise pipeline.TrialError(f"no calibration for the trials in {directory} (convert through "
                                  "converters.ridge2013.convert, which reads the calibration bag beside them)")
    return analyse_trial(bag, window, calibrations[directory]).row


@dataclass(frozen=True)
class TrialAnalysis:
    """Everything measured on one trial: the row, and the intermediate results tests compare with truth."""

    row: dict[str, Any]
    before: ObjectCloud
    after: ObjectCloud
    trajectory: np.ndarray
    """(N, 3) fingertip positions in the camera frame."""
    line: Line
    contact: np.ndarray
    frame: ActionFrame


@dataclass
class _Trial:
    """What one trial's messages hold, gathered while streaming through them."""

    start: Any = None
    parameters: dict[str, Any] = field(default_factory=dict)
    info: Any = None
    depth: dict[str, Any] = field(default_factory=dict)
    tracker: list[np.ndarray] = field(default_factory=list)
    capture: tuple[str, int] | None = None
    """The capture phase images now belong to, and the time of its event."""


def analyse_trial(bag: Bag, window: pipeline.TrialWindow, calibrated: calibration.Calibration,
                  params: Params = PARAMS) -> TrialAnalysis:
    """Stream through one trial's messages and measure its features (see :func:`convert_trial`)."""
    trial = _Trial()
    for topic, log_time, message in bag.messages([TRIAL, DEPTH, INFO, TRACKER], window.start_ns, window.end_ns):
        if topic == TRIAL:
            _event(trial, log_time, message)
        elif topic == DEPTH:
            if trial.capture is not None:
                trial.depth.setdefault(trial.capture[0], message)
        elif topic == INFO:
            trial.info = trial.info or message
        else:
            trial.tracker.append(pose_matrix(message.pose)[:3, 3])
    if trial.start is None:
        raise pipeline.TrialError(f"no {TRIAL} event in the trial")
    if missing := [phase for phase in CAPTURE_PHASES if phase not in trial.depth]:
        raise pipeline.TrialError(f"no {DEPTH} capture after the trial's {' and '.join(missing)} event")
    if trial.info is None:
        raise pipeline.TrialError(f"no {INFO} in the trial")
    if len(trial.tracker) < params.min_tracker_samples:
        raise pipeline.TrialError(f"{len(trial.tracker)} {TRACKER} samples in the trial (need "
                                  f"{params.min_tracker_samples} to fit the push line)")
    camera = messages.intrinsics(trial.info)
    before, after = (_cloud(trial, phase, camera, params) for phase in CAPTURE_PHASES)
    trajectory = apply(calibrated.transform, np.array(trial.tracker))
    try:
        line = fit_line(trajectory)
        contact = contact_point(line, before.points, params.contact_radius_m, params.contact_band_m)
        frame = action_frame(contact, line.direction, before.plane.normal)
        viewpoint = frame.coordinates(np.zeros((1, 3)))[0]
        features = {view: cell_features(frame.coordinates(cloud.points), viewpoint)
                    for view, cloud in (("object", before), ("effect", after))}
    except GeometryError as error:
        raise pipeline.TrialError(str(error)) from None
    row = _identity(trial)
    for view, values in features.items():
        row.update({column: float(value) for column, value in zip(RIDGE2013.view_columns(view), values.ravel(),
                                                                   strict=True)})
    return TrialAnalysis(row=row, before=before, after=after, trajectory=trajectory, line=line, contact=contact,
                         frame=frame)


CONVERTER = pipeline.Converter(
    protocol=PROTOCOL, schema=RIDGE2013, version=VERSION, params=PARAMS.as_dict(),
    required_topics=REQUIRED_TOPICS, convert_trial=partial(convert_trial, calibrations={}), topic_types=TOPICS,
    auxiliary=calibration.NAMES,
)
"""The converter without calibrations (every trial fails so); :func:`convert` runs one with them."""


def _event(trial: _Trial, log_time: int, event: Any) -> None:
    if event.protocol and event.protocol != PROTOCOL:
        raise pipeline.TrialError(f"recorded with protocol {event.protocol!r}, not {PROTOCOL!r}")
    if event.phase == "trial_start" or trial.start is None:
        trial.start = event
    try:
        parameters = json.loads(event.parameters_json or "{}")
    except json.JSONDecodeError as error:
        raise pipeline.TrialError(f"the {event.phase} event's parameters_json is not JSON: {error}") from None
    if isinstance(parameters, dict):
        trial.parameters.update(parameters)
    if event.phase in CAPTURE_PHASES:
        trial.capture = (event.phase, log_time)
    elif trial.capture is not None and log_time > trial.capture[1]:  # an action may start at its capture's instant
        trial.capture = None


def _cloud(trial: _Trial, phase: str, camera: np.ndarray, params: Params) -> ObjectCloud:
    try:
        return object_cloud(messages.depth_to_metres(trial.depth[phase]), camera, params.scene)
    except SegmentationError as error:
        raise pipeline.TrialError(f"{phase}: {error}") from None


def _identity(trial: _Trial) -> dict[str, Any]:
    """The row's identity, factors and label, from the trial's events (the label from post_capture on)."""
    start, parameters = trial.start, trial.parameters
    return {
        "sample_id": f"{start.session}/{int(start.trial_index):05d}",
        "protocol": PROTOCOL,
        "session": start.session,
        "trial_index": int(start.trial_index),
        "object": start.object_id or parameters.get("object"),
        "push_region": parameters.get("push_region"),
        "seed": int(start.seed),
        "affordance": parameters.get("label"),
    }
