"""hermans2011 converter: each picture of a viewing trial becomes one row (paper §IV-A, VI-A).

A trial is one object instance photographed from several viewpoints (``recorder.hermans2011``); the picture
of view ``k`` is the first ``/camera/color/image_raw`` at or after the trial's ``k``-th ``pre_capture`` event.
A row holds the picture itself (lossless PNG, ``image_png``), its LAB colour histogram (the ``colour`` view),
the instance's category, its 23 attributes and its seven affordances from the trial's parameters, in
:data:`afford_data.schemas.HERMANS2011_IMAGES`. The texton and dense-SIFT histograms are not computed here: their
vocabularies are learned on each split's training images (:func:`converters.hermans2011_features.fold_histograms`).

The seven affordances are not in a viewing session: they come from its behaviour session (``afford record
hermans2011 --behaviours``, one attempt a trial; ``recorder.hermans2011_behaviours.affordances``). Joining them
is not done here yet, so a converted table's affordance columns are null.

Topics read (``/groundtruth/…`` never): ``/afford/trial``, ``/camera/color/image_raw`` (``Image`` rgb8 or
``CompressedImage``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from afford_data.errors import InputError
from afford_data.reader import Bag, image_pixels
from afford_data.schemas import HERMANS2011, HERMANS2011_IMAGES
from converters import pipeline
from converters.hermans2011_features import LAB_BINS, encode_png, lab_histogram

PROTOCOL = "hermans2011"
VERSION = "1"
TRIAL = "/afford/trial"
IMAGE = "/camera/color/image_raw"
TOPICS = {TRIAL: ("afford_msgs/msg/TrialEvent",),
          IMAGE: ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")}
"""The topics read in a trial and the message types each may carry (the first is the recorder's)."""
REQUIRED_TOPICS = tuple(TOPICS)
AFFORDANCE_LABELS = ("pushable", "rollable", "graspable", "liftable", "dragable", "carryable", "traversable")
ATTRIBUTE_LABELS = tuple(name for name in HERMANS2011.labels if name not in AFFORDANCE_LABELS)
CONTINUOUS_ATTRIBUTES = ("height_cm", "width_cm", "weight_kg")
COLOUR_COLUMNS = HERMANS2011_IMAGES.view_columns("colour")


def convert(inputs: list[Path], out: Path, *, topic_map: Path | None = None, workers: int = 1,
            executor: str = "local", address: str | None = None,
            allow_failures: bool = False, force: bool = False) -> pipeline.ConversionSummary:
    """Convert hermans2011 recordings or bags into the image table ``out`` (one row per picture).

    Returns a :class:`converters.pipeline.ConversionSummary` whose ``exit_code`` is 1 when a trial failed
    (0 with ``allow_failures``); raises :class:`converters.pipeline.ConversionFailed` (exit 2) when no
    trial converts, and InputError for unreadable inputs or topic maps, or an existing ``out`` made from
    other inputs (unless ``force``).
    """
    return pipeline.run(CONVERTER, inputs, out, topic_map=topic_map, workers=workers, executor=executor,
                        address=address, allow_failures=allow_failures, force=force)


def convert_trial(bag: Bag, window: pipeline.TrialWindow) -> list[dict[str, Any]]:
    """The rows of one trial, one per view; raises :class:`converters.pipeline.TrialError` with the reason it
    cannot."""
    start, captures, pictures = None, [], []
    for topic, log_time, message in bag.messages([TRIAL, IMAGE], window.start_ns, window.end_ns):
        if topic == TRIAL:
            start = start or message
            if message.phase == "pre_capture":
                captures.append(log_time)
        else:
            pictures.append((log_time, topic, message))
    if start is None:
        raise pipeline.TrialError(f"no {TRIAL} event in the trial")
    if start.protocol and start.protocol != PROTOCOL:
        raise pipeline.TrialError(f"recorded with protocol {start.protocol!r}, not {PROTOCOL!r}")
    if not captures:
        raise pipeline.TrialError("no pre_capture event in the trial: it took no pictures")
    parameters = _parameters(start)
    rows = []
    for view, (taken, until) in enumerate(zip(captures, [*captures[1:], None], strict=True)):
        picture = next((p for p in pictures if p[0] >= taken and (until is None or p[0] < until)), None)
        if picture is None:
            raise pipeline.TrialError(f"view {view}: no {IMAGE} after its pre_capture event at {taken} ns")
        try:
            rgb = _rgb(image_pixels(picture[2], picture[1], picture[0]))
        except InputError as error:
            raise pipeline.TrialError(f"view {view}: {error}") from None
        rows.append(_row(start, parameters, view, rgb))
    return rows


def _parameters(start: Any) -> dict[str, Any]:
    try:
        parameters = json.loads(start.parameters_json or "{}")
    except ValueError as error:
        raise pipeline.TrialError(f"the trial's parameters_json is not JSON ({error})") from None
    if not isinstance(parameters, dict) or not isinstance(parameters.get("attributes"), dict):
        raise pipeline.TrialError("the trial's parameters hold no attributes (not a hermans2011 viewing trial?)")
    if missing := [name for name in ATTRIBUTE_LABELS if name not in parameters["attributes"]]:
        raise pipeline.TrialError(f"the trial's attributes lack {', '.join(missing)}")
    return parameters


def _rgb(pixels: np.ndarray) -> np.ndarray:
    if pixels.ndim != 3 or pixels.shape[2] != 3 or pixels.dtype != np.uint8:
        raise InputError(f"the picture is {pixels.shape} {pixels.dtype}, not an 8-bit RGB image")
    return pixels


def _row(start: Any, parameters: dict[str, Any], view: int, rgb: np.ndarray) -> dict[str, Any]:
    """One picture's row: identity, factors, labels and the LAB histogram."""
    instance = parameters.get("instance") or start.object_id
    attributes = parameters["attributes"]
    row: dict[str, Any] = {
        "sample_id": f"{start.session}/{int(start.trial_index):05d}/{view:02d}",
        "protocol": PROTOCOL,
        "session": start.session,
        "trial_index": int(start.trial_index),
        "category": parameters.get("category"),
        "instance": instance,
        "image": f"images/{start.session}/{instance}_v{view:02d}.png",
        "view": view,
        "image_png": encode_png(rgb),
    }
    for name in ATTRIBUTE_LABELS:
        value = attributes[name]
        row[name] = float(value) if name in CONTINUOUS_ATTRIBUTES else bool(value)
    row |= dict.fromkeys(AFFORDANCE_LABELS)  # from the behaviour session, not joined yet (module docstring)
    row |= {column: float(v) for column, v in zip(COLOUR_COLUMNS, lab_histogram(rgb), strict=True)}
    return row


CONVERTER = pipeline.Converter(
    protocol=PROTOCOL, schema=HERMANS2011_IMAGES, version=VERSION, params={"lab_bins": list(LAB_BINS)},
    required_topics=REQUIRED_TOPICS, convert_trial=convert_trial, topic_types=TOPICS,
)
