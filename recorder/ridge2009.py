"""ridge2009: the pushing experiment of Ridge, Skočaj & Leonardis (2009), sections 3 and 6.1.

Eight household objects, four that slide (``book``, ``cd_box``, ``tea_box``, ``drink_carton``) and four that
roll (``wipes_canister``, ``pepsi_can``, ``sprite_can``, ``tennis_ball_tube``: cylinders lying across the
push direction), each placed centred at the start position with a consistent orientation and a little
seeded pose noise. Before the push the stereo camera (right of the workspace, above the table, looking
down) captures an intensity and a range image. The arm then pushes with its fingers pointing straight down
(the last links orthogonal to the table) along the table's x axis, from the top of the workspace to its
centre through the object start position, at a fixed speed, and lifts off. From the start of the push the
front camera (also looking down) records colour video until the object has come to rest or the time limit
after the push has passed. Default session: 8 objects × 20 pushes = 160 trials, interleaved (trial ``i``
pushes object ``i mod 8``).

Geometry (metres, table frame): arm base at (-0.30, 0, 0); object start at (-0.07, 0); push from x = -0.19
to x = 0 at 8 mm above the table; the arm waits 0.18 m above the push start.

Topics, frames and rates (physics at 240 Hz; ``fps`` is the video rate, 30 by default; all images and
poses of a camera are in its optical frame, ``stereo_optical`` or ``camera_color_optical``; types are
written without the ``/msg/`` of their full names):

| topic | type | rate | notes |
|---|---|---|---|
| ``/afford/trial`` | afford_msgs/TrialEvent | phase changes | trial_start, pre_capture, action_start, action_end, |
| | | | post_capture, trial_end; the parameters JSON on each |
| ``/tf_static`` | tf2_msgs/TFMessage | once, latched | ``world`` → ``table``, ``stereo_optical``, |
| | | | ``camera_color_optical``, ``arm_base`` |
| ``/stereo/left/image_raw`` | sensor_msgs/Image mono8 | once, pre-push | intensity |
| ``/stereo/depth/image_raw`` | sensor_msgs/Image 16UC1 mm | once, pre-push | registered to the left image, noisy |
| ``/stereo/left/camera_info`` | sensor_msgs/CameraInfo | with the capture | also valid for depth |
| ``/camera/color/image_raw`` | sensor_msgs/Image rgb8 | fps, push to rest | front camera |
| ``/camera/color/camera_info`` | sensor_msgs/CameraInfo | every video frame | |
| ``/joint_states`` | sensor_msgs/JointState | 120 Hz, whole trial | 5 arm joints and 2 fingers |
| ``/arm/ee_pose`` | geometry_msgs/PoseStamped | 120 Hz, whole trial | fingertip centre in ``world`` |
| ``/groundtruth/objects`` | afford_msgs/ObjectState | fps, whole trial | pose and twist in ``world`` |
| ``/groundtruth/stereo/mask`` | sensor_msgs/Image mono8 | with the capture | 255 on the object |
| ``/groundtruth/stereo/depth`` | sensor_msgs/Image 32FC1 m | with the capture | before noise, NaN = no return |
| ``/groundtruth/camera/color/mask`` | sensor_msgs/Image mono8 | every video frame | 255 on the object |

"Push to rest" is from action_start to post_capture: until the object rests or ``time_limit`` has passed
after the push. With ``--image-codec png`` or ``jpeg`` the colour video is ``sensor_msgs/CompressedImage``
(``format`` ``"rgb8; jpeg compressed bgr8"``); ``--render`` picks the render preset
(:data:`recorder.scene.RENDER_PRESETS`), both recorded in the config and the trial's ``render`` metadata.

The ``parameters_json`` of every TrialEvent holds the object and its expected affordance (``roll`` or
``slide``), the push index, the object start pose (table frame), the push line and speed, the video rate and
size, and ``variability``: the level and what the trial drew (:mod:`recorder.variability`,
``assets/variability/ridge2009.yaml``: placement, the object's physics, the push, the arm's drives, exposure
and white balance, the light of its session). ``--variability none`` records the clean rig; ``paper`` (the
default) applies the draw on top of it and adds image noise and a disparity-based stereo range model.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from afford_data import messages
from afford_data.errors import InputError
from afford_data.write_queue import RECORDING_QUEUE_SIZE
from afford_data.writer import RecordingWriter
from recorder import objects
from recorder.arm import Arm
from recorder.episode import Episode, Observer
from recorder.scene import (
    DEFAULT_RENDER,
    Stage,
    StageSpec,
    add_render_arguments,
    check_image_codec,
    placement,
    render_preset,
)
from recorder.sensors import Camera, CameraSpec, DepthNoise
from recorder.session import TrialTask, parse_resolution, record_protocol_session
from recorder.variability import (
    DEFAULT_LEVEL,
    add_variability_argument,
    check_level,
    load_model,
    noisy_colour,
    stereo_depth,
    stream,
    sun,
    vary_object,
)

PROTOCOL = "ridge2009"
AFFORDANCES: dict[str, str] = {
    "book": "slide", "cd_box": "slide", "tea_box": "slide", "drink_carton": "slide",
    "wipes_canister": "roll", "pepsi_can": "roll", "sprite_can": "roll", "tennis_ball_tube": "roll",
}
"""The objects of section 6.1 and what a push does to them."""
FPS_CHOICES = (15, 30, 60)
STATE_RATE = 120
ARM_BASE = (-0.30, 0.0, 0.0)
OBJECT_START = (-0.07, 0.0)
PUSH_START_X, PUSH_END_X, PUSH_HEIGHT = -0.19, 0.0, 0.008
WAIT_HEIGHT = 0.18
APPROACH_SPEED, LIFT_SPEED, LIFT_HEIGHT = 0.10, 0.10, 0.08
SETTLE_S = 0.3
REST_SPEED, REST_SPIN, REST_S = 0.004, 0.05, 0.25
PLACEMENT_SIGMA, YAW_SIGMA_DEG = 0.003, 2.0
STEREO_NOISE = DepthNoise(base=0.0005, quadratic=0.0012, edge_jump=0.01, edge_width=1,
                          edge_hole_probability=0.7, max_range=2.5)
"""Bumblebee-like range noise: about 1 mm at the object, holes along depth edges, nothing beyond 2.5 m."""
FRAMES = {"stereo": "stereo_optical", "front": "camera_color_optical", "table": "table", "arm": "arm_base"}


@dataclass(frozen=True)
class Config:
    """What a session varies: objects, pushes per object, video rate and size, stereo size, depth noise,
    push speed (m/s), the time limit after the push (s), the render preset, how the video is stored and the
    trial-to-trial variability (``none`` or ``paper``)."""

    objects: tuple[str, ...] = tuple(AFFORDANCES)
    pushes: int = 20
    fps: int = 30
    resolution: tuple[int, int] = (640, 480)
    stereo_resolution: tuple[int, int] = (640, 480)
    depth_noise: bool = True
    push_speed: float = 0.15
    time_limit: float = 6.0
    compression: str = "zstd"
    render: str = DEFAULT_RENDER
    image_codec: str = "raw"
    variability: str = DEFAULT_LEVEL

    @property
    def trials(self) -> int:
        """Trials in the session."""
        return len(self.objects) * self.pushes

    def trial(self, index: int) -> tuple[str, int]:
        """(object id, push index) of trial ``index``: objects interleaved, so any prefix covers them all."""
        return self.objects[index % len(self.objects)], index // len(self.objects)

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (the form stored in session.json and passed to trials)."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Config:
        """The inverse of :meth:`to_json` (a config without ``variability`` was recorded before the model: none)."""
        return cls(**{"variability": "none", **data, "objects": tuple(data["objects"]),
                      "resolution": tuple(data["resolution"]), "stereo_resolution": tuple(data["stereo_resolution"])})

    def validate(self) -> Config:
        """This config, or InputError naming what is wrong."""
        for object_id in self.objects:
            objects.get(object_id)
            if object_id not in AFFORDANCES:
                raise InputError(f"object {object_id!r} is not one of the ridge2009 objects: {', '.join(AFFORDANCES)}")
        if not self.objects:
            raise InputError("--objects needs at least one object id")
        if len(set(self.objects)) != len(self.objects):
            raise InputError(f"--objects lists an object twice: {','.join(self.objects)}")
        if self.pushes < 1:
            raise InputError(f"--pushes must be at least 1, got {self.pushes}")
        if self.fps not in FPS_CHOICES:
            raise InputError(f"--fps must be one of {', '.join(map(str, FPS_CHOICES))}, got {self.fps}")
        for name, (width, height) in (("--resolution", self.resolution), ("stereo resolution", self.stereo_resolution)):
            if not (16 <= width <= 4096 and 16 <= height <= 4096):
                raise InputError(f"{name} must be between 16x16 and 4096x4096, got {width}x{height}")
        if not 0.02 <= self.push_speed <= 0.5:
            raise InputError(f"--push-speed must be between 0.02 and 0.5 m/s, got {self.push_speed}")
        if not 0.5 <= self.time_limit <= 60:
            raise InputError(f"--time-limit must be between 0.5 and 60 s, got {self.time_limit}")
        render_preset(self.render)
        check_image_codec(self.image_codec)
        check_level(self.variability, PROTOCOL)
        return self


DEFAULT = Config()
QUICK = Config(pushes=1, fps=15, resolution=(320, 240), stereo_resolution=(320, 240))
"""All eight objects once, small images, 15 frames/s: tests and the demo (still waits for rest)."""


# --- command line ------------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The protocol's options of ``afford record ridge2009``."""
    group = parser.add_argument_group("ridge2009 options")
    group.add_argument("--objects", metavar="IDS",
                       help=f"comma-separated object ids (default all: {','.join(AFFORDANCES)})")
    group.add_argument("--pushes", type=int, metavar="N", help="pushes per object (default 20, --quick 1)")
    group.add_argument("--fps", type=int, choices=FPS_CHOICES, help="video frames per second (default 30, --quick 15)")
    group.add_argument("--resolution", metavar="WxH",
                       help="video and stereo image size (default 640x480, --quick 320x240)")
    group.add_argument("--depth-noise", choices=("on", "off"), help="range noise on the stereo depth (default on)")
    group.add_argument("--push-speed", type=float, metavar="M/S", help="push speed in m/s (default 0.15)")
    group.add_argument("--time-limit", type=float, metavar="S",
                       help="seconds after the push to wait for the object to rest (default 6)")
    add_render_arguments(group)
    add_variability_argument(group)


def make_config(*, quick: bool = False, objects: str | Sequence[str] | None = None, pushes: int | None = None,
                fps: int | None = None, resolution: str | tuple[int, int] | None = None,
                depth_noise: str | bool | None = None, push_speed: float | None = None,
                time_limit: float | None = None, render: str | None = None,
                image_codec: str | None = None, variability: str | None = None) -> Config:
    """The session config from the protocol options (None = the default, or the --quick default)."""
    config = QUICK if quick else DEFAULT
    changes: dict[str, Any] = {}
    if objects is not None:
        ids = objects.split(",") if isinstance(objects, str) else list(objects)
        changes["objects"] = tuple(i.strip() for i in ids if i.strip())
    if pushes is not None:
        changes["pushes"] = int(pushes)
    if fps is not None:
        changes["fps"] = int(fps)
    if resolution is not None:
        size = parse_resolution(resolution) if isinstance(resolution, str) else tuple(resolution)
        changes["resolution"] = changes["stereo_resolution"] = size
    if depth_noise is not None:
        changes["depth_noise"] = depth_noise if isinstance(depth_noise, bool) else depth_noise == "on"
    if push_speed is not None:
        changes["push_speed"] = float(push_speed)
    if time_limit is not None:
        changes["time_limit"] = float(time_limit)
    if render is not None:
        changes["render"] = render
    if image_codec is not None:
        changes["image_codec"] = image_codec
    if variability is not None:
        changes["variability"] = variability
    return replace(config, **changes).validate()


def record_session(out: Path, *, seed: int = 0, workers: int = 1, executor: str = "local",
                   address: str | None = None, quick: bool = False, **options: Any) -> Path:
    """Record (or resume) a ridge2009 session into ``out``; returns the session directory."""
    return record_protocol_session(out, PROTOCOL, make_config, seed=seed, workers=workers, executor=executor,
                                   address=address, quick=quick, options=options)


def nominal_rates(config: dict[str, Any]) -> dict[str, float]:
    """The rate (Hz) of each periodic topic of a session with ``config``, for ``afford doctor``'s gap check."""
    fps = float(config.get("fps", DEFAULT.fps))
    return {"/camera/color/image_raw": fps, "/camera/color/camera_info": fps, "/groundtruth/objects": fps,
            "/joint_states": float(STATE_RATE), "/arm/ee_pose": float(STATE_RATE)}



# --- the push ----------------------------------------------------------------------------------------


def stereo_camera(config: Config) -> CameraSpec:
    """The Bumblebee-like stereo camera: right of the workspace (-y), above the table, looking down."""
    width, height = config.stereo_resolution
    return CameraSpec("stereo", FRAMES["stereo"], width, height, fovx_deg=45.0, eye=(0.05, -0.55, 0.75),
                      target=(-0.07, 0.0, 0.0), mode="mono8")


def front_camera(config: Config) -> CameraSpec:
    """The Flea-like colour video camera: in front of the workspace (+x), looking down along -x."""
    width, height = config.resolution
    return CameraSpec("front", FRAMES["front"], width, height, fovx_deg=55.0, eye=(1.05, 0.0, 0.80),
                      target=(0.15, 0.0, 0.0), mode="rgb8", depth=False)


class Push(Episode):
    """One push of one object on a fresh stage; ``render=False`` runs the physics alone (no cameras).

    The trial's variability is drawn from its own generators (``seed``'s ``draw`` stream; the light from trial
    ``index``'s lighting session of ``session_seed``, or the trial's own draw without one), so the rig's own
    placement noise and everything drawn before the model existed stay as they were."""

    def __init__(self, config: Config, object_id: str, seed: int, *, render: bool = True,
                 session_seed: int | None = None, index: int = 0) -> None:
        self.config = config
        self.model = load_model(PROTOCOL, config.variability)
        lighting = None if session_seed is None else self.model.session_generator(session_seed, index)
        self.draw = self.model.draw(stream(seed, "draw"), lighting)
        self.sensing_rng = stream(seed, "sensing")
        draw = self.draw
        self.spec = vary_object(objects.get(object_id), draw)
        self.rng = np.random.default_rng(seed)
        stage = StageSpec()
        light = sun(stage.sun_direction, stage.sun_colour, stage.ambient, draw)
        self.stage = Stage(replace(stage, **light), render=render, preset=render_preset(config.render))
        self.arm = Arm(self.stage, ARM_BASE, stiffness_scale=draw["arm.stiffness_scale"])
        # Centred at the start position, a hair above the table so it settles onto it.
        start = (OBJECT_START[0] + draw["placement.dx_m"], OBJECT_START[1] + draw["placement.dy_m"],
                 self.spec.rest_height + 0.0005)
        self.start_pose = placement(start, np.deg2rad(draw["placement.dyaw_deg"]), self.rng,
                                    position_sigma=PLACEMENT_SIGMA, yaw_sigma_deg=YAW_SIGMA_DEG)
        self.object = self.stage.add_object(self.spec, self.start_pose)
        self.body = objects.body_of(self.object)
        self.stereo = Camera(self.stage, stereo_camera(config)) if render else None
        self.front = Camera(self.stage, front_camera(config)) if render else None
        line = np.array([0.0, draw["push.line_dy_m"], PUSH_HEIGHT + draw["push.height_dz_m"]])
        self.push_start = np.array([PUSH_START_X, 0.0, 0.0]) + line
        self.push_end = np.array([PUSH_END_X, 0.0, 0.0]) + line
        self.push_speed = config.push_speed * draw["push.speed_scale"]
        self.arm.place(tuple(np.add(self.push_start, [0.0, 0.0, WAIT_HEIGHT])))
        self.phase = "trial_start"

    def parameters(self) -> dict[str, Any]:
        """The trial's parameters for ``/afford/trial``."""
        return {
            "affordance": AFFORDANCES[self.spec.id],
            "object_start": {"position": _rounded(self.start_pose.p), "quaternion_wxyz": _rounded(self.start_pose.q),
                             "frame": "table"},
            "push": {"start": _rounded(self.push_start), "end": _rounded(self.push_end), "frame": "table",
                     "speed": round(self.push_speed, 9), "tool": "fingers down, last links orthogonal to the table"},
            "video": {"fps": self.config.fps, "width": self.config.resolution[0],
                      "height": self.config.resolution[1]},
            "variability": {"level": self.config.variability, "draw": self.draw},
        }

    def run(self, observer: Observer) -> None:
        """Settle, capture, push, wait for rest; ``observer`` sees every phase and step."""
        stage = self.stage
        self._enter("trial_start", observer)
        self._steps(stage.steps_for(SETTLE_S), observer)
        self._enter("pre_capture", observer)
        self.arm.move_line(tuple(self.push_start), APPROACH_SPEED)
        self._until(lambda: self.arm.idle, observer)
        self._enter("action_start", observer)
        self.arm.move_line(tuple(self.push_end), self.push_speed)
        self._until(lambda: self.arm.idle, observer)
        self._enter("action_end", observer)
        self.arm.move_line(tuple(np.add(self.push_end, [0.0, 0.0, LIFT_HEIGHT])), LIFT_SPEED)
        limit = stage.steps + stage.steps_for(self.config.time_limit)
        still, needed = 0, stage.steps_for(REST_S)
        while stage.steps < limit and not (self.arm.idle and still >= needed):
            self._steps(1, observer)
            still = still + 1 if self.at_rest() else 0
        self._enter("post_capture", observer)
        self._enter("trial_end", observer)

    def at_rest(self) -> bool:
        """Whether the object is (nearly) still."""
        if self.body.is_sleeping:
            return True
        speed = float(np.linalg.norm(self.body.linear_velocity))
        spin = float(np.linalg.norm(self.body.angular_velocity))
        return speed < REST_SPEED and spin < REST_SPIN


# --- recording ---------------------------------------------------------------------------------------


class McapLog:
    """The observer that writes a push to MCAP along the topic table above.

    A video frame renders while physics steps on: its pictures are read back just before the next capture
    or phase, and what was written meanwhile is held until the frame's messages are written, so the file
    holds the messages in the order of the events (the renderer works from the state the capture saw).
    """

    def __init__(self, writer: RecordingWriter, task: TrialTask, push: Push) -> None:
        self.writer = writer
        self.task = task
        self.object_id = push.spec.id
        self.push_index = push.config.trial(task.index)[1]
        self.parameters = json.dumps({"push_index": self.push_index, **push.parameters()}, sort_keys=True)
        rate = round(1.0 / push.stage.spec.timestep)  # 240 Hz: every FPS_CHOICES rate and STATE_RATE divide it
        self.video_every, self.state_every = rate // push.config.fps, rate // STATE_RATE
        self.video = False
        self.frames = 0
        self.noise = STEREO_NOISE if push.config.depth_noise else DepthNoise()
        stereo = push.model.sensor("stereo")
        self.stereo_noise = replace(stereo, focal_px=push.stereo.fx) if stereo and push.config.depth_noise else None
        """The stereo range model of the ``paper`` level (replacing :data:`STEREO_NOISE`), or None."""
        self.colour = {name: spec.for_trial(push.draw, prefix) for name, prefix in (("camera", "camera"),
                                                                                   ("stereo_intensity", "stereo"))
                       if (spec := push.model.sensor(name)) is not None}
        """Image noise per camera (``camera``: the front video; ``stereo_intensity``), empty when clean."""
        self.codec = push.config.image_codec
        self._frame_at: int | None = None
        """Log time of the video frame being rendered, whose messages are not yet written."""
        self._held: list[tuple[str, Any, int]] = []

    def event(self, push: Push, phase: str) -> None:
        now = push.stage.time_ns
        self._finish_frame(push)
        if phase == "trial_start":
            self._static_transforms(push, now)
        self.writer.write("/afford/trial", messages.trial_event(
            now, protocol=PROTOCOL, session=self.task.session, trial_index=self.task.index, phase=phase,
            object_id=self.object_id, action="push", seed=self.task.seed, parameters_json=self.parameters), now)
        if phase == "pre_capture":
            self._stereo(push, now)
        if phase == "action_start":
            self.video = True
            self._frame(push, now)
        if phase == "post_capture":
            self.video = False

    def stepped(self, push: Push) -> None:
        steps, now = push.stage.steps, push.stage.time_ns
        if steps % self.state_every == 0:
            self._write("/joint_states", push.arm.joint_state(now), now)
            self._write("/arm/ee_pose", push.arm.ee_pose_message(now), now)
        if steps % self.video_every == 0:
            self._object_state(push, now)
            if self.video:
                self._frame(push, now)

    def _static_transforms(self, push: Push, now: int) -> None:
        stage = push.stage
        transforms = [
            messages.transform_stamped(now, "world", FRAMES["table"], stage.table_pose.p, stage.table_pose.q),
            push.stereo.transform(now),
            push.front.transform(now),
            messages.transform_stamped(now, "world", FRAMES["arm"], push.arm.base_pose.p, push.arm.base_pose.q),
        ]
        self.writer.write("/tf_static", messages.tf_message(transforms), now)

    def _object_state(self, push: Push, now: int) -> None:
        pose = push.object.pose
        state = messages.msg_class("afford_msgs/msg/ObjectState")(
            header=messages.header(now, "world"), object_id=self.object_id, pose=messages.pose(pose.p, pose.q),
            twist=messages.msg_class("geometry_msgs/msg/Twist")(
                linear=_vector3(push.body.linear_velocity), angular=_vector3(push.body.angular_velocity)))
        self._write("/groundtruth/objects", state, now)

    def _write(self, topic: str, message: Any, now: int) -> None:
        """Write now, or after the frame being rendered."""
        if self._frame_at is None:
            self.writer.write(topic, message, now)
        else:
            self._held.append((topic, message, now))

    def _stereo(self, push: Push, now: int) -> None:
        camera, frame = push.stereo, FRAMES["stereo"]
        camera.capture()
        truth = camera.depth()
        if self.stereo_noise is None:
            noisy = self.noise.apply(truth, push.rng)
        else:
            noisy = stereo_depth(truth, push.sensing_rng, self.stereo_noise)
        write = self.writer.write
        write("/stereo/left/image_raw", messages.image_from_array(self._seen(push, "stereo_intensity", camera.image()),
                                                                  "mono8", now, frame), now)
        write("/stereo/depth/image_raw",
              messages.image_from_array(messages.metres_to_depth_mm(noisy), "16UC1", now, frame), now)
        write("/stereo/left/camera_info", camera.camera_info(now), now)
        write("/groundtruth/stereo/mask", messages.image_from_array(camera.mask(push.object), "mono8", now, frame),
              now)
        write("/groundtruth/stereo/depth", messages.image_from_array(truth, "32FC1", now, frame), now)

    def _frame(self, push: Push, now: int) -> None:
        self._finish_frame(push)
        push.front.capture()
        self._frame_at = now
        self.frames += 1

    def _finish_frame(self, push: Push) -> None:
        """Write the frame being rendered (waiting for its pictures), then what was held behind it."""
        if self._frame_at is None:
            return
        camera, frame, now, write = push.front, FRAMES["front"], self._frame_at, self.writer.write
        write("/camera/color/image_raw",
              messages.image_message(self._seen(push, "camera", camera.image()), "rgb8", now, frame, self.codec), now)
        write("/camera/color/camera_info", camera.camera_info(now), now)
        write("/groundtruth/camera/color/mask",
              messages.image_from_array(camera.mask(push.object), "mono8", now, frame), now)
        self._frame_at = None
        for topic, message, time_ns in self._held:
            write(topic, message, time_ns)
        self._held.clear()

    def _seen(self, push: Push, camera: str, image: np.ndarray) -> np.ndarray:
        """``image`` as ``camera`` reads it: with its noise, exposure and white balance at level ``paper``."""
        spec = self.colour.get(camera)
        return image if spec is None else noisy_colour(image, push.sensing_rng, spec)


def _rounded(values: Any) -> list[float]:
    return [round(float(v), 6) for v in values]


def _vector3(values: Any) -> Any:
    x, y, z = (float(v) for v in values)
    return messages.msg_class("geometry_msgs/msg/Vector3")(x=x, y=y, z=z)


def record_trial(task: TrialTask) -> dict[str, Any]:
    """Record trial ``task.index`` to ``task.path``; returns its summary for session.json."""
    config = Config.from_json(dict(task.config))
    object_id, push_index = config.trial(task.index)
    push = Push(config, object_id, task.seed, session_seed=task.session_seed, index=task.index)
    metadata = {**task.metadata(), "render": render_preset(config.render).metadata()}
    with RecordingWriter(task.path, compression=config.compression, metadata=metadata,
                         queue_size=RECORDING_QUEUE_SIZE) as writer:
        log = McapLog(writer, task, push)
        push.run(log)
    return {"object": object_id, "push": push_index, "seed": task.seed, "video_frames": log.frames,
            "duration_s": round(push.stage.time_s, 6)}
