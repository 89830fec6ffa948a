"""hermans2011 converter: each picture of a viewing trial becomes one row, labelled with the affordances its
instance's behaviour attempts found (paper §IV-A, VI-A).

A trial is one object instance photographed from several viewpoints (``recorder.hermans2011``); the picture
of view ``k`` is the first ``/camera/color/image_raw`` at or after the trial's ``k``-th ``pre_capture`` event.
A row holds the picture itself (JPEG quality 90, ``image_jpeg``), its LAB colour histogram (the ``colour`` view),
the instance's category, its 23 attributes from the trial's parameters, and its seven affordances, in
:data:`afford_data.schemas.HERMANS2011_IMAGES`. The texton and dense-SIFT histograms are not computed here: their
vocabularies are learned on each split's training images, by the learner (:mod:`learners.hermans2011_vision`).

Why JPEG quality 90, not lossless PNG: the pictures are the published dataset, and the camera model's sensor
noise (``recorder/assets/variability/hermans2011.yaml``: 8000 e⁻ full well, 12 e⁻ read noise) leaves PNG little
to compress. Measured (``bench/bench_hermans2011_pictures.py``) on a 768 × 480 recording (six pictures of three
instances, seed 3): PNG 497 kB a picture, JPEG q90 21 kB (23× less; 375 pictures 186 MB against 8 MB). The
codec's error is of the order of the sensor's noise: in 8-bit units 1.9 RMS per RGB channel (PSNR 42.7 dB) and
1.1 in grey, against the sensor noise's std of 1.6 per channel and 1.1 in grey on the same pictures (2.7 at
level 32, 1.4 at 192); higher qualities hardly lower it (q97: 1.8 at 72 kB; the RGB–YCbCr round trip alone costs
0.8). The LAB histogram, though, moves with any lossy codec: most pixels are near-neutral, their a and b on the
bins' edge at 128, so q90 moves it by L1 0.16–0.96 (one more draw of the sensor noise: 0.14–0.22). Hence every
feature the table holds is computed from the stored picture (the LAB histogram from the decoded JPEG, the
learner's texton and SIFT words from the same bytes), so features recomputed from the published pictures are the
table's own. The encoding is deterministic (same frame, same bytes: libjpeg's baseline coder, 4:2:0 chroma).

The seven affordances are not in a viewing session: the robot finds them by trying, in a behaviour session
(``afford record hermans2011 --behaviours``, one attempt a trial). So the table is converted from both::

    afford convert VIEWING_SESSION BEHAVIOUR_SESSION --protocol hermans2011 --out table.parquet

A behaviour attempt's trial becomes a label record (:func:`convert_trial`: the instance, the behaviour, the
approach and the ``outcome`` its ``/afford/trial`` events carry from action_end on), converted in parallel with
the pictures; after every trial, :func:`join` (the pipeline's ``finalise``) labels each picture row with its
instance's affordances: present only if the behaviour succeeded from every approach it was tried from
(:func:`affordances`, the paper's rule: an affordance that succeeds only from a constrained pose counts as
absent). The table's provenance lists the trial files of both sessions.

Why two sessions joined here rather than one session recording both: the pictures and the attempts are
different experiments (rendered views against physics-only tries, 59 trials against 1239), recorded and resumed
on their own, and one behaviour session serves every viewing session of the same instances (an attempt's
outcome depends on the instance, behaviour and approach only). A real robot's bags join the same way.

What does not join is refused (one line, exit 2, nothing written): inputs without behaviour attempts or
without pictures, a pictured instance without attempts, or with a behaviour missing or tried from fewer
approaches than its others (a lost attempt would otherwise make the affordance look present). There is no option
to leave the affordances null: such a table is not learnable, and the pictures stay in the recording. Attempts
of instances that were not pictured are left out of the table and counted in its ``joined`` metadata (one full
behaviour session serves a viewing session of a few instances).

Topics read (``/groundtruth/…`` never): ``/afford/trial``, ``/camera/color/image_raw`` (``Image`` rgb8 or
``CompressedImage``; not in a behaviour attempt).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from afford_data.errors import InputError
from afford_data.reader import Bag, image_pixels
from afford_data.schemas import HERMANS2011, HERMANS2011_BEHAVIOURS, HERMANS2011_IMAGES
from converters import pipeline

PROTOCOL = "hermans2011"
VERSION = "3"
TRIAL = "/afford/trial"
IMAGE = "/camera/color/image_raw"
TOPICS = {TRIAL: ("afford_msgs/msg/TrialEvent",),
          IMAGE: ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")}
"""The topics read in a trial and the message types each may carry (the first is the recorder's)."""
REQUIRED_TOPICS = tuple(TOPICS)
BEHAVIOURS = HERMANS2011_BEHAVIOURS
AFFORDANCE_LABELS = tuple(BEHAVIOURS.values())
"""The behaviour of each affordance's attempts (the ``action`` of ``/afford/trial``) and the affordance it tests."""
ATTEMPT = "attempt"
"""The key of a behaviour attempt's label record (:func:`convert_trial`), which :func:`join` takes out."""
ATTRIBUTE_LABELS = tuple(name for name in HERMANS2011.labels if name not in AFFORDANCE_LABELS)
CONTINUOUS_ATTRIBUTES = ("height_cm", "width_cm", "weight_kg")
COLOUR_COLUMNS = HERMANS2011_IMAGES.view_columns("colour")
LAB_BINS = (12, 6, 6)
JPEG_QUALITY = 90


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
    """The rows of one trial: one per view of a viewing trial, or a behaviour attempt's label record; raises
    :class:`converters.pipeline.TrialError` with the reason it cannot."""
    if _is_attempt(bag, window):
        return [_attempt_record(bag, window)]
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


def requires(bag: Bag) -> tuple[str, ...]:
    """The topics ``bag`` must carry: ``/afford/trial`` alone for a behaviour attempt (no pictures), else
    :data:`REQUIRED_TOPICS`."""
    attempt = TRIAL in bag.topics and _is_attempt(bag, pipeline.TrialWindow(0, None, None))
    return (TRIAL,) if attempt else REQUIRED_TOPICS


def _is_attempt(bag: Bag, window: pipeline.TrialWindow) -> bool:
    """Whether the trial's first event names a behaviour (an attempt) rather than views."""
    first = next(bag.messages([TRIAL], window.start_ns, window.end_ns), None)
    if first is None:
        return False
    try:
        parameters = json.loads(first[2].parameters_json or "{}")
    except ValueError:
        return False  # the viewing path reports it
    return isinstance(parameters, dict) and "behaviour" in parameters and "views" not in parameters


def _attempt_record(bag: Bag, window: pipeline.TrialWindow) -> dict[str, Any]:
    """A behaviour attempt's label record: its instance, behaviour, approach and whether it succeeded, from the
    last event that carries the outcome."""
    events = [message for _, _, message in bag.messages([TRIAL], window.start_ns, window.end_ns)]
    start, parameters = events[0], _json(events[0])
    if start.protocol and start.protocol != PROTOCOL:
        raise pipeline.TrialError(f"recorded with protocol {start.protocol!r}, not {PROTOCOL!r}")
    behaviour = parameters.get("behaviour")
    if behaviour not in BEHAVIOURS:
        raise pipeline.TrialError(f"the attempt's behaviour must be one of {', '.join(BEHAVIOURS)}, got {behaviour!r}")
    outcome = next((o for o in (_json(e).get("outcome") for e in reversed(events)) if o is not None), None)
    if not isinstance(outcome, dict) or not isinstance(outcome.get("success"), bool):
        raise pipeline.TrialError("the attempt's events carry no outcome with a success flag (it did not finish?)")
    instance = parameters.get("instance") or start.object_id
    if not instance:
        raise pipeline.TrialError("the attempt names no instance")
    try:
        approach = float(parameters["approach_deg"])
    except (KeyError, TypeError, ValueError):
        raise pipeline.TrialError("the attempt's parameters hold no approach_deg") from None
    # named by what was tried, not by trial index: behaviour sessions of other instances may share a seed
    return {"sample_id": f"{start.session}/{instance}/{behaviour}/{approach:g}",
            ATTEMPT: {"instance": instance, "behaviour": behaviour, "approach_deg": approach,
                      "success": outcome["success"]}}


def _json(event: Any) -> dict[str, Any]:
    try:
        parameters = json.loads(event.parameters_json or "{}")
    except ValueError as error:
        raise pipeline.TrialError(f"the trial's parameters_json is not JSON ({error})") from None
    if not isinstance(parameters, dict):
        raise pipeline.TrialError("the trial's parameters_json is not a JSON object")
    return parameters


def affordances(attempts: Iterable[dict[str, Any]]) -> dict[str, dict[str, bool]]:
    """Per instance, each affordance tried: present only if every approach of its behaviour succeeded (the
    paper's rule; ``attempts`` are label records' ``attempt`` values)."""
    labels: dict[str, dict[str, bool]] = {}
    for attempt in attempts:
        row = labels.setdefault(attempt["instance"], {})
        name = BEHAVIOURS[attempt["behaviour"]]
        row[name] = row.get(name, True) and attempt["success"]
    return labels


def join(rows: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The picture rows labelled with their instance's affordances, and what the join did; InputError when a
    pictured instance's attempts are missing or incomplete (module docstring)."""
    attempts = [row[ATTEMPT] for row in rows if ATTEMPT in row]
    pictures = [row for row in rows if ATTEMPT not in row]
    pictured = sorted({row["instance"] for row in pictures})
    if not pictures:
        raise InputError("the inputs hold behaviour attempts but no pictures to label; give the viewing session "
                         "beside its behaviour session")
    if not attempts:
        raise InputError(f"the inputs hold no behaviour attempts to label the pictures with; convert the viewing "
                         f"session with its behaviour session (afford record hermans2011 --behaviours "
                         f"--instances {','.join(pictured)})")
    tried: dict[str, dict[str, set[float]]] = {}
    for attempt in attempts:
        tried.setdefault(attempt["instance"], {}).setdefault(attempt["behaviour"], set()).add(attempt["approach_deg"])
    if untried := [instance for instance in pictured if instance not in tried]:
        raise InputError(f"no behaviour attempts of {_listed(untried)} among the inputs (pictured, so its "
                         "affordances are needed); add their behaviour session")
    for instance in pictured:
        if missing := [b for b in BEHAVIOURS if b not in tried[instance]]:
            raise InputError(f"{instance}'s behaviour attempts lack {', '.join(missing)}: its affordances are "
                             "unknown (a trial failed to convert, or the behaviour session is incomplete)")
        approaches = set().union(*tried[instance].values())
        if fewer := [b for b, done in tried[instance].items() if done != approaches]:
            raise InputError(f"{instance}'s {fewer[0]} was tried from fewer approaches than its other behaviours "
                             f"({_degrees(tried[instance][fewer[0]])} of {_degrees(approaches)}): a lost attempt "
                             "would make the affordance look present")
    labels = affordances(attempts)
    unused = sorted(tried.keys() - set(pictured))
    joined = {"attempts": len(attempts), "instances": len(pictured),
              "unpictured_instances": len(unused)} | ({"unpictured": unused} if unused else {})
    return [row | labels[row["instance"]] for row in pictures], joined


def _listed(names: list[str]) -> str:
    return ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")


def _degrees(approaches: set[float]) -> str:
    return ", ".join(f"{a:g}°" for a in sorted(approaches))


def lab_histogram(rgb: np.ndarray, bins: tuple[int, int, int] = LAB_BINS) -> np.ndarray:
    """The L1-normalised LAB colour histogram of the whole image (``rgb`` (H, W, 3) uint8), L-major
    (index = (l·6 + a)·6 + b): OpenCV's 8-bit Lab (L·255/100, a + 128, b + 128), each channel in equal bins of
    [0, 256), so L over [0, 100] and a, b over [−128, 127]."""
    lab = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2LAB)
    hist = cv2.calcHist([lab], [0, 1, 2], None, list(bins), [0, 256, 0, 256, 0, 256]).astype(np.float64).ravel()
    return hist / hist.sum()


def encode_jpeg(rgb: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    """JPEG bytes of an RGB image (deterministic: baseline, 4:2:0 chroma, no timestamps)."""
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, quality,
                             cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_420])
    if not ok:
        raise ValueError(f"JPEG encoding of a {rgb.shape} image failed")
    return data.tobytes()


def decode_jpeg(data: bytes) -> np.ndarray:
    """The RGB (H, W, 3) uint8 picture of :func:`encode_jpeg`'s bytes, as any reader of the table decodes it."""
    return cv2.cvtColor(cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def _parameters(start: Any) -> dict[str, Any]:
    parameters = _json(start)
    if not isinstance(parameters.get("attributes"), dict):
        raise pipeline.TrialError("the trial's parameters hold no attributes (not a hermans2011 viewing trial?)")
    if missing := [name for name in ATTRIBUTE_LABELS if name not in parameters["attributes"]]:
        raise pipeline.TrialError(f"the trial's attributes lack {', '.join(missing)}")
    return parameters


def _rgb(pixels: np.ndarray) -> np.ndarray:
    if pixels.ndim != 3 or pixels.shape[2] != 3 or pixels.dtype != np.uint8:
        raise InputError(f"the picture is {pixels.shape} {pixels.dtype}, not an 8-bit RGB image")
    return pixels


def _row(start: Any, parameters: dict[str, Any], view: int, rgb: np.ndarray) -> dict[str, Any]:
    """One picture's row: identity, factors, labels, the stored JPEG and the LAB histogram of its decoding."""
    instance = parameters.get("instance") or start.object_id
    attributes = parameters["attributes"]
    row: dict[str, Any] = {
        "sample_id": f"{start.session}/{int(start.trial_index):05d}/{view:02d}",
        "protocol": PROTOCOL,
        "session": start.session,
        "trial_index": int(start.trial_index),
        "category": parameters.get("category"),
        "instance": instance,
        "image": f"images/{start.session}/{instance}_v{view:02d}.jpg",
        "view": view,
        "image_jpeg": encode_jpeg(rgb),
    }
    for name in ATTRIBUTE_LABELS:
        value = attributes[name]
        row[name] = float(value) if name in CONTINUOUS_ATTRIBUTES else bool(value)
    row |= dict.fromkeys(AFFORDANCE_LABELS)  # labelled by join() from the behaviour attempts
    stored = decode_jpeg(row["image_jpeg"])  # the features are the published picture's, not the raw frame's
    row |= {column: float(v) for column, v in zip(COLOUR_COLUMNS, lab_histogram(stored), strict=True)}
    return row


CONVERTER = pipeline.Converter(
    protocol=PROTOCOL, schema=HERMANS2011_IMAGES, version=VERSION,
    params={"lab_bins": list(LAB_BINS), "jpeg_quality": JPEG_QUALITY}, required_topics=REQUIRED_TOPICS,
    convert_trial=convert_trial, topic_types=TOPICS, requires=requires, finalise=join,
)
