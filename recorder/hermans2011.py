"""hermans2011: the image sessions of Hermans, Rehg & Bobick (2011), section VI-A.

A Pioneer-3DX-like mobile robot with a pan-tilt-zoom camera photographs the objects of
:mod:`recorder.hermans2011_objects` (balls, books, boxes, containers, shoes, towels) lying on the floor. For
each view the robot drives to a viewpoint (around the object, along arcs, its two wheels driven through their
joints), turns to it, centres the object with pan and tilt, and zooms so that every object appears at one
magnification (:data:`MAGNIFICATION_PX_PER_M` pixels per metre at the object for a 768-pixel-wide image, the
paper's procedure: "zooming, so that all objects are viewed at the same magnification, removes scale
issues"); then it takes one picture. Where the object is comes from an overhead tracker (the paper's overhead
camera), with its error. One trial is one object instance; the default session views all 59 instances, the
images of each category spread over its instances (:func:`paper_views`): 375 images, 55 to 67 a category.
A behaviour session (``--behaviours``, :mod:`recorder.hermans2011_behaviours`) instead tries the paper's
seven behaviours on every instance from each of :data:`APPROACHES_DEG`, one trial an attempt: the affordance
ground truth, found by trying, which ``afford convert VIEWING BEHAVIOURS --protocol hermans2011`` joins onto
the pictures.

The robot (one articulation): a 45.5 × 38.1 × 23.7 cm base of 9 kg on two 19.5 cm wheels 33 cm apart and a
swivelling rear caster wheel (the Pioneer 3-DX datasheet; its two passive joints are not in ``JOINTS``), a pan
link and a tilt link carrying the camera, whose lens is 0.33 m above the floor, and the Pioneer 2-DOF gripper
at its front (paddles opening to 21.5 cm on a 5 cm lift, :class:`Pioneer`). Pan ±100° at up to 90°/s, tilt 30°
down to 90° up at up to 70°/s, horizontal field of view 47.5° to 3° (the Canon VC-C4 datasheet); 768 × 480
pixels.

Topics, frames and rates (physics at 60 Hz; state topics at 30 Hz for the whole trial; the camera's poses
in its optical frame ``camera_color_optical``; types without the ``/msg/`` of their full names):

| topic | type | rate | notes |
|---|---|---|---|
| ``/afford/trial`` | afford_msgs/TrialEvent | phase changes | trial_start; per view action_start (drive), |
| | | | action_end (aimed and zoomed), pre_capture (the picture); |
| | | | trial_end; the parameters JSON on each |
| ``/camera/color/image_raw`` | sensor_msgs/Image rgb8 | once a view | the PTZ picture |
| ``/camera/color/camera_info`` | sensor_msgs/CameraInfo | with each picture | its focal length is the zoom |
| ``/camera/pose`` | geometry_msgs/PoseStamped | with each picture | optical frame in ``world`` |
| ``/ptz/state`` | sensor_msgs/JointState | 30 Hz and with each picture | ``pan``, ``tilt`` (rad, tilt > 0 looks |
| | | | down), ``fov`` (horizontal field of view, rad) |
| ``/joint_states`` | sensor_msgs/JointState | 30 Hz | :attr:`Pioneer.JOINTS` (m or rad) |
| ``/odom`` | nav_msgs/Odometry | 30 Hz | ``base_link`` in ``world`` |
| ``/groundtruth/objects`` | afford_msgs/ObjectState | 30 Hz and with each picture | pose and twist in ``world`` |
| ``/groundtruth/camera/color/mask`` | sensor_msgs/Image mono8 | with each picture | 255 on the object |

With ``--image-codec png`` or ``jpeg`` the pictures are ``sensor_msgs/CompressedImage``; ``--render`` picks
the render preset (:data:`recorder.scene.RENDER_PRESETS`). The ``parameters_json`` of every TrialEvent holds
the instance (id, category, kind), its 23 attributes (:data:`recorder.hermans2011_objects.ATTRIBUTES`), its
placement, the views (bearing and distance of each), the magnification and ``variability``: the level and
what the trial drew (``assets/variability/hermans2011.yaml``: placement, viewpoints, the overhead tracker's
error, exposure and white balance, the light of its session; each view's own draw is in ``views``).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import sapien

from afford_data import messages
from afford_data.errors import InputError
from afford_data.executors import Executor
from afford_data.schemas import HERMANS2011_BEHAVIOURS
from afford_data.write_queue import RECORDING_QUEUE_SIZE
from afford_data.writer import RecordingWriter
from recorder import hermans2011_objects as objects
from recorder.episode import Episode, Observer
from recorder.scene import DEFAULT_RENDER, Stage, StageSpec, add_render_arguments, check_image_codec, render_preset
from recorder.sensors import Camera, CameraSpec
from recorder.session import TrialTask, parse_resolution, record_protocol_session
from recorder.variability import (
    DEFAULT_LEVEL,
    TrialDraw,
    add_variability_argument,
    check_level,
    load_model,
    noisy_colour,
    stream,
    sun,
)

PROTOCOL = "hermans2011"
QUICK_REPRODUCTION: dict[str, Any] = {}
"""Options a ``--quick`` reproduction needs beyond ``--quick`` (none)."""
REPRODUCTION_SESSIONS: dict[str, dict[str, Any]] = {"views": {}, "behaviours": {"behaviours": True}}
"""The sessions ``afford reproduce`` records and converts together: the pictures, and the behaviour attempts that
label them."""
FRAMES = {"camera": "camera_color_optical", "base": "base_link", "world": "world"}
STATE_RATE = 30
TIMESTEP = 1.0 / 60.0
"""Physics step (s): a slow drive on a flat floor needs no finer one (the table-top protocols step at 240 Hz)."""
MAGNIFICATION_PX_PER_M = 900.0
"""Pixels per metre at the object's centre in a 768-pixel-wide picture (the same field of view at any size)."""
REFERENCE_WIDTH = 768

# Pioneer 3-DX (Adept MobileRobots datasheet): body, wheels, mass; the camera on a mast at the front.
BASE_SIZE = (0.455, 0.381, 0.237)
BASE_MASS = 9.0
WHEEL_RADIUS, WHEEL_WIDTH, WHEEL_TRACK = 0.0975, 0.047, 0.330
GROUND_CLEARANCE = 0.045
CASTER_RADIUS, CASTER_X, CASTER_TRAIL = 0.0375, -0.17, 0.02
ROBOT_COLLISION_BIT = 1
"""The robot's shapes share this bit of PhysX's ignore group (the caster sits inside the chassis' box)."""
BASE_COM_X = -0.05
"""The centre of mass behind the axle, so the base rests on its caster (the battery bay is at the back)."""
PAN_MOUNT = (0.13, 0.0, 0.27)
"""The pan axis's foot on the base (base frame: x forward, z up from the floor)."""
TILT_HEIGHT = 0.06
LENS_OFFSET = 0.035
"""The lens in front of the tilt axis."""
# Canon VC-C4 (datasheet): pan ±100° at up to 90°/s, tilt -30°…+90° (here tilt > 0 looks down) at 70°/s,
# 16× zoom: 47.5° to 3.0° across.
PAN_LIMIT = np.deg2rad(100.0)
TILT_LIMITS = (np.deg2rad(-90.0), np.deg2rad(30.0))
PAN_SPEED, TILT_SPEED = np.deg2rad(90.0), np.deg2rad(70.0)
FOV_LIMITS_DEG = (3.0, 47.5)
ZOOM_SPEED_DEG = 30.0
"""Field of view change per second of the zoom lens (assumed)."""
DRIVE_SPEED, TURN_SPEED = 0.7, 1.5
"""Cruise speed (m/s) and turn rate (rad/s) of the viewing drive (the Pioneer's 1.2 m/s and 300°/s are its
maxima)."""
WAYPOINT_STEP = np.deg2rad(20.0)
LOOKAHEAD_M = 0.35
"""A waypoint short of the last counts as passed this near (the drive cuts corners smoothly)."""
ARRIVED_M, FACING_RAD = 0.03, np.deg2rad(1.5)
SETTLE_S, DRIVE_LIMIT_S, AIM_LIMIT_S = 0.3, 40.0, 4.0
WHEEL_DAMPING, WHEEL_FORCE = 200.0, 40.0
PTZ_STIFFNESS, PTZ_DAMPING = 400.0, 40.0
# The Pioneer 2-DOF gripper: two paddles on a lift at the front of the base,
# opening to 21.5 cm, the lift raising them about 5 cm. Masses, forces and speeds are assumed.
GRIPPER_OPENING = 0.215
"""Between the paddles' inner faces, fully open (m)."""
FINGER_TRAVEL = 0.1
"""How far each paddle closes (m): closed, their inner faces stand 1.5 cm apart."""
LIFT_TRAVEL = 0.05
PADDLE_SIZE = (0.16, 0.015, 0.08)
"""Length (forward), thickness and height of a paddle (m)."""
PADDLE_CLEARANCE = 0.004
"""The paddles' and the back plate's lower edge above the floor with the lift down."""
BACK_PLATE_SIZE = (0.02, 0.26, 0.095)
"""The gripper's back plate across the front of the base (the bumper of the behaviours)."""
GRIPPER_MASS, PADDLE_MASS = 0.4, 0.1
LIFT_STIFFNESS, LIFT_DAMPING, LIFT_FORCE = 3000.0, 300.0, 40.0
"""The lift's position drive; 40 N holds the gripper and up to about 3.5 kg."""
GRIP_STIFFNESS, GRIP_DAMPING, GRIP_FORCE = 1500.0, 60.0, 15.0
"""Each paddle's position drive: it squeezes with at most 15 N."""
LIFT_SPEED, FINGER_SPEED = 0.05, 0.1
"""Setpoint rates of the lift and of each paddle (m/s)."""
AMBIENT = (0.45, 0.45, 0.45)
"""A lab's ceiling lights fill in more than the table-top rigs' ambient (assumed)."""
ROOM_HALF_SIZE, ROOM_HEIGHT, WALL_COLOUR = 6.0, 2.5, (0.78, 0.77, 0.74)
"""The walls stand at the floor's visual edge (recorder/scene.py: 12 m square); plain, so nothing distracts."""
FAR_M = 15.0
"""The camera's far plane: beyond the farthest wall (the minimal shader's 16-bit millimetres reach 32 m)."""
START_DISTANCE = 2.3
"""The robot starts this far from the object, short of the first viewpoint's bearing."""


BEHAVIOURS = tuple(HERMANS2011_BEHAVIOURS)
"""The paper's seven behaviours (section VI-A), tried physically in a behaviour session
(:mod:`recorder.hermans2011_behaviours`)."""
BEHAVIOUR_VARIABILITY = "hermans2011_behaviours"
"""The behaviour attempts' variability model (``assets/variability/hermans2011_behaviours.yaml``): the viewing
sessions' model is the protocol's own."""
APPROACHES_DEG = (0.0, 90.0, 180.0)
"""Approach directions of every behaviour in the object's frame (0: along its +x, hitting its -x face; 90
meets its side; 180 its other end): an affordance holds only if every one succeeds (the paper counts one that
succeeds only from a constrained pose as absent). 270 would mirror 90 on these left-right symmetric objects."""


@dataclass(frozen=True)
class Config:
    """What a session varies: the instances (one trial each), views per instance (0: the paper's plan), the
    picture size, the render preset, how pictures are stored and the variability (``none`` or ``paper``).
    ``behaviours``: a behaviour session instead, one trial per attempt (:meth:`attempt`), physics only."""

    instances: tuple[str, ...] = ()
    """Instance ids; empty: all of them, the categories in turn (:func:`all_instances`)."""
    views: int = 0
    resolution: tuple[int, int] = (768, 480)
    compression: str = "zstd"
    render: str = DEFAULT_RENDER
    image_codec: str = "raw"
    variability: str = DEFAULT_LEVEL
    behaviours: bool = False

    @property
    def instance_ids(self) -> tuple[str, ...]:
        """The instances of the session, trial by trial."""
        return self.instances or all_instances()

    @property
    def trials(self) -> int:
        """Trials in the session: one an instance, or one an attempt (instance × behaviour × approach)."""
        if self.behaviours:
            return len(self.instance_ids) * len(BEHAVIOURS) * len(APPROACHES_DEG)
        return len(self.instance_ids)

    def attempt(self, index: int) -> tuple[str, str, float]:
        """(instance, behaviour, approach in degrees) of trial ``index`` of a behaviour session: instance by
        instance, each behaviour from every approach in turn."""
        rest, approach = divmod(index, len(APPROACHES_DEG))
        instance, behaviour = divmod(rest, len(BEHAVIOURS))
        return self.instance_ids[instance], BEHAVIOURS[behaviour], APPROACHES_DEG[approach]

    def views_of(self, instance_id: str) -> int:
        """Views of ``instance_id``: ``views``, or the paper's plan for it."""
        return self.views or paper_views()[instance_id]

    @property
    def images(self) -> int:
        """Pictures in the session (none in a behaviour session)."""
        return 0 if self.behaviours else sum(self.views_of(i) for i in self.instance_ids)

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (the form stored in session.json and passed to trials)."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Config:
        """The inverse of :meth:`to_json`."""
        return cls(**{**data, "instances": tuple(data["instances"]), "resolution": tuple(data["resolution"])})

    def validate(self) -> Config:
        """This config, or InputError naming what is wrong."""
        for instance_id in self.instances:
            objects.get(instance_id)
        if len(set(self.instances)) != len(self.instances):
            raise InputError(f"--instances lists an instance twice: {','.join(self.instances)}")
        if not 0 <= self.views <= 100:
            raise InputError(f"--views must be between 1 and 100 (0: the paper's plan), got {self.views}")
        width, height = self.resolution
        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise InputError(f"--resolution must be between 16x16 and 4096x4096, got {width}x{height}")
        render_preset(self.render)
        check_image_codec(self.image_codec)
        check_level(self.variability, BEHAVIOUR_VARIABILITY if self.behaviours else PROTOCOL)
        return self


def all_instances() -> tuple[str, ...]:
    """Every instance id, the categories in turn (so any prefix of a session spans them)."""
    return tuple(instance.id for instance in objects.interleaved())


def paper_views() -> dict[str, int]:
    """Views of every instance in the paper's session: each category's ``images`` (categories.yaml) spread
    over its instances as evenly as can be, the first ones one more."""
    plan = {}
    for category, group in objects.by_category().items():
        images = int(objects.categories()["categories"][category]["images"])
        for k, instance in enumerate(group):
            plan[instance.id] = images // len(group) + (k < images % len(group))
    return plan


DEFAULT = Config()
QUICK = Config(instances=("ball_01", "book_01", "box_01", "container_01", "shoe_01", "towel_01"), views=2,
               resolution=(384, 240))
"""One instance of each category, two views each, at half size: tests and the demo."""


# --- command line ------------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The protocol's options of ``afford record hermans2011``."""
    group = parser.add_argument_group("hermans2011 options")
    group.add_argument("--instances", metavar="IDS",
                       help="comma-separated instance ids, e.g. ball_01,shoe_03 (default all 59, --quick one per "
                            "category)")
    group.add_argument("--views", type=int, metavar="N",
                       help="views of each instance (default the paper's 375 images over 59 instances, --quick 2)")
    group.add_argument("--resolution", metavar="WxH", help="picture size (default 768x480, --quick 384x240)")
    add_render_arguments(group)
    add_variability_argument(group)
    group.add_argument("--behaviours", action="store_true", default=None,
                       help="record the behaviour session instead: every instance tried with the seven behaviours "
                            "from each approach, one trial an attempt (physics only, no pictures)")


def make_config(*, quick: bool = False, instances: str | Sequence[str] | None = None, views: int | None = None,
                resolution: str | tuple[int, int] | None = None, render: str | None = None,
                image_codec: str | None = None, variability: str | None = None,
                behaviours: bool | None = None) -> Config:
    """The session config from the protocol options (None = the default, or the --quick default)."""
    config = QUICK if quick else DEFAULT
    changes: dict[str, Any] = {}
    if instances is not None:
        ids = instances.split(",") if isinstance(instances, str) else list(instances)
        changes["instances"] = tuple(i.strip() for i in ids if i.strip())
        if not changes["instances"]:
            raise InputError("--instances needs at least one instance id")
    if views is not None:
        if int(views) < 1:
            raise InputError(f"--views must be between 1 and 100, got {views}")
        changes["views"] = int(views)
    if resolution is not None:
        changes["resolution"] = parse_resolution(resolution) if isinstance(resolution, str) else tuple(resolution)
    for key, value in (("render", render), ("image_codec", image_codec), ("variability", variability),
                       ("behaviours", behaviours)):
        if value is not None:
            changes[key] = value
    return replace(config, **changes).validate()


def record_session(out: Path, *, seed: int = 0, workers: int = 1, executor: str = "local",
                   address: str | None = None, quick: bool = False, pool: Executor | None = None,
                   **options: Any) -> Path:
    """Record (or resume) a hermans2011 session into ``out`` (on ``pool`` when given: the closed loop records
    its sessions on one); returns the session directory."""
    return record_protocol_session(out, PROTOCOL, make_config, seed=seed, workers=workers, executor=executor,
                                   address=address, quick=quick, options=options, pool=pool)


def regeneration_trials(options: dict[str, Any]) -> int:
    """How many first trials of a session with ``options`` regenerating trial 0 of a table needs: a viewing
    session's first (the first instance's pictures), a behaviour session's first instance's attempts (its
    affordances)."""
    return len(BEHAVIOURS) * len(APPROACHES_DEG) if options.get("behaviours") else 1


def nominal_rates(config: dict[str, Any]) -> dict[str, float]:
    """The rate (Hz) of each periodic topic, for ``afford doctor``'s gap check."""
    return {topic: float(STATE_RATE) for topic in ("/odom", "/joint_states")}


# --- the robot ---------------------------------------------------------------------------------------


def _yaw_quaternion(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


# SAPIEN's revolute joints turn about their frame's x axis: these frames put it along y (wheels, tilt) or z.
_X_TO_Y = [0.7071067811865476, 0.0, 0.0, 0.7071067811865476]
_X_TO_Z = [0.7071067811865476, 0.0, -0.7071067811865476, 0.0]


class Pioneer:
    """The mobile robot at ``(x, y, yaw)`` on ``stage``'s floor, one articulation: a differential-drive base
    whose wheels are velocity-driven joints, a PTZ head (pan, tilt joints; the zoom is the camera's field of
    view) and the two-DOF pinch-and-lift gripper at its front (a prismatic ``lift`` carrying the back plate and
    two prismatic paddles, ``left_finger`` and ``right_finger``, each closing by up to :data:`FINGER_TRAVEL`).

    :meth:`drive_to` plans a path of waypoints ending at a pose facing a point; :meth:`point` sets the head's
    targets, :meth:`grip` the gripper's; all are played by :meth:`update` before every physics step
    (rate-limited like the real ones).
    """

    JOINTS = ("left_wheel", "right_wheel", "pan", "tilt", "lift", "left_finger", "right_finger")

    def __init__(self, stage: Stage, x: float, y: float, yaw: float, *, fov_deg: float) -> None:
        self._stage = stage
        builder = stage.scene.create_articulation_builder()
        render = stage.render
        chassis = sapien.physx.PhysxMaterial(0.3, 0.3, 0.0)
        tyre = sapien.physx.PhysxMaterial(1.0, 0.9, 0.0)
        base = builder.create_link_builder()
        base.set_name(FRAMES["base"])
        length, width, height = BASE_SIZE
        body_height = height - GROUND_CLEARANCE
        body = sapien.Pose([0.0, 0.0, GROUND_CLEARANCE + body_height / 2])
        inner = width / 2 - WHEEL_WIDTH - 0.01
        base.add_box_collision(body, half_size=[length / 2, inner, body_height / 2], material=chassis, density=0.0)
        if render:
            red = sapien.render.RenderMaterial(base_color=[0.55, 0.05, 0.04, 1.0], roughness=0.5, specular=0.4)
            black = sapien.render.RenderMaterial(base_color=[0.05, 0.05, 0.05, 1.0], roughness=0.8)
            base.add_box_visual(body, half_size=[length / 2, inner, body_height / 2], material=red)
            base.add_box_visual(sapien.Pose([0.0, 0.0, height + 0.004]),
                                half_size=[length / 2 - 0.02, width / 2 - 0.02, 0.004], material=black)
            base.add_box_visual(sapien.Pose([PAN_MOUNT[0], 0.0, (height + PAN_MOUNT[2]) / 2]),
                                half_size=[0.03, 0.03, (PAN_MOUNT[2] - height) / 2], material=black)
        for side, sign in (("left", 1.0), ("right", -1.0)):
            wheel = builder.create_link_builder(base)
            wheel.set_name(f"{side}_wheel_link")
            wheel.set_joint_name(f"{side}_wheel")
            wheel.set_joint_properties("revolute_unwrapped", [[-np.inf, np.inf]],
                                       sapien.Pose([0.0, sign * WHEEL_TRACK / 2, WHEEL_RADIUS], _X_TO_Y),
                                       sapien.Pose(q=_X_TO_Y))
            axle = sapien.Pose(q=_X_TO_Y)  # cylinders run along their x axis: turn it onto the axle (y)
            # A sphere touches the floor where the tyre does and rolls smoothly (PhysX's cylinder is faceted).
            wheel.add_sphere_collision(sapien.Pose(), radius=WHEEL_RADIUS, material=tyre, density=0.0)
            if render:
                wheel.add_cylinder_visual(axle, radius=WHEEL_RADIUS, half_length=WHEEL_WIDTH / 2, material=black)
            wheel.set_mass_and_inertia(1.2, sapien.Pose(), [0.006, 0.0033, 0.0033])
        # The rear caster swivels about a vertical axis ahead of its axle (its trail), so its wheel rolls
        # wherever the base goes: a wheel rolls over a towel's edge where a skidding one would shove it.
        swivel = builder.create_link_builder(base)
        swivel.set_name("caster_swivel_link")
        swivel.set_joint_name("caster_swivel")
        swivel.set_joint_properties("revolute_unwrapped", [[-np.inf, np.inf]],
                                    sapien.Pose([CASTER_X + CASTER_TRAIL, 0.0, CASTER_RADIUS], _X_TO_Z),
                                    sapien.Pose(q=_X_TO_Z))
        swivel.set_mass_and_inertia(0.05, sapien.Pose(), [1e-5, 1e-5, 1e-5])
        caster = builder.create_link_builder(swivel)
        caster.set_name("caster_link")
        caster.set_joint_name("caster_wheel")
        caster.set_joint_properties("revolute_unwrapped", [[-np.inf, np.inf]],
                                    sapien.Pose([-CASTER_TRAIL, 0.0, 0.0], _X_TO_Y), sapien.Pose(q=_X_TO_Y))
        caster.add_sphere_collision(sapien.Pose(), radius=CASTER_RADIUS, material=tyre, density=0.0)
        if render:
            caster.add_sphere_visual(sapien.Pose(), radius=CASTER_RADIUS, material=black)
        caster.set_mass_and_inertia(0.1, sapien.Pose(), [6e-5, 6e-5, 6e-5])
        pan = builder.create_link_builder(base)
        pan.set_name("pan_link")
        pan.set_joint_name("pan")
        pan.set_joint_properties("revolute", [[-PAN_LIMIT, PAN_LIMIT]], sapien.Pose(list(PAN_MOUNT), _X_TO_Z),
                                 sapien.Pose(q=_X_TO_Z))
        pan.set_mass_and_inertia(0.3, sapien.Pose(), [4e-4, 4e-4, 4e-4])
        tilt = builder.create_link_builder(pan)
        tilt.set_name("tilt_link")
        tilt.set_joint_name("tilt")
        tilt.set_joint_properties("revolute", [list(TILT_LIMITS)], sapien.Pose([0.0, 0.0, TILT_HEIGHT], _X_TO_Y),
                                  sapien.Pose(q=_X_TO_Y))
        tilt.set_mass_and_inertia(0.3, sapien.Pose(), [4e-4, 4e-4, 4e-4])
        if render:
            white = sapien.render.RenderMaterial(base_color=[0.85, 0.85, 0.82, 1.0], roughness=0.4, specular=0.4)
            pan.add_box_visual(sapien.Pose([0.0, 0.0, 0.025]), half_size=[0.05, 0.05, 0.025], material=white)
            tilt.add_box_visual(sapien.Pose([-0.005, 0.0, 0.0]), half_size=[0.035, 0.04, 0.035], material=white)
        self._add_gripper(builder, base, render)
        base.set_mass_and_inertia(BASE_MASS, sapien.Pose([BASE_COM_X, 0.0, 0.12]), [0.15, 0.2, 0.3])
        builder.set_initial_pose(sapien.Pose([x, y, 0.0005], _yaw_quaternion(yaw)))
        self.articulation = builder.build(fix_root_link=False)
        self.articulation.name = "pioneer"
        self.articulation.sleep_threshold = 0.0  # a sleeping articulation ignores its drives' slow targets
        for link in self.articulation.links:  # one rigid assembly: its parts never collide with each other
            for shape in link.collision_shapes:
                shape.set_collision_groups([1, 1, ROBOT_COLLISION_BIT, 0])
        joints = {joint.name: joint for joint in self.articulation.active_joints}
        self.joints = [joints[name] for name in self.JOINTS]
        for wheel in self.joints[:2]:
            wheel.set_drive_property(0.0, WHEEL_DAMPING, WHEEL_FORCE)
        for head in self.joints[2:4]:
            head.set_drive_property(PTZ_STIFFNESS, PTZ_DAMPING)
        self.joints[4].set_drive_property(LIFT_STIFFNESS, LIFT_DAMPING, LIFT_FORCE)
        for finger in self.joints[5:]:
            finger.set_drive_property(GRIP_STIFFNESS, GRIP_DAMPING, GRIP_FORCE)
        self.links = {link.name: link for link in self.articulation.links}
        names = [joint.name for joint in self.articulation.active_joints]
        self._order = [names.index(name) for name in self.JOINTS]
        """Where each of :data:`JOINTS` sits in the articulation's qpos."""
        self.fov = np.deg2rad(fov_deg)
        self._head_target = np.zeros(3)  # pan, tilt, fov: where the head is going
        self._head = np.array([0.0, 0.0, self.fov])  # the rate-limited setpoints
        self._path: list[np.ndarray] = []
        self._face: np.ndarray | None = None
        self._speed = DRIVE_SPEED
        self._head_target[2] = self.fov
        self._reverse = False
        self._gripper_target = np.zeros(2)  # lift (m up), each paddle's closing (m)
        self._gripper = np.zeros(2)
        stage.before_step.append(self.update)

    @staticmethod
    def _add_gripper(builder: Any, base: Any, render: bool) -> None:
        """The lift link (the back plate) on a vertical prismatic joint at the base's front, and a paddle on
        each side closing along y; rubber pads."""
        pad = sapien.physx.PhysxMaterial(1.0, 0.9, 0.0)
        grey = sapien.render.RenderMaterial(base_color=[0.2, 0.2, 0.22, 1.0], roughness=0.6) if render else None
        lift = builder.create_link_builder(base)
        lift.set_name("gripper_link")
        lift.set_joint_name("lift")
        lift.set_joint_properties("prismatic", [[0.0, LIFT_TRAVEL]], sapien.Pose([BASE_SIZE[0] / 2, 0.0, 0.0],
                                                                                 _X_TO_Z), sapien.Pose(q=_X_TO_Z))
        plate_x, plate_y, plate_z = BACK_PLATE_SIZE
        plate = sapien.Pose([0.005 + plate_x / 2, 0.0, PADDLE_CLEARANCE + plate_z / 2])
        lift.add_box_collision(plate, half_size=[plate_x / 2, plate_y / 2, plate_z / 2], material=pad, density=0.0)
        if grey is not None:
            lift.add_box_visual(plate, half_size=[plate_x / 2, plate_y / 2, plate_z / 2], material=grey)
        lift.set_mass_and_inertia(GRIPPER_MASS, plate, [3e-3, 4e-4, 3e-3])
        length, thickness, height = PADDLE_SIZE
        for side, sign in (("left", 1.0), ("right", -1.0)):
            paddle = builder.create_link_builder(lift)
            paddle.set_name(f"{side}_paddle_link")
            paddle.set_joint_name(f"{side}_finger")
            inward = [0.7071067811865476, 0.0, 0.0, -sign * 0.7071067811865476]  # joint x along -sign·y
            centre = [0.005 + plate_x + length / 2, sign * (GRIPPER_OPENING + thickness) / 2,
                      PADDLE_CLEARANCE + height / 2]
            paddle.set_joint_properties("prismatic", [[0.0, FINGER_TRAVEL]], sapien.Pose(centre, inward),
                                        sapien.Pose(q=inward))
            paddle.add_box_collision(sapien.Pose(), half_size=[length / 2, thickness / 2, height / 2], material=pad,
                                     density=0.0)
            if grey is not None:
                paddle.add_box_visual(sapien.Pose(), half_size=[length / 2, thickness / 2, height / 2], material=grey)
            paddle.set_mass_and_inertia(PADDLE_MASS, sapien.Pose(), [7e-5, 2.6e-4, 2.1e-4])

    # --- state

    @property
    def base_pose(self) -> sapien.Pose:
        """``base_link`` in world (its origin on the floor between the wheels)."""
        return self.links[FRAMES["base"]].entity_pose

    @property
    def planar(self) -> tuple[float, float, float]:
        """(x, y, yaw) of the base."""
        pose = self.base_pose
        w, _, _, z = pose.q
        return float(pose.p[0]), float(pose.p[1]), _wrap(2.0 * float(np.arctan2(z, w)))

    @property
    def head(self) -> tuple[float, float, float]:
        """(pan, tilt, fov) now, radians."""
        qpos = self.articulation.qpos
        return float(qpos[self._order[2]]), float(qpos[self._order[3]]), float(self.fov)

    def lens(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, forward unit vector) of the lens in world."""
        matrix = self.links["tilt_link"].entity_pose.to_transformation_matrix()
        forward = matrix[:3, :3] @ np.array([1.0, 0.0, 0.0])
        return matrix[:3, 3] + LENS_OFFSET * forward, forward

    def mount(self) -> np.ndarray:
        """Where the pan and tilt axes cross, in world."""
        return self.links["tilt_link"].entity_pose.p

    # --- commands

    def drive_to(self, path: list[np.ndarray], face: np.ndarray | None = None, *, speed: float = DRIVE_SPEED,
                 reverse: bool = False) -> None:
        """Drive through the (x, y) waypoints of ``path`` at up to ``speed`` (m/s), backwards when ``reverse``,
        then turn to face ``face`` (when given)."""
        self._path = [np.asarray(p, dtype=np.float64) for p in path]
        self._face = None if face is None else np.asarray(face, dtype=np.float64)[:2]
        self._speed = speed
        self._reverse = reverse

    def squeeze_with(self, force: float) -> None:
        """Set each paddle drive's force limit (N): what it squeezes with once it meets something."""
        for finger in self.joints[5:]:
            finger.set_drive_property(GRIP_STIFFNESS, GRIP_DAMPING, force)

    def grip(self, *, lift: float, close: float) -> None:
        """Move the lift to ``lift`` metres up and close each paddle by ``close`` metres (clipped to their
        travel); a paddle that meets something squeezes it with its drive's force limit."""
        self._gripper_target = np.array([np.clip(lift, 0.0, LIFT_TRAVEL), np.clip(close, 0.0, FINGER_TRAVEL)])

    @property
    def gripper(self) -> tuple[float, float]:
        """(lift height, opening between the paddles' inner faces) now, metres."""
        qpos = self.articulation.qpos
        return (float(qpos[self._order[4]]),
                GRIPPER_OPENING - float(qpos[self._order[5]]) - float(qpos[self._order[6]]))

    @property
    def gripper_links(self) -> tuple[sapien.physx.PhysxArticulationLinkComponent, ...]:
        """The back plate and the two paddles."""
        return tuple(self.links[name] for name in ("gripper_link", "left_paddle_link", "right_paddle_link"))

    @property
    def arrived(self) -> bool:
        """Whether the drive is over: the last waypoint reached and the base facing its point."""
        return not self._path and self._face is None

    def point(self, pan: float, tilt: float, fov: float) -> None:
        """Turn the head to ``pan``, ``tilt`` and zoom to ``fov`` (radians; clipped to the limits)."""
        low, high = np.deg2rad(FOV_LIMITS_DEG)
        self._head_target = np.array([np.clip(pan, -PAN_LIMIT, PAN_LIMIT), np.clip(tilt, *TILT_LIMITS),
                                      np.clip(fov, low, high)])

    @property
    def aimed(self) -> bool:
        """Whether the head has reached its targets and is still."""
        pan, tilt, fov = self.head
        velocity = self.articulation.qvel
        return (abs(pan - self._head_target[0]) < 2e-3 and abs(tilt - self._head_target[1]) < 2e-3
                and abs(fov - self._head_target[2]) < 1e-6
                and abs(velocity[self._order[2]]) < 0.01 and abs(velocity[self._order[3]]) < 0.01)

    def update(self) -> None:
        """One control step: wheel speeds towards the next waypoint (or the facing turn), head setpoints a step
        nearer their targets."""
        dt = self._stage.spec.timestep
        limits = np.array([PAN_SPEED, TILT_SPEED, np.deg2rad(ZOOM_SPEED_DEG)]) * dt
        self._head += np.clip(self._head_target - self._head, -limits, limits)
        self.joints[2].set_drive_target(float(self._head[0]))
        self.joints[3].set_drive_target(float(self._head[1]))
        self.fov = float(self._head[2])
        rates = np.array([LIFT_SPEED, FINGER_SPEED]) * dt
        self._gripper += np.clip(self._gripper_target - self._gripper, -rates, rates)
        self.joints[4].set_drive_target(float(self._gripper[0]))
        for finger in self.joints[5:]:
            finger.set_drive_target(float(self._gripper[1]))
        forward, turn = self._base_command()
        for joint, sign in ((self.joints[0], -1.0), (self.joints[1], 1.0)):
            joint.set_drive_velocity_target((forward + sign * turn * WHEEL_TRACK / 2) / WHEEL_RADIUS)

    def _base_command(self) -> tuple[float, float]:
        """(forward m/s, turn rad/s) of a unicycle controller: turn on the spot towards the waypoint when far
        off its heading, else drive and steer; at the end turn on the spot to face the point. Reversing, the
        rear leads (the forward speed is negated)."""
        x, y, yaw = self.planar
        lead, sign = (_wrap(yaw + np.pi), -1.0) if self._reverse else (yaw, 1.0)
        while self._path:
            offset = self._path[0] - (x, y)
            distance = float(np.hypot(*offset))
            if distance < ARRIVED_M or (len(self._path) > 1 and distance < LOOKAHEAD_M):
                self._path.pop(0)
                continue
            error = _wrap(float(np.arctan2(offset[1], offset[0])) - lead)
            turn = float(np.clip(3.0 * error, -TURN_SPEED, TURN_SPEED))
            if abs(error) > np.deg2rad(45.0):
                return 0.0, turn
            ramp = distance if len(self._path) == 1 else 1.0
            return sign * float(min(self._speed, 1.5 * ramp) * np.cos(error)), turn
        if self._face is not None:
            error = _wrap(float(np.arctan2(self._face[1] - y, self._face[0] - x)) - yaw)
            if abs(error) < FACING_RAD and abs(float(self.articulation.qvel[self._order[0]])) < 0.05:
                self._face = None
                return 0.0, 0.0
            return 0.0, float(np.clip(3.0 * error, -TURN_SPEED, TURN_SPEED))
        return 0.0, 0.0

    # --- messages

    def joint_state(self, time_ns: int) -> Any:
        """``sensor_msgs/msg/JointState`` of the wheels, pan, tilt and the gripper's lift and paddles."""
        return messages.joint_state(time_ns, list(self.JOINTS), self.articulation.qpos[self._order],
                                    self.articulation.qvel[self._order])

    def ptz_state(self, time_ns: int) -> Any:
        """``sensor_msgs/msg/JointState`` of pan, tilt and the field of view (rad)."""
        return messages.joint_state(time_ns, ["pan", "tilt", "fov"], self.head)

    def odometry(self, time_ns: int) -> Any:
        """``nav_msgs/msg/Odometry`` of ``base_link`` in ``world`` (twist in ``base_link``)."""
        link = self.links[FRAMES["base"]]
        pose = link.entity_pose
        rotation = pose.to_transformation_matrix()[:3, :3]
        linear, angular = rotation.T @ link.linear_velocity, rotation.T @ link.angular_velocity
        covariance = np.zeros(36, dtype=np.float64)
        msg = messages.msg_class
        return msg("nav_msgs/msg/Odometry")(
            header=messages.header(time_ns, FRAMES["world"]), child_frame_id=FRAMES["base"],
            pose=msg("geometry_msgs/msg/PoseWithCovariance")(pose=messages.pose(pose.p, pose.q), covariance=covariance),
            twist=msg("geometry_msgs/msg/TwistWithCovariance")(
                twist=msg("geometry_msgs/msg/Twist")(linear=_vector3(linear), angular=_vector3(angular)),
                covariance=covariance.copy()))


def _vector3(values: Any) -> Any:
    x, y, z = (float(v) for v in values)
    return messages.msg_class("geometry_msgs/msg/Vector3")(x=x, y=y, z=z)


def _rounded(values: Any) -> list[float]:
    return [round(float(v), 6) for v in values]


# --- the viewing -------------------------------------------------------------------------------------


def _room(stage: Stage) -> None:
    """Plain walls around the floor (visual only), so that no view looks past the floor's edge."""
    builder = stage.scene.create_actor_builder()
    wall = sapien.render.RenderMaterial(base_color=[*WALL_COLOUR, 1.0], roughness=0.9, specular=0.1)
    half, height = ROOM_HALF_SIZE, ROOM_HEIGHT
    for x, y, sx, sy in ((half, 0.0, 0.05, half), (-half, 0.0, 0.05, half), (0.0, half, half, 0.05),
                         (0.0, -half, half, 0.05)):
        builder.add_box_visual(sapien.Pose([x, y, height / 2]), half_size=[sx, sy, height / 2], material=wall)
    builder.build_static(name="room")


def ptz_camera(config: Config) -> CameraSpec:
    """The PTZ camera at its widest; the robot aims it (:meth:`Camera.aim`) and zooms it each step it renders."""
    width, height = config.resolution
    return CameraSpec("ptz", FRAMES["camera"], width, height, fovx_deg=FOV_LIMITS_DEG[1], eye=(0.0, 0.0, 0.0),
                      target=(1.0, 0.0, 0.0), mode="rgb8", depth=False, far=FAR_M)


def zoom_for(distance: float) -> float:
    """The horizontal field of view (rad) that shows an object ``distance`` metres away at
    :data:`MAGNIFICATION_PX_PER_M` (before the lens's limits)."""
    return float(2.0 * np.arctan(REFERENCE_WIDTH / 2 / (MAGNIFICATION_PX_PER_M * distance)))


class Viewing(Episode):
    """The views of one instance on a fresh stage; ``render=False`` runs the drive alone (no camera)."""

    def __init__(self, config: Config, instance_id: str, seed: int, *, session_seed: int = 0, index: int = 0,
                 render: bool = True) -> None:
        self.config = config
        self.instance = objects.get(instance_id)
        self.model = load_model(PROTOCOL, config.variability)
        self.draw: TrialDraw = self.model.draw(stream(seed, "draw"), self.model.session_generator(session_seed, index))
        count = config.views_of(instance_id)
        self.view_draws = [self.model.draw_action(stream(seed, f"view/{k}")) for k in range(count)]
        self.sensing_rng = stream(seed, "sensing")
        base = StageSpec()
        light = sun(base.sun_direction, base.sun_colour, AMBIENT, self.draw)
        self.stage = Stage(StageSpec(timestep=TIMESTEP, table=False, **light), render=render,
                           preset=render_preset(config.render))
        d = self.draw
        yaw = np.deg2rad(d["placement.yaw_deg"])
        if render:
            _room(self.stage)
        self.object_pose = sapien.Pose([d["placement.x_m"], d["placement.y_m"], 0.0005], _yaw_quaternion(yaw))
        self.object = objects.build(self.stage.scene, self.instance, self.object_pose, render=render)
        self.body = self.object.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        centre = np.asarray(self.object_pose.p[:2])
        start_bearing = np.deg2rad(d["view.start_bearing_deg"])
        self.viewpoints = []
        for k, view in enumerate(self.view_draws):
            bearing = start_bearing + 2 * np.pi * k / count + np.deg2rad(view["view.bearing_jitter_deg"])
            # The drawn distance is the camera's: the base stands that far and the mast's offset back.
            self.viewpoints.append((float(bearing), float(view["view.distance_m"]) + PAN_MOUNT[0]))
        first = start_bearing - np.deg2rad(40.0)
        x, y = centre + START_DISTANCE * np.array([np.cos(first), np.sin(first)])
        self.robot = Pioneer(self.stage, float(x), float(y), float(first + np.pi), fov_deg=FOV_LIMITS_DEG[1])
        self.camera = Camera(self.stage, ptz_camera(config)) if render else None
        self._bearing, self._radius = float(first), START_DISTANCE
        self.view = -1
        self.phase = "trial_start"

    @property
    def action(self) -> str:
        """The action of ``/afford/trial``: ``view`` once the first view began."""
        return "view" if self.view >= 0 else ""

    def parameters(self) -> dict[str, Any]:
        """The trial's parameters for ``/afford/trial``."""
        instance = self.instance
        return {
            "instance": instance.id, "category": instance.category, "kind": instance.kind,
            "attributes": instance.attributes(),
            "object_start": {"position": _rounded(self.object_pose.p), "quaternion_wxyz": _rounded(self.object_pose.q),
                             "frame": FRAMES["world"]},
            "views": [{"bearing_deg": round(float(np.rad2deg(b)), 6), "distance_m": round(r, 6), "draw": draw}
                      for (b, r), draw in zip(self.viewpoints, self.view_draws, strict=True)],
            "magnification_px_per_m": MAGNIFICATION_PX_PER_M, "reference_width_px": REFERENCE_WIDTH,
            "image": {"width": self.config.resolution[0], "height": self.config.resolution[1]},
            "variability": {"level": self.config.variability, "draw": self.draw},
        }

    def run(self, observer: Observer) -> None:
        """Settle, then for each view drive, aim, zoom and take the picture."""
        stage = self.stage
        self._enter("trial_start", observer)
        self._steps(stage.steps_for(SETTLE_S), observer)
        for k, (bearing, radius) in enumerate(self.viewpoints):
            self.view = k
            self._enter("action_start", observer)
            self.robot.drive_to(self._arc(bearing, radius), self.object.pose.p)
            self._within(lambda: self.robot.arrived, DRIVE_LIMIT_S, observer)
            self._aim(self.view_draws[k])
            self._within(lambda: self.robot.aimed, AIM_LIMIT_S, observer)
            self._enter("action_end", observer)
            self._enter("pre_capture", observer)
        self._enter("trial_end", observer)

    def _within(self, done: Callable[[], bool], seconds: float, observer: Observer) -> None:
        limit = self.stage.steps + self.stage.steps_for(seconds)
        while not done() and self.stage.steps < limit:
            self._steps(1, observer)

    def _arc(self, bearing: float, radius: float) -> list[np.ndarray]:
        """Waypoints around the object from the robot's bearing and distance to the view's, at most
        :data:`WAYPOINT_STEP` apart, so the path never crosses the object."""
        centre = np.asarray(self.object.pose.p[:2])
        turn = _wrap(bearing - self._bearing)
        steps = max(1, int(np.ceil(abs(turn) / WAYPOINT_STEP)))
        path = []
        for i in range(1, steps + 1):
            angle = self._bearing + turn * i / steps
            distance = self._radius + (radius - self._radius) * i / steps
            path.append(centre + distance * np.array([np.cos(angle), np.sin(angle)]))
        self._bearing, self._radius = bearing, radius
        return path

    def _aim(self, view: TrialDraw) -> None:
        """Pan and tilt onto the tracked object centre and zoom for its distance (the tracker's errors in)."""
        centre = self.tracked_centre(view)
        yaw = self.robot.planar[2]
        mount = self.robot.mount()
        offset = centre - mount
        pan = _wrap(float(np.arctan2(offset[1], offset[0])) - yaw)
        tilt = float(np.arctan2(-offset[2], np.hypot(offset[0], offset[1])))
        distance = float(np.linalg.norm(offset)) * view["overhead.distance_scale"]
        self.robot.point(pan, tilt, zoom_for(distance))

    def tracked_centre(self, view: TrialDraw) -> np.ndarray:
        """The overhead tracker's estimate of the object's centre (world): the bounding box's centre, off by
        the view's drawn error in x and y."""
        lower, upper = self.instance.bounds
        local = (lower + upper) / 2
        pose = self.object.pose
        error = np.array([view["overhead.dx_m"], view["overhead.dy_m"], 0.0])
        return pose.to_transformation_matrix()[:3, :3] @ local + pose.p + error

    def capture(self) -> None:
        """Aim and zoom the camera as the head stands, and render."""
        assert self.camera is not None
        eye, forward = self.robot.lens()
        self.camera.zoom(float(np.rad2deg(self.robot.fov)))
        self.camera.aim(self.stage.to_table(eye), self.stage.to_table(eye + forward))
        self.camera.capture()


# --- recording ---------------------------------------------------------------------------------------


class StateLog:
    """The observer that writes a trial's events (``/afford/trial``, the episode's parameters on each) and
    the robot's and the object's state at :data:`STATE_RATE` to MCAP: what a viewing and a behaviour attempt
    share. The episode has ``stage``, ``robot``, ``instance``, ``object``, ``body``, ``action`` and
    ``parameters()``."""

    def __init__(self, writer: RecordingWriter, task: TrialTask, episode: Any) -> None:
        self.writer = writer
        self.task = task
        self.instance_id = episode.instance.id
        self.state_every = round(1.0 / episode.stage.spec.timestep) // STATE_RATE

    def event(self, episode: Any, phase: str) -> None:
        now = episode.stage.time_ns
        self.writer.write("/afford/trial", messages.trial_event(
            now, protocol=PROTOCOL, session=self.task.session, trial_index=self.task.index, phase=phase,
            object_id=self.instance_id, action=episode.action, seed=self.task.seed,
            parameters_json=json.dumps(episode.parameters(), sort_keys=True)), now)

    def stepped(self, episode: Any) -> None:
        if episode.stage.steps % self.state_every == 0:
            self._state(episode, episode.stage.time_ns)

    def _state(self, episode: Any, now: int) -> None:
        robot, write = episode.robot, self.writer.write
        write("/odom", robot.odometry(now), now)
        write("/joint_states", robot.joint_state(now), now)
        write("/ptz/state", robot.ptz_state(now), now)
        write("/groundtruth/objects", self._object_state(episode, now), now)

    def _object_state(self, episode: Any, now: int) -> Any:
        pose, body = episode.object.pose, episode.body
        return messages.msg_class("afford_msgs/msg/ObjectState")(
            header=messages.header(now, FRAMES["world"]), object_id=self.instance_id,
            pose=messages.pose(pose.p, pose.q),
            twist=messages.msg_class("geometry_msgs/msg/Twist")(linear=_vector3(body.linear_velocity),
                                                                angular=_vector3(body.angular_velocity)))


class McapLog(StateLog):
    """The observer that writes one instance's views to MCAP along the topic table above."""

    def __init__(self, writer: RecordingWriter, task: TrialTask, viewing: Viewing) -> None:
        super().__init__(writer, task, viewing)
        self.codec = viewing.config.image_codec
        self.colour = viewing.model.sensor("camera")
        self.images = 0

    def event(self, viewing: Viewing, phase: str) -> None:
        super().event(viewing, phase)
        if phase == "pre_capture":
            self._picture(viewing, viewing.stage.time_ns)

    def _picture(self, viewing: Viewing, now: int) -> None:
        viewing.capture()
        camera, frame, write = viewing.camera, FRAMES["camera"], self.writer.write
        assert camera is not None
        image = camera.image()
        if self.colour is not None:
            image = noisy_colour(image, viewing.sensing_rng, self.colour.for_trial(viewing.view_draws[viewing.view],
                                                                                   "camera"))
        write("/camera/color/image_raw", messages.image_message(image, "rgb8", now, frame, self.codec), now)
        write("/camera/color/camera_info", camera.camera_info(now), now)
        pose = camera.optical_pose
        write("/camera/pose", messages.pose_stamped(now, FRAMES["world"], pose.p, pose.q), now)
        write("/ptz/state", viewing.robot.ptz_state(now), now)
        write("/groundtruth/objects", self._object_state(viewing, now), now)
        write("/groundtruth/camera/color/mask",
              messages.image_from_array(camera.mask(viewing.object), "mono8", now, frame), now)
        self.images += 1


def record_trial(task: TrialTask) -> dict[str, Any]:
    """Record trial ``task.index`` (one instance's views, or in a behaviour session one attempt:
    :func:`recorder.hermans2011_behaviours.record_attempt`) to ``task.path``; returns its summary."""
    config = Config.from_json(dict(task.config))
    if config.behaviours:
        from recorder.hermans2011_behaviours import record_attempt  # it builds on this module

        return record_attempt(task, config)
    instance_id = config.instance_ids[task.index]
    viewing = Viewing(config, instance_id, task.seed, session_seed=task.session_seed, index=task.index)
    metadata = {**task.metadata(), "render": render_preset(config.render).metadata()}
    with RecordingWriter(task.path, compression=config.compression, metadata=metadata,
                         queue_size=RECORDING_QUEUE_SIZE) as writer:
        log = McapLog(writer, task, viewing)
        viewing.run(log)
    return {"instance": instance_id, "category": viewing.instance.category, "seed": task.seed,
            "images": log.images, "duration_s": round(viewing.stage.time_s, 6)}
