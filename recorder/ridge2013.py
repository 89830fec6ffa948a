"""ridge2013: the human push experiment of Ridge & Ude (2013), sections II and IV.

Five household objects after the paper's Fig. 4 (``recorder/assets/ridge2013_objects.yaml``, real sizes and
masses): four flat-surfaced boxes (``book`` lying flat, ``marshmallow_box``, ``cookie_packet``, ``biscuit_box``
standing) and one curved object (``yoghurt_bottle``, an upright cylinder), each placed at a seeded random
position and orientation inside the workspace and the camera's view (the variability model's placement).
The "human" is a fingertip: a small capsule, a weightless dynamic body driven through a six-axis PD drive
towards its targets, so the contact forces are physical. It pushes approximately straight, horizontally and
along the camera's viewing direction, through one of five contact regions of the object as seen from the
camera (``top``, ``bottom``, ``left``, ``right``, ``centre``), with human variability: speed profile, lateral
and vertical wobble, start and end jitter, aim error around the region. Pushes through the top of tall
objects topple them; off-centre pushes rotate them. Default session: 5 objects × 27 pushes = 135 trials
(the paper kept 134), objects interleaved and the contact regions cycling (trial ``i`` pushes object
``i mod 5`` through region ``(i // 5 + i) mod 5``, so every 5 trials cover every object and region);
``--quick``: every object once at 320×240.

Rig (metres, table frame): a Kinect-like RGB-D camera at (-0.55, 0, 0.65) looking at (0.10, 0, 0), 45° down
onto the table, 57° horizontal field of view, depth registered to colour (one optical frame), with the
structured-light depth noise of the variability model. A Polhemus-Patriot-like electromagnetic tracker:
source on the table at its corner (-0.50, -0.45, 0) turned 40° about z, its frame x forward, y right, z
down (Polhemus' convention); the sensor sits at the fingertip's distal end (the centre of its rounded tip),
sampled at 60 Hz with the tracker noise of the variability model, in the source's own frame.

Topics, frames and rates (physics at 240 Hz; types without the ``/msg/`` of their full names; the camera's
frame is ``camera_color_optical_frame``):

| topic | type | rate | notes |
|---|---|---|---|
| ``/afford/trial`` | afford_msgs/TrialEvent | phase changes | trial_start, pre_capture, action_start, action_end, |
| | | | post_capture, trial_end; the parameters JSON on each |
| ``/tf_static`` | tf2_msgs/TFMessage | once, latched | ``world`` → ``table``, ``camera_color_optical_frame`` |
| ``/camera/color/image_raw`` | sensor_msgs/Image rgb8 | pre_capture, post_capture | 640×480 (--quick 320×240) |
| ``/camera/depth/image_raw`` | sensor_msgs/Image 16UC1 mm | pre_capture, post_capture | registered to colour, |
| | | | noisy, 0 = no return |
| ``/camera/color/camera_info`` | sensor_msgs/CameraInfo | with each capture | also valid for depth |
| ``/tracker/pose`` | geometry_msgs/PoseStamped | 60 Hz, action_start to action_end | sensor in ``tracker_source`` |
| ``/groundtruth/objects`` | afford_msgs/ObjectState | pre_capture, post_capture | object pose in ``world`` |
| ``/groundtruth/mask`` | sensor_msgs/Image mono8 | with each capture | 255 on the object |
| ``/groundtruth/contact`` | geometry_msgs/PointStamped | at action_start | where the push line meets the object, |
| | | | camera frame |
| ``/groundtruth/fingertip`` | geometry_msgs/PoseStamped | with ``/tracker/pose`` | true sensor pose, camera frame |
| ``/groundtruth/tracker_to_camera`` | geometry_msgs/TransformStamped | once, at trial_start | camera frame → |
| | | | ``tracker_source``: maps tracker coordinates into |
| | | | the camera frame |

The ``parameters_json`` of every trial's TrialEvent holds the object, ``push_region``, ``push_index``, the
seed, ``variability`` (the level and what the trial drew: placement, the object's mass and friction, speed,
wobble, jitter, aim error; ``assets/variability/ridge2013.yaml``), the push line
(table frame), the object start pose and, from ``post_capture`` on, the ground-truth ``label`` with the pose
change it was derived from (``pose_change``: yaw and tilt in degrees, displacement in metres).

Labels from the object's pose change between pre_capture and post_capture: ``forward_topple`` when its up
axis tilted more than :data:`TOPPLE_DEG`; otherwise ``left_rotation`` / ``right_rotation`` when it turned
more than :data:`ROTATION_DEG` about the vertical, counter-clockwise / clockwise seen from above (its far
side swings to the pusher's left / right: a push right of centre turns it left; the upright bottle's turn
about its own axis does not count: neither the hand-labeller nor a point cloud sees it); otherwise
``forward_translation``.

Calibration (``calibration.mcap`` in the session directory, beside the trials): the sensor held still at
:data:`CALIBRATION_POINTS` known workspace positions with a small bright marker sphere (radius
:data:`MARKER_RADIUS`, the sensor at its centre) on the fingertip. Per point a ``/tracker/pose`` burst
(:data:`CALIBRATION_SAMPLES` samples at 60 Hz) and then one colour, depth and camera_info frame, between
``/afford/trial`` events of phase ``calibration_point`` whose parameters hold ``point_index`` and the marker
radius; it has ``/tf_static``, ``/groundtruth/tracker_to_camera`` and ``/groundtruth/fingertip`` as the trials
do, and per point ``/groundtruth/marker`` (geometry_msgs/PointStamped, the marker centre in the camera frame)
and ``/groundtruth/mask`` (the finger and its marker). The marker glows green (emissive, ``MARKER_COLOUR``);
the finger points at the camera, behind it, so nothing hides it.

The colour images carry the Kinect colour camera's noise (``kinect_colour``), the depth its structured-light
noise (``kinect_depth``), the tracker its stated accuracy (``tracker``); ``--variability none`` records them
clean and every draw at its nominal. With ``--image-codec png`` or ``jpeg`` the colour images are
``sensor_msgs/CompressedImage``; ``--render`` picks the render preset.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import sapien

from afford_data import messages
from afford_data.errors import InputError
from afford_data.integrity import verify_recording
from afford_data.write_queue import RECORDING_QUEUE_SIZE
from afford_data.writer import RecordingWriter
from recorder import objects, variability
from recorder.episode import Episode, Observer
from recorder.scene import DEFAULT_RENDER, Stage, StageSpec, add_render_arguments, check_image_codec, render_preset
from recorder.sensors import Camera, CameraSpec
from recorder.session import (
    SESSION_FILE,
    TrialTask,
    parse_resolution,
    record_protocol_session,
    session_id,
    trial_seed,
)

PROTOCOL = "ridge2013"
OBJECT_LIBRARY = "ridge2013_objects.yaml"
OBJECTS = ("book", "marshmallow_box", "cookie_packet", "biscuit_box", "yoghurt_bottle")
REGIONS = ("top", "bottom", "left", "right", "centre")
LABELS = ("left_rotation", "right_rotation", "forward_translation", "forward_topple")
QUICK_REPRODUCTION: dict[str, Any] = {"pushes": 3}
"""Options a quick reproduction needs beyond ``--quick``: the learner's 10-fold cross-validation needs at least
ten pushes (three per object: 15)."""
FRAMES = {"camera": "camera_color_optical_frame", "tracker": "tracker_source", "table": "table"}
CAMERA_EYE, CAMERA_TARGET, CAMERA_FOVX_DEG = (-0.55, 0.0, 0.65), (0.10, 0.0, 0.0), 57.0
TRACKER_SOURCE, TRACKER_YAW_DEG = (-0.50, -0.45, 0.0), 40.0
TRACKER_RATE = 60
FINGER_RADIUS, FINGER_LENGTH, FINGER_MASS = 0.008, 0.07, 0.05
"""The fingertip capsule (m, m overall, kg): an index finger's last two phalanges."""
FINGER_COLOUR, MARKER_COLOUR = (0.80, 0.62, 0.50), (0.10, 1.00, 0.20)
LINEAR_DRIVE = (1500.0, 20.0, 15.0)
"""Stiffness (N/m), damping (N s/m) and force limit (N) of the fingertip's drive [assumed: a finger pushing
firmly; it lags 2 mm under the 3 N that slide the heaviest object, and presses with at most 15 N]."""
ANGULAR_DRIVE = (20.0, 0.5, 2.0)
"""Stiffness (N m/rad), damping (N m s/rad) and torque limit (N m) holding the finger's direction."""
PARK = (-1.20, 0.0, 0.40)
"""Where the hand waits while the camera captures: behind the camera, out of its view (table frame)."""
REGION_AIM: dict[str, tuple[float, float]] = {"top": (0.0, 0.85), "bottom": (0.0, 0.2), "left": (-0.55, 0.5),
                                              "right": (0.55, 0.5), "centre": (0.0, 0.5)}
"""Each region's aim point as (fraction of the object's half-width seen from the camera, to the right;
fraction of its height)."""
WORKSPACE_CENTRE = (0.10, 0.0)
"""Where the placement's offsets start from (table frame, m): the middle of the table area the camera sees."""
PUSH_SPEED, WOBBLE_CYCLES = 0.15, 1.0
"""The push's nominal mean speed (m/s) and sway cycles, which the variability scales."""
APPROACH, FOLLOW_THROUGH = 0.06, 0.07
"""Nominal distances (m) of the push line's start before the contact and its end after it."""
FLOOR_CLEARANCE = 0.0015
"""The fingertip's lowest point stays this far above the table (m)."""
SETTLE_S, HOLD_S = 0.4, 0.1
REST_SPEED, REST_SPIN, REST_S = 0.004, 0.05, 0.25
TOPPLE_DEG, ROTATION_DEG = 30.0, 10.0
"""Label thresholds: the up axis tilting more than TOPPLE_DEG is a topple; else turning more than
ROTATION_DEG about the vertical is a rotation; else a translation. A topple tilts a box by about 90°, a
pushed box that does not topple stays within a few degrees of upright; a push through the centre turns a
box by a few degrees, one through a side by tens."""
CALIBRATION_POINTS: tuple[tuple[float, float, float], ...] = tuple(
    (x, y, z) for (x, y), z in zip(((x, y) for x in (-0.05, 0.10, 0.25) for y in (-0.15, 0.0, 0.15)),
                                   (0.03, 0.12, 0.20, 0.12, 0.20, 0.03, 0.20, 0.03, 0.12), strict=True))
"""The control points (table frame, m): a 3 × 3 grid over the workspace at three heights, not coplanar."""
CALIBRATION_SAMPLES, CALIBRATION_SETTLE_S = 30, 0.1
CALIBRATION_FILE = "calibration.mcap"
CALIBRATION_INDEX = 2**31 - 1
"""The index the calibration's seed is derived from (:func:`recorder.session.trial_seed`), beyond any trial."""
MARKER_RADIUS = 0.012


@dataclass(frozen=True)
class Config:
    """What a session varies: objects, pushes per object, image size, the variability level, the time limit
    after the push (s), the render preset and how the colour images are stored."""

    objects: tuple[str, ...] = OBJECTS
    pushes: int = 27
    resolution: tuple[int, int] = (640, 480)
    variability: str = variability.DEFAULT_LEVEL
    time_limit: float = 3.0
    compression: str = "zstd"
    render: str = DEFAULT_RENDER
    image_codec: str = "raw"

    @property
    def trials(self) -> int:
        """Trials in the session."""
        return len(self.objects) * self.pushes

    def trial(self, index: int) -> tuple[str, str, int]:
        """(object id, contact region, push index) of trial ``index``: objects interleaved, each one's regions
        cycling from a different start, so any prefix of 5 trials covers every object and every region."""
        count = len(self.objects)
        push = index // count
        return self.objects[index % count], REGIONS[(push + index % count) % len(REGIONS)], push

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (the form stored in session.json and passed to trials)."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Config:
        """The inverse of :meth:`to_json`."""
        return cls(**{**data, "objects": tuple(data["objects"]), "resolution": tuple(data["resolution"])})

    def validate(self) -> Config:
        """This config, or InputError naming what is wrong."""
        if not self.objects:
            raise InputError("--objects needs at least one object id")
        for object_id in self.objects:
            if object_id not in OBJECTS:
                raise InputError(f"object {object_id!r} is not one of the ridge2013 objects: {', '.join(OBJECTS)}")
        if len(set(self.objects)) != len(self.objects):
            raise InputError(f"--objects lists an object twice: {','.join(self.objects)}")
        if self.pushes < 1:
            raise InputError(f"--pushes must be at least 1, got {self.pushes}")
        width, height = self.resolution
        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise InputError(f"--resolution must be between 16x16 and 4096x4096, got {width}x{height}")
        if not 0.5 <= self.time_limit <= 60:
            raise InputError(f"--time-limit must be between 0.5 and 60 s, got {self.time_limit}")
        variability.check_level(self.variability, PROTOCOL)
        render_preset(self.render)
        check_image_codec(self.image_codec)
        return self


DEFAULT = Config()
QUICK = Config(pushes=1, resolution=(320, 240))
"""Every object once, each through another region, at 320×240: tests and the demo."""


# --- command line ------------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The protocol's options of ``afford record ridge2013``."""
    group = parser.add_argument_group("ridge2013 options")
    group.add_argument("--objects", metavar="IDS",
                       help=f"comma-separated object ids (default all: {','.join(OBJECTS)})")
    group.add_argument("--pushes", type=int, metavar="N", help="pushes per object (default 27, --quick 1)")
    group.add_argument("--resolution", metavar="WxH", help="camera image size (default 640x480, --quick 320x240)")
    group.add_argument("--time-limit", type=float, metavar="S",
                       help="seconds after the push to wait for the object to rest (default 3)")
    variability.add_variability_argument(group)
    add_render_arguments(group)


def make_config(*, quick: bool = False, objects: str | Sequence[str] | None = None, pushes: int | None = None,
                resolution: str | tuple[int, int] | None = None, time_limit: float | None = None,
                variability: str | None = None, render: str | None = None,
                image_codec: str | None = None) -> Config:
    """The session config from the protocol options (None = the default, or the --quick default)."""
    changes: dict[str, Any] = {}
    if objects is not None:
        ids = objects.split(",") if isinstance(objects, str) else list(objects)
        changes["objects"] = tuple(i.strip() for i in ids if i.strip())
    if pushes is not None:
        changes["pushes"] = int(pushes)
    if resolution is not None:
        changes["resolution"] = parse_resolution(resolution) if isinstance(resolution, str) else tuple(resolution)
    if time_limit is not None:
        changes["time_limit"] = float(time_limit)
    for name, value in (("variability", variability), ("render", render), ("image_codec", image_codec)):
        if value is not None:
            changes[name] = value
    return replace(QUICK if quick else DEFAULT, **changes).validate()


def record_session(out: Path, *, seed: int = 0, workers: int = 1, executor: str = "local",
                   address: str | None = None, quick: bool = False, **options: Any) -> Path:
    """Record (or resume) a ridge2013 session into ``out``, then its calibration (unless a sound one is
    there); returns the session directory."""
    session = record_protocol_session(out, PROTOCOL, make_config, seed=seed, workers=workers, executor=executor,
                                      address=address, quick=quick, options=options)
    calibration = session / CALIBRATION_FILE
    if not calibration.is_file() or verify_recording(calibration) is not None:
        state = json.loads((session / SESSION_FILE).read_text())
        record_calibration(TrialTask(PROTOCOL, state["config"], session_id(PROTOCOL, seed), seed, CALIBRATION_INDEX,
                                     str(calibration), state["provenance"]))
    return session


def nominal_rates(config: dict[str, Any]) -> dict[str, float]:
    """The rate (Hz) of each periodic topic of a trial, for ``afford doctor``'s gap check."""
    return {"/tracker/pose": float(TRACKER_RATE), "/groundtruth/fingertip": float(TRACKER_RATE)}


# --- the rig -----------------------------------------------------------------------------------------


def kinect(config: Config) -> CameraSpec:
    """The Kinect-like RGB-D camera: behind the workspace (-x), 45° down onto the table."""
    width, height = config.resolution
    return CameraSpec("kinect", FRAMES["camera"], width, height, fovx_deg=CAMERA_FOVX_DEG, eye=CAMERA_EYE,
                      target=CAMERA_TARGET, mode="rgb8")


def tracker_source(stage: Stage) -> sapien.Pose:
    """The tracker source's frame in world: at the table corner, turned about z, z down (Polhemus)."""
    yaw = np.deg2rad(TRACKER_YAW_DEG)
    turn = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    return _pose(turn @ np.diag([1.0, -1.0, -1.0]), stage.to_world(TRACKER_SOURCE))


def finger_rotation(direction: np.ndarray) -> np.ndarray:
    """The fingertip's orientation pointing along the horizontal ``direction``: x along it, z up."""
    x = np.array([direction[0], direction[1], 0.0])
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, 1.0])
    return np.column_stack([x, np.cross(z, x), z])


class Fingertip:
    """The pushing fingertip: a weightless capsule along its x axis following per-step targets through a
    six-axis PD drive (registered in ``stage.before_step``); the tracker's sensor sits at the centre of its
    rounded tip. ``marker`` adds the calibration's bright sphere around the tip (visual only)."""

    def __init__(self, stage: Stage, *, render: bool = True, marker: bool = False) -> None:
        self._stage = stage
        half_length = FINGER_LENGTH / 2 - FINGER_RADIUS
        self.sensor = sapien.Pose([half_length, 0.0, 0.0])
        """The sensor in the finger's frame."""
        builder = stage.scene.create_actor_builder()
        material = sapien.physx.PhysxMaterial(0.6, 0.5, 0.0)
        builder.add_capsule_collision(sapien.Pose(), radius=FINGER_RADIUS, half_length=half_length, material=material)
        if render:
            skin = sapien.render.RenderMaterial(base_color=[*FINGER_COLOUR, 1.0], roughness=0.7, specular=0.2)
            builder.add_capsule_visual(sapien.Pose(), radius=FINGER_RADIUS, half_length=half_length, material=skin)
            if marker:
                glow = sapien.render.RenderMaterial(base_color=[0.0, 0.0, 0.0, 1.0], emission=[*MARKER_COLOUR, 1.0],
                                                    roughness=1.0, specular=0.0)
                builder.add_sphere_visual(self.sensor, radius=MARKER_RADIUS, material=glow)
        builder.set_mass_and_inertia(FINGER_MASS, sapien.Pose(), [2e-6, 2e-5, 2e-5])
        self.entity = builder.build(name="fingertip")
        self.body = objects.body_of(self.entity)
        self.body.disable_gravity = True
        self.drive = sapien.physx.PhysxDriveComponent(self.body)
        for axis in (self.drive.set_drive_property_x, self.drive.set_drive_property_y,
                     self.drive.set_drive_property_z):
            axis(*LINEAR_DRIVE)
        self.drive.set_drive_property_slerp(*ANGULAR_DRIVE)
        self.entity.add_component(self.drive)
        self._path: list[tuple[sapien.Pose, np.ndarray]] = []
        self._next = 0
        stage.before_step.append(self._update)

    @property
    def sensor_pose(self) -> sapien.Pose:
        """The sensor's pose in world (where the body is, which may lag its target)."""
        return self.entity.pose * self.sensor

    def place(self, sensor_world: np.ndarray, rotation: np.ndarray) -> None:
        """Put the finger with its sensor at ``sensor_world`` at once, at rest, and hold it there."""
        pose = _pose(rotation, sensor_world) * self.sensor.inv()
        self.entity.set_pose(pose)
        self.body.set_linear_velocity(np.zeros(3))
        self.body.set_angular_velocity(np.zeros(3))
        self._path, self._next = [(pose, np.zeros(3))], 0

    def follow(self, sensor_path: np.ndarray, rotation: np.ndarray) -> None:
        """Drive the sensor along ``sensor_path`` ((N, 3) world, one point per physics step from the next)."""
        timestep = self._stage.spec.timestep
        velocity = np.diff(sensor_path, axis=0, append=sensor_path[-1:]) / timestep
        back = rotation @ self.sensor.inv().p
        self._path = [(_pose(rotation, point + back), v) for point, v in zip(sensor_path, velocity, strict=True)]
        self._next = 0

    @property
    def done(self) -> bool:
        """Whether the whole path has been sent."""
        return self._next >= len(self._path)

    def _update(self) -> None:
        if not self._path:
            return
        pose, velocity = self._path[min(self._next, len(self._path) - 1)]
        if self._next >= len(self._path):
            velocity = np.zeros(3)
        self._next += 1
        self.drive.set_drive_target(pose)
        self.drive.set_drive_velocity_target(velocity.astype(np.float32), np.zeros(3, dtype=np.float32))


@dataclass(frozen=True)
class PushLine:
    """A planned push (world, m): the straight line from ``start`` along the unit ``direction`` to ``end``
    through ``contact``, where it meets the object; ``right`` is the camera's right across it."""

    start: np.ndarray
    end: np.ndarray
    contact: np.ndarray
    direction: np.ndarray
    right: np.ndarray

    def to_json(self, stage: Stage) -> dict[str, Any]:
        """The line in the table frame, for the trial parameters."""
        return {"start": _rounded(stage.to_table(self.start)), "end": _rounded(stage.to_table(self.end)),
                "contact": _rounded(stage.to_table(self.contact)), "direction": _rounded(self.direction),
                "frame": "table"}


def extent(spec: objects.ObjectSpec, pose: sapien.Pose, axis: np.ndarray) -> tuple[float, float]:
    """(half-width of the object across the horizontal ``axis``, height of its top above its lowest point)
    at ``pose``, from the corners of its colliding parts' boxes."""
    rotation = pose.to_transformation_matrix()[:3, :3]
    corners = []
    for part in spec.colliding:
        size = np.asarray(part.size) if part.shape == "box" else (
            np.full(3, 2 * part.radius) if part.shape == "sphere" else
            np.where(np.array(["x", "y", "z"]) == part.axis, part.length, 2 * part.radius))
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * 0.5
        corners.append((signs * size + np.asarray(part.offset)) @ rotation.T)
    points = np.concatenate(corners)
    return float(np.max(np.abs(points @ axis))), float(np.ptp(points[:, 2]))


def plan_push(stage: Stage, entity: sapien.Entity, spec: objects.ObjectSpec, region: str,
              draw: variability.TrialDraw) -> PushLine:
    """The push line through ``region`` of the object as it rests now, seen from the camera, with the aim
    error, jitter and follow-through ``draw`` holds; the contact is where the line meets the object."""
    pose = entity.pose
    eye = stage.to_world(CAMERA_EYE)
    view = np.array([pose.p[0] - eye[0], pose.p[1] - eye[1], 0.0])
    yaw = np.deg2rad(draw["push.aim_yaw_deg"])
    direction = np.array([np.cos(yaw) * view[0] - np.sin(yaw) * view[1],
                          np.sin(yaw) * view[0] + np.cos(yaw) * view[1], 0.0])
    direction /= np.linalg.norm(direction)
    right = np.array([direction[1], -direction[0], 0.0])
    half_width, height = extent(spec, pose, right)
    across, up = REGION_AIM[region]
    lowest = FINGER_RADIUS + FLOOR_CLEARANCE + abs(draw["push.wobble_vertical_m"])
    z = float(np.clip(up * height + draw["push.aim_height_m"], lowest, max(lowest, height - 0.6 * FINGER_RADIUS)))
    lateral = across * half_width + draw["push.aim_lateral_m"]
    bottom = spec.lowest_z(pose)
    for _ in range(8):  # an aim beside a turned box's narrow face: move in until the line meets the object
        origin = np.array([pose.p[0], pose.p[1], bottom + z]) + lateral * right - direction
        hit = stage.scene.physx_system.raycast(origin.astype(np.float32), direction.astype(np.float32), 2.0)
        if hit is not None and hit.component.entity is entity:
            break
        lateral *= 0.6
    else:
        raise RuntimeError(f"the push line through {region} misses the {spec.id}")
    contact = np.asarray(hit.position, dtype=np.float64)
    start = contact - direction * (APPROACH + FINGER_RADIUS + draw["push.start_jitter_m"])
    end = contact + direction * (FOLLOW_THROUGH + draw["push.end_jitter_m"])
    return PushLine(start, end, contact, direction, right)


def sensor_path(line: PushLine, draw: variability.TrialDraw, timestep: float) -> np.ndarray:
    """The sensor's target at each physics step along ``line``: a minimum-jerk profile at the drawn mean
    speed, its time warped by the drawn skew, with a sway across and up that vanishes at both ends."""
    length = float(np.linalg.norm(line.end - line.start))
    steps = max(2, round(length / (PUSH_SPEED * draw["push.speed_scale"]) / timestep))
    tau = np.linspace(0.0, 1.0, steps + 1)
    warped = tau ** draw["push.peak_skew_scale"]
    along = warped**3 * (10.0 - 15.0 * warped + 6.0 * warped * warped)
    envelope = np.sin(np.pi * tau)
    cycles = WOBBLE_CYCLES * draw["push.wobble_cycles_scale"]
    phase = 2 * np.pi * cycles * tau + np.deg2rad(draw["push.wobble_phase_deg"])
    sway = envelope * np.sin(phase)
    path = (line.start + np.outer(along, line.end - line.start) + np.outer(draw["push.wobble_lateral_m"] * sway,
                                                                            line.right))
    path[:, 2] += draw["push.wobble_vertical_m"] * envelope * np.cos(phase)
    return path


def axisymmetric(spec: objects.ObjectSpec) -> bool:
    """Whether the object is round about its vertical axis (an upright bottle): its turns about that axis
    change nothing the camera sees."""
    return all(part.shape == "cylinder" and part.axis == "z" and not any(part.offset[:2]) for part in spec.colliding)


def label(before: sapien.Pose, after: sapien.Pose, *, axisymmetric: bool = False) -> tuple[str, dict[str, float]]:
    """The paper's hand label of a push from the object's pose before and after, and the pose change
    (``tilt_deg``, ``yaw_deg`` counter-clockwise from above, planar ``displacement_m``); an ``axisymmetric``
    object's turn about its own axis is no rotation (neither the labeller nor the point cloud sees it)."""
    r0, r1 = (p.to_transformation_matrix()[:3, :3] for p in (before, after))
    tilt = float(np.degrees(np.arccos(np.clip(r0[:, 2] @ r1[:, 2], -1.0, 1.0))))
    turn = r1 @ r0.T
    yaw = float(np.degrees(np.arctan2(turn[1, 0], turn[0, 0])))
    change = {"tilt_deg": round(tilt, 3), "yaw_deg": round(yaw, 3),
              "displacement_m": round(float(np.linalg.norm(after.p[:2] - before.p[:2])), 6)}
    if tilt > TOPPLE_DEG:
        return "forward_topple", change
    if abs(yaw) > ROTATION_DEG and not axisymmetric:
        return ("left_rotation" if yaw > 0 else "right_rotation"), change
    return "forward_translation", change


class Push(Episode):
    """One push of one object on a fresh stage; ``render=False`` runs the physics alone (no camera)."""

    def __init__(self, config: Config, object_id: str, region: str, seed: int, *, render: bool = True,
                 session_seed: int | None = None, index: int = 0) -> None:
        self.config = config
        self.region = region
        self.model = variability.load_model(PROTOCOL, config.variability)
        sitting = None if session_seed is None else self.model.session_generator(session_seed, index)
        self.draw = self.model.draw(variability.stream(seed, "draw"), sitting)
        self.sensing = variability.stream(seed, "sensing")
        self.spec = variability.vary_object(objects.get(object_id, OBJECT_LIBRARY), self.draw)
        self.stage = Stage(StageSpec(), render=render, preset=render_preset(config.render))
        yaw = np.deg2rad(self.draw["placement.dyaw_deg"])
        start = (WORKSPACE_CENTRE[0] + self.draw["placement.dx_m"], WORKSPACE_CENTRE[1] + self.draw["placement.dy_m"],
                 self.spec.rest_height + 0.0005)
        self.start_pose = sapien.Pose(list(start), [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        self.object = self.stage.add_object(self.spec, self.start_pose)
        self.body = objects.body_of(self.object)
        self.camera = Camera(self.stage, kinect(config)) if render else None
        self.finger = Fingertip(self.stage, render=render)
        self.finger.place(self.stage.to_world(PARK), np.eye(3))
        self.line: PushLine | None = None
        self.before = self.after = sapien.Pose()
        self.outcome: tuple[str, dict[str, float]] | None = None
        self.phase = "trial_start"

    def run(self, observer: Observer) -> None:
        """Settle, capture, push, wait for rest, capture; ``observer`` sees every phase and step."""
        stage = self.stage
        self._enter("trial_start", observer)
        self._steps(stage.steps_for(SETTLE_S), observer)
        self.before = self.object.pose
        self.line = plan_push(stage, self.object, self.spec, self.region, self.draw)
        self._enter("pre_capture", observer)
        rotation = finger_rotation(self.line.direction)
        self.finger.place(self.line.start, rotation)
        self.finger.follow(sensor_path(self.line, self.draw, stage.spec.timestep), rotation)
        self._enter("action_start", observer)
        self._until(lambda: self.finger.done, observer)
        self._steps(stage.steps_for(HOLD_S), observer)
        self._enter("action_end", observer)
        self.finger.place(stage.to_world(PARK), np.eye(3))
        limit = stage.steps + stage.steps_for(self.config.time_limit)
        still, needed = 0, stage.steps_for(REST_S)
        while stage.steps < limit and still < needed:
            self._steps(1, observer)
            still = still + 1 if self.at_rest() else 0
        self.after = self.object.pose
        self.outcome = label(self.before, self.after, axisymmetric=axisymmetric(self.spec))
        self._enter("post_capture", observer)
        self._enter("trial_end", observer)

    def at_rest(self) -> bool:
        """Whether the object is (nearly) still."""
        if self.body.is_sleeping:
            return True
        return bool(np.linalg.norm(self.body.linear_velocity) < REST_SPEED
                    and np.linalg.norm(self.body.angular_velocity) < REST_SPIN)

    def parameters(self) -> dict[str, Any]:
        """The trial's parameters for ``/afford/trial`` (the label once the push is over)."""
        parameters: dict[str, Any] = {
            "object": self.spec.id, "push_region": self.region,
            "variability": {"level": self.config.variability, "draw": self.draw},
            "object_start": {"position": _rounded(self.start_pose.p), "quaternion_wxyz": _rounded(self.start_pose.q),
                             "frame": "table"},
            "image": {"width": self.config.resolution[0], "height": self.config.resolution[1]},
            "tracker_rate": TRACKER_RATE,
        }
        if self.line is not None:
            parameters["push"] = self.line.to_json(self.stage)
        if self.outcome is not None:
            parameters["label"], parameters["pose_change"] = self.outcome
        return parameters


# --- recording ---------------------------------------------------------------------------------------


class Rig:
    """What a trial and the calibration write alike: the static transforms, the tracker's and the camera's
    messages (with their noise) and the ground truth beside them."""

    def __init__(self, writer: RecordingWriter, stage: Stage, camera: Camera | None, finger: Fingertip,
                 model: variability.VariabilityModel, sensing: np.random.Generator, codec: str) -> None:
        self.writer, self.stage, self.camera, self.finger = writer, stage, camera, finger
        self.model, self.sensing, self.codec = model, sensing, codec
        self.source = tracker_source(stage)
        self.tracker_every = round(1.0 / stage.spec.timestep) // TRACKER_RATE

    def static(self, now: int) -> None:
        """``/tf_static`` and the true tracker → camera transform."""
        camera_pose = self.camera.optical_pose
        stage = self.stage
        self.writer.write("/tf_static", messages.tf_message([
            messages.transform_stamped(now, "world", FRAMES["table"], stage.table_pose.p, stage.table_pose.q),
            self.camera.transform(now)]), now)
        in_camera = camera_pose.inv() * self.source
        self.writer.write("/groundtruth/tracker_to_camera", messages.transform_stamped(
            now, FRAMES["camera"], FRAMES["tracker"], in_camera.p, in_camera.q), now)

    def track(self, now: int) -> None:
        """One tracker sample (with its noise) and the true sensor pose, on the 60 Hz grid."""
        if self.stage.steps % self.tracker_every:
            return
        sensor = self.finger.sensor_pose
        reading = self.source.inv() * sensor
        position, orientation = np.asarray(reading.p, dtype=np.float64), np.asarray(reading.q, dtype=np.float64)
        spec = self.model.sensor("tracker")
        if spec is not None:
            position, orientation = variability.tracker_noise(position, orientation, self.sensing, spec)
        self.writer.write("/tracker/pose", messages.pose_stamped(now, FRAMES["tracker"], position, orientation), now)
        truth = self.camera.optical_pose.inv() * sensor
        self.writer.write("/groundtruth/fingertip", messages.pose_stamped(now, FRAMES["camera"], truth.p, truth.q), now)

    def capture(self, now: int, entity: sapien.Entity) -> None:
        """One colour, depth and camera_info frame (with the camera's noise) and ``entity``'s true mask."""
        camera, frame, write = self.camera, FRAMES["camera"], self.writer.write
        camera.capture()
        rgb, depth = camera.rgb(), camera.depth()
        colour = self.model.sensor("kinect_colour")
        if colour is not None:
            rgb = variability.noisy_colour(rgb, self.sensing, colour)
        ranging = self.model.sensor("kinect_depth")
        if ranging is not None:
            depth = variability.structured_light_depth(depth, self.sensing, ranging)
        write("/camera/color/image_raw", messages.image_message(rgb, "rgb8", now, frame, self.codec), now)
        write("/camera/depth/image_raw",
              messages.image_from_array(messages.metres_to_depth_mm(depth), "16UC1", now, frame), now)
        write("/camera/color/camera_info", camera.camera_info(now), now)
        write("/groundtruth/mask", messages.image_from_array(camera.mask(entity), "mono8", now, frame), now)

    def point(self, topic: str, now: int, world: np.ndarray) -> None:
        """A world point as a ``geometry_msgs/PointStamped`` in the camera frame."""
        x, y, z = (float(v) for v in (self.camera.optical_pose.inv() * sapien.Pose(list(world))).p)
        point = messages.msg_class("geometry_msgs/msg/Point")(x=x, y=y, z=z)
        self.writer.write(topic, messages.msg_class("geometry_msgs/msg/PointStamped")(
            header=messages.header(now, FRAMES["camera"]), point=point), now)


class McapLog:
    """The observer that writes a push to MCAP along the topic table above."""

    def __init__(self, writer: RecordingWriter, task: TrialTask, push: Push) -> None:
        self.writer, self.task, self.push = writer, task, push
        self.rig = Rig(writer, push.stage, push.camera, push.finger, push.model, push.sensing,
                       push.config.image_codec)
        self.push_index = push.config.trial(task.index)[2]

    def event(self, push: Push, phase: str) -> None:
        now = push.stage.time_ns
        if phase == "trial_start":
            self.rig.static(now)
        parameters = json.dumps({"push_index": self.push_index, "seed": self.task.seed, **push.parameters()},
                                sort_keys=True)
        self.writer.write("/afford/trial", messages.trial_event(
            now, protocol=PROTOCOL, session=self.task.session, trial_index=self.task.index, phase=phase,
            object_id=push.spec.id, action="push", seed=self.task.seed, parameters_json=parameters), now)
        if phase in ("pre_capture", "post_capture"):
            self._object_state(push, now)
            self.rig.capture(now, push.object)
        if phase == "action_start":
            self.rig.point("/groundtruth/contact", now, push.line.contact)
            self.rig.track(now)

    def stepped(self, push: Push) -> None:
        if push.phase == "action_start":
            self.rig.track(push.stage.time_ns)

    def _object_state(self, push: Push, now: int) -> None:
        pose = push.object.pose
        state = messages.msg_class("afford_msgs/msg/ObjectState")(
            header=messages.header(now, "world"), object_id=push.spec.id, pose=messages.pose(pose.p, pose.q),
            twist=messages.msg_class("geometry_msgs/msg/Twist")(
                linear=_vector3(push.body.linear_velocity), angular=_vector3(push.body.angular_velocity)))
        self.writer.write("/groundtruth/objects", state, now)


def record_trial(task: TrialTask) -> dict[str, Any]:
    """Record trial ``task.index`` to ``task.path``; returns its summary for session.json."""
    config = Config.from_json(dict(task.config))
    object_id, region, push_index = config.trial(task.index)
    push = Push(config, object_id, region, task.seed, session_seed=task.session_seed, index=task.index)
    metadata = {**task.metadata(), "render": render_preset(config.render).metadata()}
    with RecordingWriter(task.path, compression=config.compression, metadata=metadata,
                         queue_size=RECORDING_QUEUE_SIZE) as writer:
        push.run(McapLog(writer, task, push))
    return {"object": object_id, "push_region": region, "push": push_index, "seed": task.seed,
            "label": push.outcome[0], "duration_s": round(push.stage.time_s, 6)}


def record_calibration(task: TrialTask) -> None:
    """Record the control points of a session to ``task.path`` (see the module docstring)."""
    config = Config.from_json(dict(task.config))
    seed = trial_seed(task.session_seed, CALIBRATION_INDEX)
    model = variability.load_model(PROTOCOL, config.variability)
    stage = Stage(StageSpec(), preset=render_preset(config.render))
    camera = Camera(stage, kinect(config))
    finger = Fingertip(stage, marker=True)
    metadata = {**task.metadata(), "render": render_preset(config.render).metadata()}
    metadata["trial"] = {**metadata["trial"], "trial_index": "calibration", "seed": str(seed)}
    with RecordingWriter(task.path, compression=config.compression, metadata=metadata,
                         queue_size=RECORDING_QUEUE_SIZE) as writer:
        rig = Rig(writer, stage, camera, finger, model, variability.stream(seed, "sensing"), config.image_codec)

        def event(phase: str, parameters: dict[str, Any]) -> None:
            now = stage.time_ns
            writer.write("/afford/trial", messages.trial_event(
                now, protocol=PROTOCOL, session=task.session, trial_index=CALIBRATION_INDEX, phase=phase,
                action="calibrate", seed=seed, parameters_json=json.dumps(parameters, sort_keys=True)), now)

        rig.static(stage.time_ns)
        event("trial_start", {"points": len(CALIBRATION_POINTS), "marker_radius": MARKER_RADIUS})
        towards_camera = finger_rotation(np.subtract(CAMERA_EYE, CAMERA_TARGET))
        for index, point in enumerate(CALIBRATION_POINTS):
            centre = stage.to_world(point)
            finger.place(centre, towards_camera)  # held still, pointing at the camera: the marker in front
            for _ in range(stage.steps_for(CALIBRATION_SETTLE_S)):
                stage.step()
            event("calibration_point", {"point_index": index, "marker_radius": MARKER_RADIUS,
                                        "samples": CALIBRATION_SAMPLES})
            samples = 0
            while samples < CALIBRATION_SAMPLES:
                stage.step()
                if stage.steps % rig.tracker_every == 0:
                    rig.track(stage.time_ns)
                    samples += 1
            now = stage.time_ns
            rig.point("/groundtruth/marker", now, centre)
            rig.capture(now, finger.entity)
        event("trial_end", {"points": len(CALIBRATION_POINTS)})


def _pose(rotation: np.ndarray, position: Any) -> sapien.Pose:
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = rotation, position
    return sapien.Pose(matrix)


def _rounded(values: Any) -> list[float]:
    return [round(float(v), 6) for v in values]


def _vector3(values: Any) -> Any:
    x, y, z = (float(v) for v in values)
    return messages.msg_class("geometry_msgs/msg/Vector3")(x=x, y=y, z=z)
