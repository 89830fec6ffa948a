"""ridge2009 converter: each recorded push becomes one row of 12 object and 12 effect features.

Object properties (section 4.1) come from the pre-push stereo capture: the object is segmented from the
range data and the intensity image (:mod:`converters.perception.segmentation`), a quadric fitted to its
range points gives two curvatures, and its intensity mask ten regionprops shape features. Effects
(section 4.2) come from the front camera's video (:mod:`converters.ridge2009_video`): nine motion
features of the tracked object in table coordinates and three appearance-change features. Image positions
reach the table through the camera's intrinsics and its pose in ``/tf_static``, on the plane through the
object's centre, anchored to that centre as the range data measured it before the push; the final
position comes from a graph cut of the last frame seeded by the tracker, more exact than the tracker.

Topics read (the ridge2009 table of docs/INTERNAL-API.md; ``/groundtruth/…`` never): ``/afford/trial``,
``/tf_static``, ``/stereo/left/image_raw``, ``/stereo/depth/image_raw``, ``/stereo/left/camera_info``,
``/camera/color/image_raw``, ``/camera/color/camera_info``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from afford_data import messages
from afford_data.reader import Bag, image_pixels
from afford_data.schemas import RIDGE2009
from converters import pipeline
from converters.perception.geometry import FrameError, TransformTree, apply
from converters.perception.motion import MOTION_FEATURES, motion_features, table_track
from converters.perception.segmentation import Segmentation, SegmentationError, SegmentationParams, segment_object
from converters.perception.shape import SHAPE_FEATURES, shape_features
from converters.perception.surface import curvature_features, top_surface
from converters.ridge2009_video import CameraModel, VideoAnalysis, VideoParams, VideoResult

PROTOCOL = "ridge2009"
VERSION = "1"
TRIAL = "/afford/trial"
TF_STATIC = "/tf_static"
STEREO_IMAGE = "/stereo/left/image_raw"
STEREO_DEPTH = "/stereo/depth/image_raw"
STEREO_INFO = "/stereo/left/camera_info"
VIDEO = "/camera/color/image_raw"
VIDEO_INFO = "/camera/color/camera_info"
IMAGE, CAMERA_INFO = "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
TOPICS = {TRIAL: ("afford_msgs/msg/TrialEvent",), TF_STATIC: ("tf2_msgs/msg/TFMessage",), STEREO_IMAGE: (IMAGE,),
          STEREO_DEPTH: (IMAGE,), STEREO_INFO: (CAMERA_INFO,), VIDEO: (IMAGE, COMPRESSED), VIDEO_INFO: (CAMERA_INFO,)}
"""The topics read and the message types each may carry (the first is the recorder's)."""
REQUIRED_TOPICS = tuple(TOPICS)
GROUNDTRUTH_TOPICS = {"/groundtruth/objects": "afford_msgs/msg/ObjectState", "/groundtruth/stereo/mask": IMAGE,
                      "/groundtruth/camera/color/mask": IMAGE, "/groundtruth/stereo/depth": IMAGE}
"""Simulator truth the recorder writes beside them, for the tests; never read here."""
TABLE_FRAME = "table"
# Frames assumed when an image's header names none (the contract's names).
DEFAULT_FRAMES = {STEREO_IMAGE: "stereo_optical", VIDEO: "camera_color_optical"}
# Ground-truth affordance of the paper's objects (section 6.1), used when a trial does not state its own.
PAPER_AFFORDANCES = {
    "book": "slide", "cd_box": "slide", "tea_box": "slide", "drink_carton": "slide",
    "wipes_canister": "roll", "pepsi_can": "roll", "sprite_can": "roll", "tennis_ball_tube": "roll",
}
# A gap of more than this many frame periods means video frames were lost (a damaged recording).
MAX_FRAME_GAP = 3.0
# The last frame's segmentation is trusted for the final position when its area is within this range of
# the first frame's, scaled by the tracker's change of image scale.
FINAL_AREA_RANGE = (0.6, 1.6)


@dataclass(frozen=True)
class Params:
    """Every tuning parameter of the conversion (part of the row cache key and the provenance)."""

    segmentation: SegmentationParams = field(default_factory=SegmentationParams)
    video: VideoParams = field(default_factory=VideoParams)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return {"segmentation": self.segmentation.as_dict(), "video": self.video.as_dict()}


PARAMS = Params()


def convert(inputs: list[Path], out: Path, *, topic_map: Path | None = None, workers: int = 1,
            executor: str = "local", address: str | None = None,
            allow_failures: bool = False, force: bool = False) -> pipeline.ConversionSummary:
    """Convert ridge2009 recordings or bags into the feature table ``out``.

    Returns a :class:`converters.pipeline.ConversionSummary` whose ``exit_code`` is 1 when a trial failed
    (0 with ``allow_failures``); raises :class:`converters.pipeline.ConversionFailed` (exit 2) when no
    trial converts, and InputError for unreadable inputs or topic maps, or an existing ``out`` made from
    other inputs (unless ``force``).
    """
    return pipeline.run(CONVERTER, inputs, out, topic_map=topic_map, workers=workers, executor=executor,
                        address=address, allow_failures=allow_failures, force=force)


@dataclass
class _Trial:
    """What one trial's messages hold, gathered while streaming through them."""

    start: Any = None
    stereo: dict[str, Any] = field(default_factory=dict)
    video_info: Any = None
    video_frame: str = ""
    video: VideoAnalysis | None = None
    object_features: dict[str, float] | None = None
    segmentation: Segmentation | None = None


@dataclass(frozen=True)
class TrialAnalysis:
    """Everything measured on one trial: the row, and the intermediate results tests compare with truth."""

    row: dict[str, Any]
    segmentation: Segmentation
    camera: CameraModel
    video: VideoResult
    track_xy: np.ndarray
    """(N, 2) table-frame positions of the tracked object, one per video frame."""


def convert_trial(bag: Bag, window: pipeline.TrialWindow) -> dict[str, Any]:
    """The row of one trial; raises :class:`converters.pipeline.TrialError` with the reason it cannot."""
    return analyse_trial(bag, window).row


def analyse_trial(bag: Bag, window: pipeline.TrialWindow, params: Params = PARAMS) -> TrialAnalysis:
    """Stream through one trial's messages and measure its features (see :func:`convert_trial`). Video
    frames before the stereo capture are skipped: the tracker starts from the object the capture found."""
    tree = TransformTree()
    for _, _, message in bag.messages([TF_STATIC]):
        tree.add_message(message)
    trial = _Trial()
    topics = [TRIAL, STEREO_IMAGE, STEREO_DEPTH, STEREO_INFO, VIDEO, VIDEO_INFO]
    for topic, log_time, message in bag.messages(topics, window.start_ns, window.end_ns):
        if topic == TRIAL:
            _event(trial, message)
        elif topic in (STEREO_IMAGE, STEREO_DEPTH, STEREO_INFO):
            trial.stereo.setdefault(topic, message)
            if trial.segmentation is None and len(trial.stereo) == 3:
                _object_properties(trial, params)
        elif topic == VIDEO_INFO:
            trial.video_info = trial.video_info or message
        elif trial.segmentation is not None:
            trial.video = trial.video or VideoAnalysis(trial.segmentation, params.video, seed=_seed(trial))
            trial.video_frame = trial.video_frame or message.header.frame_id or DEFAULT_FRAMES[VIDEO]
            trial.video.add(log_time, image_pixels(message, topic, log_time))
        if trial.video is not None and trial.video.camera is None and trial.video_info is not None:
            trial.video.camera = _camera(tree, trial)
    return _analysis(trial)


CONVERTER = pipeline.Converter(
    protocol=PROTOCOL, schema=RIDGE2009, version=VERSION, params=PARAMS.as_dict(),
    required_topics=REQUIRED_TOPICS, convert_trial=convert_trial, topic_types=TOPICS,
)


def _event(trial: _Trial, event: Any) -> None:
    if event.protocol and event.protocol != PROTOCOL:
        raise pipeline.TrialError(f"recorded with protocol {event.protocol!r}, not {PROTOCOL!r}")
    if event.phase == "trial_start" or trial.start is None:
        trial.start = event


def _seed(trial: _Trial) -> int:
    return int(trial.start.seed) if trial.start is not None else 0


def _object_properties(trial: _Trial, params: Params) -> None:
    """Segment the object in the stereo capture and compute its twelve features."""
    image, depth, info = trial.stereo[STEREO_IMAGE], trial.stereo[STEREO_DEPTH], trial.stereo[STEREO_INFO]
    intensity = messages.array_from_image(image)
    if intensity.ndim == 3:
        intensity = intensity.mean(axis=2).astype(np.uint8)
    try:
        segmentation = segment_object(intensity, messages.depth_to_metres(depth), messages.intrinsics(info),
                                      params.segmentation)
    except SegmentationError as error:
        raise pipeline.TrialError(f"segmentation of the stereo capture failed: {error}") from None
    frame = segmentation.plane_frame()
    local = (segmentation.points - frame[:3, 3]) @ frame[:3, :3]
    curvature = curvature_features(top_surface(local))
    trial.segmentation = segmentation
    trial.object_features = {"curvature_1": curvature[0], "curvature_2": curvature[1],
                             **shape_features(segmentation.mask)}


def _camera(tree: TransformTree, trial: _Trial) -> CameraModel:
    stereo_frame = trial.stereo[STEREO_IMAGE].header.frame_id or DEFAULT_FRAMES[STEREO_IMAGE]
    colour_frame = trial.video_frame
    try:
        return CameraModel(matrix=messages.intrinsics(trial.video_info),
                           colour_from_stereo=tree.lookup(colour_frame, stereo_frame),
                           table_from_colour=tree.lookup(TABLE_FRAME, colour_frame),
                           table_from_stereo=tree.lookup(TABLE_FRAME, stereo_frame))
    except FrameError as error:
        raise pipeline.TrialError(f"/tf_static lacks a camera pose: {error}") from None


def _analysis(trial: _Trial) -> TrialAnalysis:
    if trial.start is None:
        raise pipeline.TrialError(f"no {TRIAL} event in the trial")
    if trial.object_features is None or trial.segmentation is None:
        missing = [t for t in (STEREO_IMAGE, STEREO_DEPTH, STEREO_INFO) if t not in trial.stereo]
        raise pipeline.TrialError(f"no stereo capture in the trial (missing {', '.join(missing)})")
    if trial.video is None:
        raise pipeline.TrialError("no video frames in the trial after its stereo capture")
    try:
        result = trial.video.finish()
    except SegmentationError as error:
        raise pipeline.TrialError(f"video analysis failed: {error}") from None
    _check_frame_gaps(result.times_ns)
    camera = trial.video.camera
    assert camera is not None
    track = _table_track(trial.segmentation, camera, result)
    motion = motion_features((result.times_ns - result.times_ns[0]) / 1e9, track, result.motion_start)
    effect = {name: motion[name] for name in MOTION_FEATURES}
    effect["final_x"], effect["final_y"] = _final_position(trial.segmentation, camera, result, track)
    effect.update(zip(("color_hist_diff", "edge_hist_diff", "color_edge_product"), result.appearance, strict=True))
    row = _identity(trial.start)
    row.update({f"object_{name}": float(trial.object_features[name])
                for name in ("curvature_1", "curvature_2", *SHAPE_FEATURES)})
    row.update({f"effect_{name}": float(value) for name, value in effect.items()})
    return TrialAnalysis(row=row, segmentation=trial.segmentation, camera=camera, video=result, track_xy=track)


def _identity(start: Any) -> dict[str, Any]:
    """The row's identity, factors and label, from the trial's first event."""
    extra = json.loads(start.parameters_json or "{}")
    return {
        "sample_id": f"{start.session}/{int(start.trial_index):05d}",
        "protocol": PROTOCOL,
        "session": start.session,
        "trial_index": int(start.trial_index),
        "object": start.object_id,
        "push_index": int(extra.get("push_index", start.trial_index)),
        "seed": int(start.seed),
        "affordance": extra.get("affordance", PAPER_AFFORDANCES.get(start.object_id)),
    }


def _table_track(segmentation: Segmentation, camera: CameraModel, result: VideoResult) -> np.ndarray:
    """The tracked image centres on the table, anchored to the object's centre from the stereo capture.

    Image centres are projected onto the horizontal plane through the object's centre. The silhouette's
    centroid is not exactly the centre's image (the camera sees a top and a front face), so the offset
    between the projected track while the object rests and its centre measured in the range data is
    taken off the whole track.
    """
    centre = _stereo_centre(segmentation, camera)
    raw = table_track(result.centres_px, camera.matrix, camera.table_from_colour, float(centre[2]))
    resting = raw[: max(1, min(result.motion_start, len(raw)))]
    return raw + (centre[:2] - resting.mean(axis=0))


def _final_position(segmentation: Segmentation, camera: CameraModel, result: VideoResult,
                    track: np.ndarray) -> tuple[float, float]:
    """Where the object ended: the last frame's segmentation centroid on the table, anchored like the track
    but by the first frame's segmentation centroid (two graph cuts share their bias). When that
    segmentation's area does not fit the object's (seen at the tracker's scale), as when the object is
    partly out of view, the track's end stands in."""
    first_area = np.count_nonzero(result.first_mask) * result.final_scale**2
    if not FINAL_AREA_RANGE[0] <= np.count_nonzero(result.final_mask) / first_area <= FINAL_AREA_RANGE[1]:
        return float(track[-1, 0]), float(track[-1, 1])
    centre = _stereo_centre(segmentation, camera)
    centroids = np.array([_centroid(result.first_mask), _centroid(result.final_mask)])
    first, final = table_track(centroids, camera.matrix, camera.table_from_colour, float(centre[2]))
    x, y = final + (centre[:2] - first)
    return float(x), float(y)


def _stereo_centre(segmentation: Segmentation, camera: CameraModel) -> np.ndarray:
    return apply(camera.table_from_stereo, segmentation.centre()[None])[0]


def _centroid(mask: np.ndarray) -> tuple[float, float]:
    rows, cols = np.nonzero(mask)
    return float(cols.mean()), float(rows.mean())


def _check_frame_gaps(times: np.ndarray) -> None:
    """TrialError when the video lost frames (a damaged recording skips whole chunks of them)."""
    if len(times) < 3:
        return
    steps = np.diff(times)
    period = float(np.median(steps))
    if period > 0 and steps.max() > MAX_FRAME_GAP * period:
        at = int(np.argmax(steps))
        raise pipeline.TrialError(f"video frames missing for {steps[at] / 1e9:.3f} s after "
                                  f"{(times[at] - times[0]) / 1e9:.3f} s (damaged recording?)")
