"""mar2015: the tool-pulling experiment of Mar, Tikhanoff, Metta & Natale (ICRA 2015), sections II-A to II-C.

A hand holds one of seven tools of a tool set (:mod:`recorder.tools`, ``--tool-set``): ``ours`` (``stick``,
``hook``, ``crook``, ``double_hook``, ``rake``, ``fork``, ``blade``; datasets v1) or ``paper`` (the default
since datasets v2: the authors' simulated ``flatTop``, ``Stick``, ``Lstick``, ``hoe``, ``rake``, ``hook``,
``hoe2`` with their grasp and 5 cm, 1 kg cube), in one of three grasps (``left``, ``front``, ``right``): 21
tool-poses. The hand and its tool are one dynamic body driven with finite stiffness (:mod:`recorder.hand`);
the robot's eye is a camera in its head at the near edge of the table. A trial is one affordance vector:

1. **Tool view.** The hand brings the tool before the eye in a view pose whose position and orientation are
   randomised a little (seeded), the eye turns to it and captures one image; the hand centre and the
   tooltip (known from the kinematics) are published in the eye's optical frame.
2. **Eleven pulls**, approach offsets −5 … +5 cm in 1 cm steps (+ is to the robot's left). For each, the eye
   (turned back to the table) captures the cube; the hand moves the tooltip above the point 3 cm behind
   the cube's tracked position (the true one plus tracker noise) plus the offset (``ours``: 10 cm above,
   the tool upright; ``paper``: 5 cm, the handle horizontal), lowers it (``ours``: to just above the table;
   ``paper``: to 5 − |offset|/2 cm), a tool that comes down on the cube pressing on it through contact,
   drags it 20 cm towards the robot, lifts it and moves back out of sight. When the cube has come to rest
   the eye captures it again, and the cube is put back near its home position.

Only the tool view and the before/after cube images are rendered; physics runs unrendered in between. The
effect of a pull is the cube's planar displacement (spec §6.1), measured by the converter from the images.

Geometry (metres, ``table`` frame: origin at the workspace centre on the table surface, z up, x away from
the robot, y to its left): eye at (-0.50, 0, 0.40); cube (``ours`` 3.5 cm, 40 g) home at (0, 0) plus 1 cm seeded
jitter per trial; the hand rests at (-0.30, -0.45, 0.50), out of the eye's view.

Topics (``camera_left_optical`` is the eye's optical frame, which moves as the head turns; types written
without the ``/msg/`` of their full names):

| topic | type | when | notes |
|---|---|---|---|
| ``/afford/trial`` | afford_msgs/TrialEvent | phase changes | trial_start, tool_view, then per pull pre_capture, |
| | | | action_start, action_end, post_capture; trial_end |
| ``/tf_static`` | tf2_msgs/TFMessage | once, latched | ``world`` → ``table``; ``hand`` → ``tooltip`` |
| ``/tf`` | tf2_msgs/TFMessage | 30 Hz and each capture | ``world`` → ``hand``; at captures also |
| | | | ``world`` → ``camera_left_optical`` |
| ``/camera/left/image_raw`` | sensor_msgs/Image rgb8 | tool view, before and after each pull | the eye |
| ``/camera/left/camera_info`` | sensor_msgs/CameraInfo | with each image | |
| ``/hand/pose`` | geometry_msgs/PoseStamped | with the tool view | hand centre in ``camera_left_optical`` |
| ``/tool/tooltip`` | geometry_msgs/PoseStamped | with the tool view | tooltip (tool frame) in ``camera_left_optical`` |
| ``/groundtruth/cube`` | afford_msgs/ObjectState | 30 Hz and each capture | pose and twist in ``world`` |
| ``/groundtruth/camera/left/mask`` | sensor_msgs/Image mono8 | with each image | 255 on the tool (tool view) or |
| | | | the cube (cube images) |

With ``--image-codec png`` or ``jpeg`` the eye's images are ``sensor_msgs/CompressedImage``; ``--render``
picks the render preset (:data:`recorder.scene.RENDER_PRESETS`).

The ``parameters_json`` of every TrialEvent holds the tool set, the tool (and its description), the pose, ``tool_pose``,
the eleven offsets (m), the cube's size and home (table frame), the behind and drag distances, the pull
speed, the trial's grasp turn (``grasp_turn_deg``, also in ``hand`` → ``tooltip``) and the image size;
the events of a pull add ``pull`` (0 … 10) and ``offset_m``.

Default session: 7 tools × 3 poses × 27 trials = 567 trials, the paper's 567 affordance vectors, interleaved
(trial ``i`` is tool-pose ``i mod 21``, tool-major; v1 had 20 per tool-pose). ``--quick``: ``Stick``, ``hook``
and ``rake`` (``ours``: ``stick``, ``hook``, ``rake``) in all three poses once, 320×240.
Two noises vary the trials beyond the view pose and the cube's placement: ``--tracker-noise`` (sigma of
the aimed-at cube position, default 2 mm) and ``--grasp-turn`` (sigma of how far each hand-over turns the
tool about its handle, default 0°: the paper's simulator fixes the grasp; the tooltip stays put either way).
``docs/mar2015-categories/`` measures what they do to the discovered categories. ``--variability paper`` (the
default; :mod:`recorder.variability`, ``assets/variability/mar2015.yaml``) adds on top of them the cube's
physics, a reaching error (a bias per trial and a jitter per pull, the pull events' ``reach_error_m``), the
pull speed, a further grasp turn, the compliance of the hand's drive, the eye's exposure, white balance and
image noise, and the light of the trial's session; the trial parameters' ``variability`` holds the draw;
``none`` records the clean rig.

The closed loop uses :func:`perform_pull`: one pull of a tool-pose from a chosen offset on a fresh,
unrendered stage, returning the cube's displacement.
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
from afford_data.executors import Executor
from afford_data.write_queue import RECORDING_QUEUE_SIZE
from afford_data.writer import RecordingWriter
from recorder import objects, tools
from recorder.episode import Episode, Observer
from recorder.hand import Hand
from recorder.scene import DEFAULT_RENDER, Stage, StageSpec, add_render_arguments, check_image_codec, render_preset
from recorder.sensors import Camera, CameraSpec
from recorder.session import TrialTask, parse_resolution, record_protocol_session
from recorder.tools import DEFAULT_TOOL_SET
from recorder.variability import (
    DEFAULT_LEVEL,
    add_variability_argument,
    check_level,
    load_model,
    noisy_colour,
    stream,
    sun,
    vary_object,
)

PROTOCOL = "mar2015"
OFFSETS_M: tuple[float, ...] = tuple(round(cm / 100.0, 2) for cm in range(-5, 6))
"""The eleven lateral approach offsets of a trial (m; + is to the robot's left)."""
TOOL_NAMES: tuple[str, ...] = tuple(tools.TOOL_SETS[tools.DEFAULT_TOOL_SET].tools)
POSE_NAMES: tuple[str, ...] = tuple(tools.POSES)
QUICK_TOOLS = tools.TOOL_SETS[tools.DEFAULT_TOOL_SET].quick
CUBE_HOME = (0.0, 0.0)
CUBE_JITTER, CUBE_YAW_DEG = 0.01, 5.0
"""Per-trial placement noise of the cube home: position sigma (m) and yaw sigma (degrees)."""
PUT_BACK_JITTER, PUT_BACK_YAW_DEG = 0.003, 3.0
TRACKER_NOISE = 0.002
"""Default sigma (m) of the tracked cube position the approach aims at (``Config.tracker_noise``)."""
BEHIND, DRAG = 0.03, 0.20
"""The tooltip aims this far beyond the tracked cube centre and drags this far towards the robot (m); the
heights of the approach and the drag are the tool set's (:class:`recorder.tools.ToolSet`)."""
TRANSIT_SPEED, LOWER_SPEED, LIFT_SPEED = 0.5, 0.08, 0.15
SETTLE_S, REST_SPEED, REST_SPIN, REST_S, MAX_WAIT_S = 0.2, 0.002, 0.05, 0.1, 1.5
STATE_RATE = 30
EYE = (-0.50, 0.0, 0.40)
TABLE_GAZE = (-0.08, 0.0, 0.0)
FOVX_DEG = 60.0
REST = (-0.30, -0.45, 0.50)
"""Hand centre between actions (table frame): to the robot's right, above and out of the eye's view."""
VIEW_DISTANCE, VIEW_ELEVATION_DEG, VIEW_TILT_DEG, VIEW_TURN_DEG = 0.36, 35.0, 55.0, 30.0
"""Tool view: the tool's middle this far from the eye, that much above the horizon; the handle at that angle
to the gaze (the hand nearer the eye), the front-grasp end-effector turned that much from the gaze."""
VIEW_JITTER, VIEW_JITTER_DEG = 0.015, 4.0
FRAMES = {"table": "table", "eye": "camera_left_optical", "hand": "hand", "tooltip": "tooltip"}


@dataclass(frozen=True)
class Config:
    """What a session varies: tools, poses, trials per tool-pose, image size, pull speed (m/s), and the two
    noises of a trial: ``grasp_turn_deg``, the sigma (degrees) of how far each hand-over turns the tool about
    its handle away from the grasp's nominal orientation (0: every trial holds it exactly; the tooltip stays
    put either way), and ``tracker_noise``, the sigma (m) of the cube position each approach aims at; and the
    render preset and how the eye's images are stored; ``tool_set`` names the tools, grasps and cube
    (:data:`recorder.tools.TOOL_SETS`); ``variability`` the trial-to-trial variability (``none`` or ``paper``)."""

    tools: tuple[str, ...] = TOOL_NAMES
    poses: tuple[str, ...] = POSE_NAMES
    trials_per_pose: int = 27
    resolution: tuple[int, int] = (640, 480)
    pull_speed: float = 0.15
    compression: str = "zstd"
    grasp_turn_deg: float = 0.0
    tracker_noise: float = TRACKER_NOISE
    render: str = DEFAULT_RENDER
    image_codec: str = "raw"
    tool_set: str = DEFAULT_TOOL_SET
    variability: str = DEFAULT_LEVEL

    @property
    def tool_poses(self) -> list[tuple[str, str]]:
        """Every (tool, pose), tool-major."""
        return [(tool, pose) for tool in self.tools for pose in self.poses]

    @property
    def trials(self) -> int:
        """Trials in the session."""
        return len(self.tool_poses) * self.trials_per_pose

    def trial(self, index: int) -> tuple[str, str, int]:
        """(tool, pose, repetition) of trial ``index``: tool-poses interleaved, so any prefix covers them all."""
        tool, pose = self.tool_poses[index % len(self.tool_poses)]
        return tool, pose, index // len(self.tool_poses)

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (the form stored in session.json and passed to trials)."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Config:
        """The inverse of :meth:`to_json` (a config without ``variability`` was recorded before the model: none;
        one without ``tool_set`` before the paper's tools existed: ours)."""
        return cls(**{"variability": "none", "tool_set": "ours", **data, "tools": tuple(data["tools"]),
                      "poses": tuple(data["poses"]),
                      "resolution": tuple(data["resolution"])})

    def validate(self) -> Config:
        """This config, or InputError naming what is wrong."""
        for name, values in (("--tools", self.tools), ("--poses", self.poses)):
            if not values:
                raise InputError(f"{name} needs at least one name")
            if len(set(values)) != len(values):
                raise InputError(f"{name} lists a name twice: {','.join(values)}")
        tool_set = tools.tool_set(self.tool_set)
        for tool in self.tools:
            tool_set.get(tool)
        for pose in self.poses:
            tools.grasp_yaw(pose)
        if self.trials_per_pose < 1:
            raise InputError(f"--trials-per-pose must be at least 1, got {self.trials_per_pose}")
        width, height = self.resolution
        if not (64 <= width <= 4096 and 48 <= height <= 4096):
            raise InputError(f"--resolution must be between 64x48 and 4096x4096, got {width}x{height}")
        if not 0.02 <= self.pull_speed <= 0.5:
            raise InputError(f"--pull-speed must be between 0.02 and 0.5 m/s, got {self.pull_speed}")
        if not 0.0 <= self.grasp_turn_deg <= 45.0:
            raise InputError(f"--grasp-turn must be between 0 and 45 degrees, got {self.grasp_turn_deg}")
        if not 0.0 <= self.tracker_noise <= 0.03:
            raise InputError(f"--tracker-noise must be between 0 and 0.03 m, got {self.tracker_noise}")
        render_preset(self.render)
        check_image_codec(self.image_codec)
        check_level(self.variability, PROTOCOL)
        return self


DEFAULT = Config()
QUICK = Config(tools=QUICK_TOOLS, trials_per_pose=1, resolution=(320, 240))
"""Three tools in all three poses once, small images: tests and the demo."""
QUICK_REPRODUCTION: dict[str, Any] = {"trials_per_pose": 3}
"""Options of ``afford reproduce mar2015 --quick`` beyond ``--quick``: the prediction split needs a test trial
in every tool-pose (3 trials: 2 train, 1 test)."""


# --- command line ------------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The protocol's options of ``afford record mar2015``."""
    group = parser.add_argument_group("mar2015 options")
    group.add_argument("--tools", metavar="NAMES", help="comma-separated tools of the tool set (default all; "
                                                        "--quick: " + "; ".join(
                                                            f"{s.name} {','.join(s.quick)}"
                                                            for s in tools.TOOL_SETS.values()) + ")")
    group.add_argument("--tool-set", metavar="NAME",
                       help="paper: the authors' seven simulated tools, their grasp and their 5 cm, 1 kg cube; "
                            "ours: our own seven, with which datasets v1 were recorded "
                            f"(default {tools.DEFAULT_TOOL_SET})")
    group.add_argument("--poses", metavar="NAMES",
                       help=f"comma-separated grasps (default all: {','.join(tools.POSES)})")
    group.add_argument("--trials-per-pose", type=int, metavar="N",
                       help="trials (affordance vectors) per tool-pose "
                            "(default 27: the paper's 567 vectors; --quick 1)")
    group.add_argument("--resolution", metavar="WxH", help="eye image size (default 640x480, --quick 320x240)")
    group.add_argument("--pull-speed", type=float, metavar="M/S", help="drag speed in m/s (default 0.15)")
    group.add_argument("--grasp-turn", type=float, metavar="DEG",
                       help="sigma of each hand-over's turn of the tool about its handle (default 0)")
    group.add_argument("--tracker-noise", type=float, metavar="M",
                       help=f"sigma of the cube position each approach aims at (default {TRACKER_NOISE})")
    add_render_arguments(group)
    add_variability_argument(group)


def make_config(*, quick: bool = False, tools: str | Sequence[str] | None = None,
                poses: str | Sequence[str] | None = None, trials_per_pose: int | None = None,
                resolution: str | tuple[int, int] | None = None, pull_speed: float | None = None,
                grasp_turn: float | None = None, tracker_noise: float | None = None, render: str | None = None,
                image_codec: str | None = None, tool_set: str | None = None,
                variability: str | None = None) -> Config:
    """The session config from the protocol options (None = the default, or the --quick default; without
    ``tools``, those of the tool set)."""
    config = QUICK if quick else DEFAULT
    changes: dict[str, Any] = {}
    if tool_set is not None:
        chosen = _tool_set(tool_set)
        changes.update(tool_set=tool_set, tools=chosen.quick if quick else tuple(chosen.tools))
    if tools is not None:
        changes["tools"] = _names(tools)
    if poses is not None:
        changes["poses"] = _names(poses)
    if trials_per_pose is not None:
        changes["trials_per_pose"] = int(trials_per_pose)
    if resolution is not None:
        changes["resolution"] = parse_resolution(resolution) if isinstance(resolution, str) else tuple(resolution)
    if pull_speed is not None:
        changes["pull_speed"] = float(pull_speed)
    if grasp_turn is not None:
        changes["grasp_turn_deg"] = float(grasp_turn)
    if tracker_noise is not None:
        changes["tracker_noise"] = float(tracker_noise)
    if render is not None:
        changes["render"] = render
    if image_codec is not None:
        changes["image_codec"] = image_codec
    if variability is not None:
        changes["variability"] = variability
    return replace(config, **changes).validate()


def record_session(out: Path, *, seed: int = 0, workers: int = 1, executor: str = "local",
                   address: str | None = None, quick: bool = False, pool: Executor | None = None,
                   **options: Any) -> Path:
    """Record (or resume) a mar2015 session into ``out`` (on ``pool`` when given: the closed loop records
    its 21 sessions on one); returns the session directory."""
    return record_protocol_session(out, PROTOCOL, make_config, seed=seed, workers=workers, executor=executor,
                                   address=address, quick=quick, options=options, pool=pool)


def _tool_set(name: str) -> tools.ToolSet:
    """:func:`recorder.tools.tool_set` (``make_config``'s ``tools`` argument hides the module)."""
    return tools.tool_set(name)


def _names(value: str | Sequence[str]) -> tuple[str, ...]:
    names = value.split(",") if isinstance(value, str) else list(value)
    return tuple(name.strip() for name in names if name.strip())



# --- the experiment ----------------------------------------------------------------------------------


class Unobserved:
    """An observer that watches nothing (the closed loop's pulls)."""

    def event(self, trial: Trial, phase: str) -> None:
        """Ignore the phase."""

    def stepped(self, trial: Trial) -> None:
        """Ignore the step."""


def eye_camera(config: Config) -> CameraSpec:
    """The robot's left eye, in its head at the near edge of the table, looking at the workspace."""
    width, height = config.resolution
    return CameraSpec("eye", FRAMES["eye"], width, height, fovx_deg=FOVX_DEG, eye=EYE, target=TABLE_GAZE,
                      depth=False)


class Trial(Episode):
    """One tool-pose on a fresh stage: a tool view and pulls; ``render=False`` runs the physics alone."""

    def __init__(self, config: Config, tool: str, pose: str, seed: int, *, render: bool = True,
                 session_seed: int | None = None, index: int = 0) -> None:
        self.config = config
        self.tool_set = tools.tool_set(config.tool_set)
        self.tool = self.tool_set.get(tool)
        self.pose = pose
        self.rng = np.random.default_rng(seed)
        # The variability draws from its own generators (the light from trial ``index``'s session of
        # ``session_seed``, or the trial's draw without one), so the rig's own noises stay as they were.
        self.model = load_model(PROTOCOL, config.variability)
        lighting = None if session_seed is None else self.model.session_generator(session_seed, index)
        self.draw = draw = self.model.draw(stream(seed, "draw"), lighting)
        self.reach_rng, self.sensing_rng = stream(seed, "reach"), stream(seed, "sensing")
        self.reach_bias = np.array([draw["reach.bias_x_m"], draw["reach.bias_y_m"], 0.0])
        self.reach_error = np.zeros(3)
        """The reaching error of the current pull (table axes, m): the trial's bias plus the pull's jitter, both
        horizontal (the robot knows the table's height; assets/variability/mar2015.yaml)."""
        self.pull_speed = config.pull_speed * draw["pull.speed_scale"]
        stage = StageSpec()
        light = sun(stage.sun_direction, stage.sun_colour, stage.ambient, draw)
        self.stage = Stage(replace(stage, **light), render=render, preset=render_preset(config.render))
        self.cube_spec = vary_object(cube_spec(self.tool_set), draw, prefix="cube")
        self.cube = objects.build(self.stage.scene, self.cube_spec, render=render)
        self.cube_body = objects.body_of(self.cube)
        self.home = self._placement(CUBE_HOME, CUBE_JITTER, CUBE_YAW_DEG)
        self._put_cube(self.home)
        # Drawn only when it varies, so sessions recorded before the option existed resume unchanged.
        self.grasp_turn_deg = float(self.rng.normal(0.0, config.grasp_turn_deg)) if config.grasp_turn_deg else 0.0
        self.grasp_turn_deg += draw["grasp.turn_deg"]
        self.hand = Hand(self.stage, self.tool, pose, turn_deg=self.grasp_turn_deg, render=render,
                         tool_set=self.tool_set, stiffness_scale=(draw["hand.linear_stiffness_scale"],
                                                                  draw["hand.angular_stiffness_scale"]))
        self.hand.place(self._rest())
        self.eye = Camera(self.stage, eye_camera(config)) if render else None
        self.phase = "trial_start"
        self.pull_index: int | None = None
        self.offset: float | None = None
        self.displacements: list[float] = []

    # --- parameters ---------------------------------------------------------------------------------

    def parameters(self) -> dict[str, Any]:
        """The trial's parameters for ``/afford/trial``."""
        return {
            "tool": self.tool.name, "tool_description": self.tool.description, "pose": self.pose,
            "tool_pose": f"{self.tool.name}/{self.pose}", "offsets_m": list(OFFSETS_M),
            "tool_set": self.tool_set.name,
            "cube": {"size": self.tool_set.cube.size, "home": np.round(self.home.p, 6).tolist(),
                     "frame": FRAMES["table"]},
            "behind_m": BEHIND, "drag_m": DRAG, "pull_speed": round(self.pull_speed, 9),
            "tooltip_in_hand": np.round(self.hand.grasp.p, 6).tolist(), "grasp_turn_deg": round(self.grasp_turn_deg, 6),
            "image": {"width": self.config.resolution[0], "height": self.config.resolution[1]},
            "variability": {"level": self.config.variability, "draw": self.draw},
        }

    # --- the protocol -------------------------------------------------------------------------------

    def run(self, observer: Observer) -> None:
        """The tool view, then the eleven pulls; ``observer`` sees every phase and step."""
        self._enter("trial_start", observer)
        self.settle(observer)
        self.view_tool(observer)
        for index, offset in enumerate(OFFSETS_M):
            self.pull(index, offset, observer)
        self.pull_index = self.offset = None
        self._enter("trial_end", observer)

    def settle(self, observer: Observer) -> None:
        """Let the cube settle onto the table."""
        self._steps(self.stage.steps_for(SETTLE_S), observer)

    def view_tool(self, observer: Observer) -> None:
        """Bring the tool before the eye in a randomised view pose, look at it, and back to rest."""
        hand_pose = self.view_pose()
        self.hand.move_to(hand_pose, TRANSIT_SPEED)
        self._until(lambda: self.hand.idle, observer)
        if self.eye is not None:
            middle = (self.hand.pose.p + self.hand.tooltip_pose().p) / 2
            self.eye.aim(EYE, self.stage.to_table(middle))
        self._enter("tool_view", observer)
        if self.eye is not None:
            self.eye.aim(EYE, TABLE_GAZE)
        self.hand.move_to(self._rest(), TRANSIT_SPEED)
        self._until(lambda: self.hand.idle, observer)

    def view_pose(self) -> sapien.Pose:
        """The hand pose of the tool view (world), randomised with the trial's generator."""
        elevation = np.deg2rad(VIEW_ELEVATION_DEG)
        gaze = np.array([np.cos(elevation), 0.0, np.sin(elevation)])
        up = np.array([-np.sin(elevation), 0.0, np.cos(elevation)])
        tilt = np.deg2rad(VIEW_TILT_DEG)
        handle = -np.cos(tilt) * gaze + np.sin(tilt) * up  # tooltip → hand, leaning towards the eye
        across = gaze - (gaze @ handle) * handle
        pointing = _rotate(across / np.linalg.norm(across), handle, np.deg2rad(VIEW_TURN_DEG))
        rotation = np.column_stack([pointing, np.cross(handle, pointing), handle])
        jitter = _random_rotation(self.rng, np.deg2rad(VIEW_JITTER_DEG))
        rotation = jitter @ rotation
        middle = np.asarray(EYE) + VIEW_DISTANCE * gaze + self.rng.normal(0.0, VIEW_JITTER, 3)
        return self.hand.hand_for_view(self.stage.to_world(middle), rotation)

    def pull(self, index: int, offset: float, observer: Observer) -> float:
        """One pull from lateral ``offset`` (m); returns the cube's planar displacement (simulator truth)."""
        self.pull_index, self.offset = index, offset
        self._enter("pre_capture", observer)
        before = self.cube.pose.p.copy()
        tracked = self.stage.to_table(before)[:2] + self.rng.normal(0.0, self.config.tracker_noise, 2)
        aim = (tracked[0] + BEHIND, tracked[1] + offset)
        jitter = self.model.draw_action(self.reach_rng)
        self.reach_error = self.reach_bias + np.array([jitter["reach.dx_m"], jitter["reach.dy_m"], 0.0])
        target = self.stage.to_world([*aim, self.tool_set.tip_height(offset)]) + self.reach_error
        approach = self.tool_set.approach_height_m
        orientation = self.hand.pull_orientation(aim)
        lowered = self.hand.hand_for_tooltip(target, orientation)
        self._enter("action_start", observer)
        self.hand.move_to(self.hand.hand_for_tooltip(np.add(target, [0.0, 0.0, approach]), orientation), TRANSIT_SPEED)
        self._until(lambda: self.hand.idle, observer)
        # Lowered, dragged and lifted by the hand's drive: a tool that comes down on the cube presses on it and
        # the contact decides what the drag does (recorder.hand).
        self.hand.move_to(lowered, LOWER_SPEED)
        self.hand.move_to(sapien.Pose(list(lowered.p - [DRAG, 0.0, 0.0]), list(lowered.q)), self.pull_speed)
        self.hand.move_to(sapien.Pose(list(lowered.p - [DRAG, 0.0, -approach]), list(lowered.q)), LIFT_SPEED)
        self.hand.move_to(self._rest(), TRANSIT_SPEED)
        self._until(lambda: self.hand.idle, observer)
        self._enter("action_end", observer)
        self._wait_for_rest(observer)
        self._enter("post_capture", observer)
        moved = self.cube.pose.p - before
        displacement = float(np.hypot(moved[0], moved[1]))
        self.displacements.append(displacement)
        self._put_cube(self._placement(self.home.p[:2], PUT_BACK_JITTER, PUT_BACK_YAW_DEG))
        self.settle(observer)
        return displacement

    # --- helpers ------------------------------------------------------------------------------------

    def _rest(self) -> sapien.Pose:
        """The hand between actions: at :data:`REST`, oriented for a pull at the cube home."""
        return sapien.Pose(list(self.stage.to_world(REST)), list(self.hand.pull_orientation(CUBE_HOME).q))

    def _placement(self, centre: Sequence[float], sigma: float, yaw_sigma_deg: float) -> sapien.Pose:
        """A cube pose (table frame) near ``centre`` (x, y), a hair above the table so it settles onto it."""
        dx, dy = self.rng.normal(0.0, sigma, 2)
        yaw = np.deg2rad(self.rng.normal(0.0, yaw_sigma_deg))
        position = [float(centre[0]) + dx, float(centre[1]) + dy, self.tool_set.cube.size / 2 + 0.0005]
        return sapien.Pose(position, [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])

    def _put_cube(self, pose_table: sapien.Pose) -> None:
        self.cube.set_pose(sapien.Pose(list(self.stage.to_world(pose_table.p)), list(pose_table.q)))
        self.cube_body.set_linear_velocity(np.zeros(3))
        self.cube_body.set_angular_velocity(np.zeros(3))

    def _cube_at_rest(self) -> bool:
        if self.cube_body.is_sleeping:
            return True
        return (float(np.linalg.norm(self.cube_body.linear_velocity)) < REST_SPEED
                and float(np.linalg.norm(self.cube_body.angular_velocity)) < REST_SPIN)

    def _wait_for_rest(self, observer: Observer) -> None:
        limit = self.stage.steps + self.stage.steps_for(MAX_WAIT_S)
        still, needed = 0, self.stage.steps_for(REST_S)
        while self.stage.steps < limit and still < needed:
            self._steps(1, observer)
            still = still + 1 if self._cube_at_rest() else 0


def cube_spec(tool_set: tools.ToolSet) -> objects.ObjectSpec:
    """The cube of known size the tools of ``tool_set`` pull."""
    cube = tool_set.cube
    part = objects.Part(shape="box", colour=cube.colour, size=(cube.size,) * 3)
    return objects.ObjectSpec(id="cube", mass=cube.mass, static_friction=cube.static_friction,
                              dynamic_friction=cube.dynamic_friction, restitution=cube.restitution, parts=(part,))


def perform_pull(tool: str, pose: str, offset_m: float, seed: int, *, config: Config = DEFAULT) -> float:
    """One pull of the closed loop: ``tool`` held in grasp ``pose`` approaches the cube ``offset_m`` metres
    to its side (+ = the robot's left) and drags it; returns the cube's planar displacement (m).

    The stage is fresh and unrendered (about 0.15 s) and the rig is ``config``'s (pull speed, grasp turn,
    tracker noise); the cube's home and the hand-over's grasp turn come from ``seed`` as in a trial recorded
    with that seed and config, the tracker noise of the approach from the same generator, so the same
    arguments give the same displacement. Raises UnknownToolPose for an unknown tool or pose and InputError
    for an offset beyond ±10 cm.
    """
    if not -0.10 <= offset_m <= 0.10:
        raise InputError(f"the approach offset must be between -0.10 and 0.10 m, got {offset_m}")
    tools.grasp_yaw(pose)
    trial = Trial(config.validate(), tool, pose, seed, render=False)
    observer = Unobserved()
    trial.settle(observer)
    return trial.pull(0, float(offset_m), observer)


def _rotate(vector: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``vector`` turned by ``angle`` about the unit ``axis`` (Rodrigues)."""
    return (vector * np.cos(angle) + np.cross(axis, vector) * np.sin(angle)
            + axis * (axis @ vector) * (1.0 - np.cos(angle)))


def _random_rotation(rng: np.random.Generator, sigma: float) -> np.ndarray:
    """A rotation about a random axis by a normal angle of ``sigma`` radians."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.normal(0.0, sigma)
    cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross


# --- recording ---------------------------------------------------------------------------------------


class McapLog:
    """The observer that writes a trial to MCAP along the topic table above."""

    def __init__(self, writer: RecordingWriter, task: TrialTask, trial: Trial) -> None:
        self.writer = writer
        self.task = task
        self.parameters = trial.parameters()
        rate = round(1.0 / trial.stage.spec.timestep)
        if rate % STATE_RATE:
            raise InputError(f"state rate {STATE_RATE} Hz must divide the physics rate {rate} Hz")
        self.state_every = rate // STATE_RATE
        self.codec = trial.config.image_codec
        self.images = 0
        eye = trial.model.sensor("eye")
        self.colour = None if eye is None else eye.for_trial(trial.draw, "eye")
        """The eye's image noise, exposure and white balance at level ``paper`` (None: clean)."""

    def event(self, trial: Trial, phase: str) -> None:
        now = trial.stage.time_ns
        if phase == "trial_start":
            self._static_transforms(trial, now)
        parameters = dict(self.parameters)
        if trial.pull_index is not None:
            parameters.update(pull=trial.pull_index, offset_m=trial.offset,
                              reach_error_m=[round(float(e), 9) for e in trial.reach_error])
        self.writer.write("/afford/trial", messages.trial_event(
            now, protocol=PROTOCOL, session=self.task.session, trial_index=self.task.index, phase=phase,
            object_id="cube", action="pull", seed=self.task.seed,
            parameters_json=json.dumps(parameters, sort_keys=True)), now)
        if phase == "tool_view":
            self._capture(trial, now, trial.hand.entity)
            self._tool_in_eye(trial, now)
        elif phase in ("pre_capture", "post_capture"):
            self._capture(trial, now, trial.cube)

    def stepped(self, trial: Trial) -> None:
        if trial.stage.steps % self.state_every == 0:
            now = trial.stage.time_ns
            self.writer.write("/tf", messages.tf_message([self._hand_transform(trial, now)]), now)
            self._cube_state(trial, now)

    def _static_transforms(self, trial: Trial, now: int) -> None:
        stage, grasp = trial.stage, trial.hand.grasp
        transforms = [
            messages.transform_stamped(now, "world", FRAMES["table"], stage.table_pose.p, stage.table_pose.q),
            messages.transform_stamped(now, FRAMES["hand"], FRAMES["tooltip"], grasp.p, grasp.q),
        ]
        self.writer.write("/tf_static", messages.tf_message(transforms), now)

    def _hand_transform(self, trial: Trial, now: int) -> Any:
        pose = trial.hand.pose
        return messages.transform_stamped(now, "world", FRAMES["hand"], pose.p, pose.q)

    def _capture(self, trial: Trial, now: int, subject: sapien.Entity) -> None:
        eye, frame, write = trial.eye, FRAMES["eye"], self.writer.write
        assert eye is not None, "a recorded trial renders"
        eye.capture()
        write("/tf", messages.tf_message([self._hand_transform(trial, now), eye.transform(now)]), now)
        image = eye.rgb() if self.colour is None else noisy_colour(eye.rgb(), trial.sensing_rng, self.colour)
        write("/camera/left/image_raw", messages.image_message(image, "rgb8", now, frame, self.codec), now)
        write("/camera/left/camera_info", eye.camera_info(now), now)
        write("/groundtruth/camera/left/mask", messages.image_from_array(eye.mask(subject), "mono8", now, frame),
              now)
        self._cube_state(trial, now)
        self.images += 1

    def _tool_in_eye(self, trial: Trial, now: int) -> None:
        assert trial.eye is not None
        from_world = trial.eye.optical_pose.inv()
        for topic, pose in (("/hand/pose", trial.hand.pose), ("/tool/tooltip", trial.hand.tooltip_pose())):
            local = from_world * pose
            self.writer.write(topic, messages.pose_stamped(now, FRAMES["eye"], local.p, local.q), now)

    def _cube_state(self, trial: Trial, now: int) -> None:
        pose, body = trial.cube.pose, trial.cube_body
        state = messages.msg_class("afford_msgs/msg/ObjectState")(
            header=messages.header(now, "world"), object_id="cube", pose=messages.pose(pose.p, pose.q),
            twist=messages.msg_class("geometry_msgs/msg/Twist")(
                linear=_vector3(body.linear_velocity), angular=_vector3(body.angular_velocity)))
        self.writer.write("/groundtruth/cube", state, now)


def _vector3(values: Any) -> Any:
    x, y, z = (float(v) for v in values)
    return messages.msg_class("geometry_msgs/msg/Vector3")(x=x, y=y, z=z)


def record_trial(task: TrialTask) -> dict[str, Any]:
    """Record trial ``task.index`` to ``task.path``; returns its summary for session.json."""
    config = Config.from_json(dict(task.config))
    tool, pose, repetition = config.trial(task.index)
    trial = Trial(config, tool, pose, task.seed, session_seed=task.session_seed, index=task.index)
    metadata = {**task.metadata(), "render": render_preset(config.render).metadata()}
    with RecordingWriter(task.path, compression=config.compression, metadata=metadata,
                         queue_size=RECORDING_QUEUE_SIZE) as writer:
        log = McapLog(writer, task, trial)
        trial.run(log)
    return {"tool": tool, "pose": pose, "repetition": repetition, "seed": task.seed, "images": log.images,
            "groundtruth_displacements_m": [round(d, 6) for d in trial.displacements],
            "duration_s": round(trial.stage.time_s, 6)}
