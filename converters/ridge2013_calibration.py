"""The tracker → camera calibration of ridge2013 (section II-B): a least-squares rigid transform between the
control points as the tracker logged them and as the camera saw the marker on the sensor.

The calibration bag (``calibration.mcap`` beside the trials, or a ROS bag named ``calibration``) holds per
control point a burst of ``/tracker/pose`` samples, averaged, and a colour + depth capture in which the small
bright marker sphere around the sensor is found: its blob in the colour image, its surface points from the
registered depth, and its centre ``⅔ r`` behind their mean along the viewing ray (the mean depth of a sphere's
visible cap over its image disc). Control points are told apart by the ``point_index`` of the latest
``calibration_point`` event on ``/afford/trial``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from afford_data import messages, provenance
from afford_data.errors import InputError
from afford_data.reader import open_bag
from converters.perception.geometry import depth_points, pose_matrix
from converters.ridge2013_geometry import GeometryError, rigid_fit

NAMES = ("calibration.mcap", "calibration.bag", "calibration")
"""What a calibration bag beside the trials is called (an MCAP, a ROS 1 bag, a rosbag2 directory)."""
TRIAL = "/afford/trial"
TRACKER = "/tracker/pose"
COLOUR = "/camera/color/image_raw"
DEPTH = "/camera/depth/image_raw"
INFO = "/camera/color/camera_info"
POINT_PHASE = "calibration_point"
MIN_POINTS = 4


@dataclass(frozen=True)
class MarkerParams:
    """How the marker is found; recorded in the table's provenance."""

    min_value: int = 200
    """A marker pixel's brightest channel is at least this (the marker glows),"""
    min_chroma: int = 120
    """and its darkest channel at least this much lower (vivid colour, not a white highlight)."""
    min_pixels: int = 4
    radius_m: float = 0.01
    """The marker's radius when the calibration events do not state it."""

    def as_dict(self) -> dict[str, float | int]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)


@dataclass(frozen=True)
class Calibration:
    """The tracker → camera transform of one calibration bag, and how well its control points fit it."""

    source: str
    sha256: str
    transform: np.ndarray
    """4×4 ``T_camera_tracker``."""
    residuals: np.ndarray
    """(N,) distance of each transformed tracker control point from the marker centre seen by the camera (m)."""
    skipped: tuple[int, ...] = ()
    """Control points left out: the marker was not found in their capture."""

    @property
    def rms_m(self) -> float:
        """Root-mean-square residual (m)."""
        return float(np.sqrt(np.mean(self.residuals**2)))

    def summary(self) -> dict[str, Any]:
        """JSON-ready record for the table's provenance."""
        return {"source": self.source, "sha256": self.sha256, "points": len(self.residuals),
                "skipped_points": list(self.skipped), "residual_rms_m": self.rms_m,
                "residual_max_m": float(self.residuals.max()),
                "tracker_to_camera": [[float(v) for v in row] for row in self.transform]}


def find(directory: Path) -> Path | None:
    """The calibration bag in ``directory``, or None."""
    return next((directory / name for name in NAMES if (directory / name).exists()), None)


def marker_centre(rgb: np.ndarray, depth_m: np.ndarray, camera_matrix: np.ndarray, radius_m: float,
                  params: MarkerParams) -> np.ndarray | None:
    """The marker sphere's centre (optical frame) from a registered colour and depth (metres) capture: the
    largest blob of bright, vivid pixels, its valid depth points' mean moved ``⅔ radius`` further along its
    ray; None when no blob with depth is found."""
    brightest, darkest = rgb.max(axis=2).astype(np.int16), rgb.min(axis=2).astype(np.int16)
    bright = ((brightest >= params.min_value) & (brightest - darkest >= params.min_chroma)).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(bright, connectivity=8)
    if count < 2:
        return None
    blob = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[blob, cv2.CC_STAT_AREA] < params.min_pixels:
        return None
    points, _ = depth_points(np.where(labels == blob, depth_m, np.nan), camera_matrix)
    if len(points) == 0:
        return None
    surface = points.mean(axis=0)
    return surface + (2.0 / 3.0) * radius_m * surface / np.linalg.norm(surface)


def calibrate(path: Path, topic_map: str | None, params: MarkerParams, name: str) -> Calibration:
    """The calibration of the bag at ``path`` (read through ``topic_map``); InputError, one line, when it
    cannot be computed."""
    points: dict[int, dict[str, Any]] = {}
    current: dict[str, Any] | None = None
    with open_bag(path, topic_map) as bag:
        if missing := [t for t in (TRIAL, TRACKER, COLOUR, DEPTH, INFO) if t not in bag.topics]:
            raise InputError(f"calibration {name}: missing topic{'s' * (len(missing) > 1)} {', '.join(missing)}")
        for topic, _, message in bag.messages([TRIAL, TRACKER, COLOUR, DEPTH, INFO]):
            if topic == TRIAL:
                current = _point(message, points, params) if message.phase == POINT_PHASE else None
            elif current is not None:
                if topic == TRACKER:
                    current["tracker"].append(pose_matrix(message.pose)[:3, 3])
                else:
                    current.setdefault(topic, message)
    tracker, camera, skipped = [], [], []
    for index, point in sorted(points.items()):
        seen = None
        if point["tracker"] and all(topic in point for topic in (COLOUR, DEPTH, INFO)):
            seen = marker_centre(messages.array_from_image(point[COLOUR]), messages.depth_to_metres(point[DEPTH]),
                                 messages.intrinsics(point[INFO]), point["radius"], params)
        if seen is None:
            skipped.append(index)
            continue
        tracker.append(np.mean(point["tracker"], axis=0))
        camera.append(seen)
    if len(tracker) < MIN_POINTS:
        raise InputError(f"calibration {name}: the marker was found at {len(tracker)} of {len(points)} control "
                         f"points (need {MIN_POINTS})")
    try:
        fit = rigid_fit(np.array(tracker), np.array(camera))
    except GeometryError as error:
        raise InputError(f"calibration {name}: {error}") from None
    digest = provenance.sha256_file(path) if path.is_file() else ""
    return Calibration(source=name, sha256=digest, transform=fit.transform, residuals=fit.residuals,
                       skipped=tuple(skipped))


def _point(event: Any, points: dict[int, dict[str, Any]], params: MarkerParams) -> dict[str, Any]:
    """The record of the control point an event starts (by its ``point_index``, else counted in order)."""
    try:
        parameters = json.loads(event.parameters_json or "{}")
    except json.JSONDecodeError:
        parameters = {}
    index = int(parameters.get("point_index", len(points)))
    radius = float(parameters.get("marker_radius", parameters.get("marker_radius_m", params.radius_m)))
    return points.setdefault(index, {"tracker": [], "radius": radius})
