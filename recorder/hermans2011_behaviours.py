"""hermans2011's affordance ground truth, found by trying (section VI-A): "the robot was commanded to perform
each of its atomic behaviors of: push, shove (i.e. push-roll), grasp, lift, drag, carry, and traverse (attempt
to drive over)", and success or failure was recorded. Here the physics decides and a measured quantity with
a threshold stands in for the human who recorded it.

One attempt: the instance lies at the world origin, square to the world; the robot (:class:`Pioneer`, base,
PTZ head and the two-DOF gripper in one articulation) starts :data:`START_GAP_M` short of it, heading along
the approach direction (:data:`recorder.hermans2011.APPROACHES_DEG`, in the object's frame), and plays the
behaviour through its wheel, lift and paddle drives. The *bumper* is the gripper's back plate (on a Pioneer
with a gripper nothing else meets an object first); ``reach`` below is how far in front of the base's centre
the paddles' middle is (:data:`GRASP_X`). The behaviours and their success criteria:

- ``push`` (lift down, paddles open, :data:`PUSH_SPEED`): the back plate drives :data:`PUSH_TRAVEL_M` past
  the object's centre; pushable if the object moved with the bumper (when the base stopped, the object had
  gone at most :data:`KEPT_M` since it last touched the robot: a ball knocked away rolling is shoved, not
  pushed), moved on at least :data:`PUSHED_M` along the drive, stayed within the base's half width across it,
  and did not topple: its centre's height changed by less than :data:`TOPPLED_FRACTION` of its height.
- ``shove`` (push-roll: lift down, open, :data:`SHOVE_SPEED`): the base drives until the back plate is
  :data:`SHOVE_FOLLOW_M` past the object's near face, then brakes; rollable if, :data:`SHOVE_WATCH_S` later,
  the object had travelled at least :data:`ROLLED_M` since it last touched the robot, without toppling.
- ``grasp``: the base drives until the paddles' middle is over the object's centre, the paddles close and
  squeeze (:data:`recorder.hermans2011.GRIP_FORCE`) for :data:`GRIP_S`; graspable if, at the end, both
  paddles touch the object, its centre lies between them and they stand at least :data:`GRIPPED_M` apart
  (they did not close on nothing), and it did not topple.
- ``lift``: a grasp, then the lift rises 5 cm and holds for :data:`HOLD_S`; liftable if grasped and the
  object's lowest rise over the hold's second half is at least :data:`LIFTED_M`.
- ``drag``: a grasp, then the base reverses :data:`HAUL_M` with the lift down; dragable if grasped, the object
  came at least :data:`FOLLOWED_FRACTION` of that way, both paddles still touch it and it did not topple.
- ``carry``: a lift, then the base drives on :data:`HAUL_M`; carryable if lifted, the object came at least
  :data:`FOLLOWED_FRACTION` of that way, is still :data:`LIFTED_M` up at the end, and the base never tipped
  beyond :data:`TIPPED_DEG`.
- ``traverse`` (lift up, paddles open): the base drives until its rear is :data:`TRAVERSE_BEYOND_M` past the
  object's centre; traversable if it got there, the object lies behind its rear, moved less than
  :data:`TRAVERSED_SHIFT_M` (the base went over it, not through or round it) and the base never tipped beyond
  :data:`TIPPED_DEG`.

An instance affords a behaviour only if every approach succeeds (:func:`affordances`, the paper's rule for an
action that succeeds only from a constrained pose). Each attempt draws its own situation from the variability
model :data:`VARIABILITY` (``assets/variability/hermans2011_behaviours.yaml``): the object's yaw as it was set
down, the robot's lateral offset and heading on its way in, the floor's friction, the paddles' squeeze and the
wheels' speed; at level ``none`` every draw is nominal, and an attempt's outcome is a function of the instance,
the behaviour and the approach alone. An attempt's draw comes from its trial seed, so the same session seed
gives the same outcomes.

Towels (:func:`physical_instance`): a rigid stack of folded layers would stop the caster and the wheels like
a brick. A folded terry towel under a 5 kg wheel load flattens to a fraction of its loose thickness, and its
edge squashes into a ramp; so in these attempts a towel is one slab of its footprint and weight,
:data:`PRESSED_FRACTION` of its loose thickness (within :data:`PRESSED_LIMITS_M`), its top face inset by
:data:`EDGE_RAMP` times that thickness on every side (a ramp of about 14°), with the cloth's friction. The
viewing sessions keep the loose towel the pictures show.

A trial MCAP of an attempt (``afford record hermans2011 --behaviours``) carries ``/afford/trial``
(trial_start, action_start, action_end, trial_end; ``action`` is the behaviour; the parameters JSON holds the
instance, its attributes, the behaviour, the approach, the physics model, and from action_end on ``outcome``:
``success`` and the ``measures`` that decided it), and at 30 Hz ``/joint_states`` (:attr:`Pioneer.JOINTS`),
``/odom``, ``/ptz/state`` and ``/groundtruth/objects``, as the viewing sessions write them. The converter reads
the outcome from ``/afford/trial`` alone and labels the viewing session's pictures with :func:`affordances`'
rule (``converters.hermans2011``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import sapien

from afford_data.errors import InputError
from afford_data.schemas import HERMANS2011_BEHAVIOURS
from afford_data.write_queue import RECORDING_QUEUE_SIZE
from afford_data.writer import RecordingWriter
from recorder import hermans2011_objects as objects
from recorder.episode import Episode, Observer
from recorder.hermans2011 import (
    BACK_PLATE_SIZE,
    BASE_SIZE,
    BEHAVIOUR_VARIABILITY,
    BEHAVIOURS,
    FINGER_TRAVEL,
    FOV_LIMITS_DEG,
    GRIP_FORCE,
    LIFT_SPEED,
    LIFT_TRAVEL,
    PADDLE_SIZE,
    Config,
    Pioneer,
    StateLog,
    _rounded,
)
from recorder.scene import Stage, StageSpec
from recorder.session import TrialTask
from recorder.variability import TrialDraw, load_model, stream

AFFORDANCES = HERMANS2011_BEHAVIOURS
"""The affordance each behaviour's success shows (the paper's Fig. 8 names; the contract's)."""
TIMESTEP = 1.0 / 120.0
"""Physics step (s): pinching needs a finer one than the viewing drive's 60 Hz."""
PLATE_FRONT = BASE_SIZE[0] / 2 + 0.005 + BACK_PLATE_SIZE[0]
"""The back plate's front face ahead of the base's centre (m)."""
GRASP_X = PLATE_FRONT + PADDLE_SIZE[0] / 2
"""The paddles' middle ahead of the base's centre (m)."""
PADDLE_TIPS = PLATE_FRONT + PADDLE_SIZE[0]
START_GAP_M = 0.3
"""The paddles' tips start this far short of the object's near face."""
SETTLE_S, LIMIT_S, AFTER_S = 0.5, 15.0, 1.0
"""Settling before, the longest drive, and the wait after a behaviour's last move (s)."""
PUSH_SPEED, SHOVE_SPEED, GRASP_SPEED, HAUL_SPEED, TRAVERSE_SPEED = 0.3, 0.6, 0.2, 0.2, 0.3
PUSH_TRAVEL_M, PUSHED_M, KEPT_M = 0.3, 0.15, 0.10
SHOVE_FOLLOW_M, SHOVE_WATCH_S, ROLLED_M = 0.05, 2.0, 0.25
GRIP_S, GRIPPED_M = 1.5, 0.02
HOLD_S, LIFTED_M = 2.0, 0.03
HAUL_M, FOLLOWED_FRACTION = 0.5, 0.8
TRAVERSE_BEYOND_M, TRAVERSED_SHIFT_M = 0.4, 0.15
TOPPLED_FRACTION, TIPPED_DEG = 0.25, 25.0
PRESSED_FRACTION, PRESSED_LIMITS_M, EDGE_RAMP = 0.2, (0.005, 0.015), 4.0
"""A towel under a wheel: a fifth of its loose thickness, 5 to 15 mm (assumed: terry pile flattens under a
few newtons per square centimetre), the edge a ramp four times as long as it is high."""
VARIABILITY = BEHAVIOUR_VARIABILITY
"""The behaviour attempts' variability model (:func:`recorder.variability.load_model`)."""


@dataclass(frozen=True)
class Attempt:
    """One try of a behaviour on an instance from one approach, its outcome and what decided it."""

    instance: str
    behaviour: str
    approach_deg: float
    success: bool
    measures: dict[str, float | bool]

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict."""
        return asdict(self)


def physical_instance(instance: objects.Instance) -> objects.Instance:
    """The instance as the behaviours meet it: towels pressed to a thin ramp-edged slab (module docstring),
    everything else as it is."""
    if instance.category != "towel":
        return instance
    lower, upper = instance.bounds
    thickness = float(np.clip(PRESSED_FRACTION * upper[2], *PRESSED_LIMITS_M))
    inset = EDGE_RAMP * thickness
    bottom = np.array([[x, y, 0.0] for x in (lower[0], upper[0]) for y in (lower[1], upper[1])])
    top = np.array([[x - np.sign(x) * inset, y - np.sign(y) * inset, thickness] for x, y, _ in bottom])
    cloth = instance.colliding[0]
    return replace(instance, parts=(replace(cloth, name="pressed", points=np.concatenate([bottom, top])),))


class Trying(Episode):
    """One attempt of ``behaviour`` on ``instance_id`` from ``approach_deg`` on a physics-only stage, in the
    situation ``draw`` (:data:`VARIABILITY`'s values; None: every one nominal) drawn at ``level``."""

    def __init__(self, instance_id: str, behaviour: str, approach_deg: float, draw: TrialDraw | None = None,
                 level: str = "none") -> None:
        if behaviour not in BEHAVIOURS:
            raise InputError(f"behaviour must be one of {', '.join(BEHAVIOURS)}, got {behaviour!r}")
        self.instance = objects.get(instance_id)
        self.physical = physical_instance(self.instance)
        self.behaviour = behaviour
        self.approach_deg = float(approach_deg)
        self.draw: TrialDraw = {**load_model(VARIABILITY, "none").nominal(), **(draw or {})}
        self.level = level
        d = self.draw
        self.stage = Stage(StageSpec(timestep=TIMESTEP, table=False), render=False)
        _scale_friction(self.stage.floor, d["floor.friction_scale"])
        # The object turned by its drawn yaw; the robot drives on a line turned by its heading error and
        # offset across by its lateral error, believing it drives the nominal approach.
        yaw = np.deg2rad(d["placement.yaw_deg"])
        self.object_start = sapien.Pose([0.0, 0.0, 0.0005], [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        self.object = objects.build(self.stage.scene, self.physical, self.object_start, render=False)
        self.body = self.object.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        heading = np.deg2rad(self.approach_deg + d["approach.heading_deg"])
        self.along = np.array([np.cos(heading), np.sin(heading)])
        self.across = np.array([-np.sin(heading), np.cos(heading)])
        self.line = self.across * d["approach.lateral_m"]
        """The drive line's point nearest the object's centre (the world origin)."""
        self.speed_scale = d["drive.speed_scale"]
        lower, upper = self.physical.bounds
        corners = np.array([[x, y] for x in (lower[0], upper[0]) for y in (lower[1], upper[1])])
        turned = corners @ np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
        self.near_face = float(np.min(turned @ self.along))
        """Where the object's footprint begins along the drive (its centre at 0)."""
        self.height = float(upper[2])
        self.centre_height = self._centre_height()
        self.start_z = float(self.object.pose.p[2])
        start = self.line + self.along * (self.near_face - START_GAP_M - PADDLE_TIPS)
        self.robot = Pioneer(self.stage, float(start[0]), float(start[1]), float(heading),
                             fov_deg=FOV_LIMITS_DEG[1])
        self.robot.squeeze_with(GRIP_FORCE * d["gripper.force_scale"])
        self._robot_bodies = {link.entity for link in self.robot.articulation.links}
        self._paddles = [link.entity for link in self.robot.gripper_links[1:]]
        self.tipped = 0.0
        self.last_contact: np.ndarray | None = None
        """The object's (x, y) when it last touched the robot."""
        self.outcome: Attempt | None = None
        self.phase = "trial_start"

    @property
    def action(self) -> str:
        """The action of ``/afford/trial``: the behaviour."""
        return self.behaviour

    def parameters(self) -> dict[str, Any]:
        """The attempt's parameters for ``/afford/trial`` (its outcome once the behaviour is over)."""
        parameters: dict[str, Any] = {
            "instance": self.instance.id, "category": self.instance.category, "kind": self.instance.kind,
            "attributes": self.instance.attributes(), "behaviour": self.behaviour,
            "affordance": AFFORDANCES[self.behaviour], "approach_deg": self.approach_deg,
            "physics": {"timestep_s": TIMESTEP, "pressed_towel": self.physical is not self.instance},
            "object_start": {"position": _rounded(self.object_start.p),
                             "quaternion_wxyz": _rounded(self.object_start.q), "frame": "world"},
            "variability": {"level": self.level, "draw": self.draw},
        }
        if self.outcome is not None:
            parameters["outcome"] = {"success": self.outcome.success, "measures": self.outcome.measures}
        return parameters

    # --- the loop

    def run(self, observer: Observer) -> None:
        """Settle, play the behaviour, measure its outcome."""
        self._enter("trial_start", observer)
        self._for(SETTLE_S, observer)
        self._enter("action_start", observer)
        measures = getattr(self, f"_{self.behaviour}")(observer)
        success = bool(measures.pop("success"))
        self.outcome = Attempt(self.instance.id, self.behaviour, self.approach_deg, success,
                               {k: v if isinstance(v, bool) else round(float(v), 4) for k, v in measures.items()})
        self._enter("action_end", observer)
        self._enter("trial_end", observer)

    def _tick(self, observer: Observer) -> None:
        """One physics step under ``observer``, keeping the tilt and contact records."""
        self._steps(1, observer)
        self.tipped = max(self.tipped, _tilt_deg(self.robot.base_pose))
        if self._touching(self._robot_bodies):
            self.last_contact = np.asarray(self.object.pose.p[:2], dtype=np.float64)

    def _for(self, seconds: float, observer: Observer, each: Callable[[], None] | None = None) -> None:
        for _ in range(self.stage.steps_for(seconds)):
            self._tick(observer)
            if each is not None:
                each()

    def _drive(self, goal_along: float, speed: float, observer: Observer, *, reverse: bool = False,
               stop: Callable[[], bool] | None = None) -> bool:
        """Drive the base's centre to ``goal_along`` on the approach line (or until ``stop``); whether it
        arrived (or stopped) within :data:`LIMIT_S`."""
        self.robot.drive_to([self.line + self.along * goal_along], speed=speed * self.speed_scale, reverse=reverse)
        for _ in range(self.stage.steps_for(LIMIT_S)):
            if self.robot.arrived or (stop is not None and stop()):
                self.robot.drive_to([])
                return True
            self._tick(observer)
        self.robot.drive_to([])
        return False

    # --- measures

    def _touching(self, entities: Iterable[sapien.Entity]) -> bool:
        wanted = set(entities)
        for contact in self.stage.scene.get_contacts():
            a, b = (body.entity for body in contact.bodies)
            if ((a is self.object and b in wanted) or (b is self.object and a in wanted)) and any(
                    np.linalg.norm(point.impulse) > 0 for point in contact.points):
                return True
        return False

    def _centre_height(self) -> float:
        lower, upper = self.physical.bounds
        return float((self.object.pose * sapien.Pose((lower + upper) / 2)).p[2])

    def _along(self) -> float:
        return float(self.object.pose.p[:2] @ self.along)

    def _base_along(self) -> float:
        return float(self.robot.base_pose.p[:2] @ self.along)

    def _posture(self) -> dict[str, float | bool]:
        pose = self.object.pose
        drop = self.centre_height - self._centre_height()
        return {"object_along_m": self._along(), "object_across_m": float((pose.p[:2] - self.line) @ self.across),
                "object_centre_drop_m": drop, "upright": abs(drop) < TOPPLED_FRACTION * self.height,
                "base_along_m": self._base_along(), "base_tipped_deg": self.tipped}

    def _held(self) -> dict[str, float | bool]:
        """Whether the paddles hold the object: both touch it, its centre lies between them, they stand apart."""
        lift, opening = self.robot.gripper
        gripper = self.robot.gripper_links[0].entity_pose  # its origin on the base's front face
        lower, upper = self.physical.bounds
        local = (gripper.inv() * self.object.pose * sapien.Pose((lower + upper) / 2)).p
        inside = local[0] - (PLATE_FRONT - BASE_SIZE[0] / 2)  # from the back plate's face
        between = bool(abs(local[1]) < opening / 2 and 0.0 <= inside <= PADDLE_SIZE[0])
        touching = all(self._touching([paddle]) for paddle in self._paddles)
        return {"paddle_opening_m": opening, "lift_m": lift, "centre_between_paddles": between,
                "both_paddles_touch": touching,
                "held": touching and between and opening >= GRIPPED_M}

    def _since_contact(self) -> float:
        """How far the object has travelled since it last touched the robot (0 if it never did)."""
        if self.last_contact is None:
            return 0.0
        return float(np.linalg.norm(self.object.pose.p[:2] - self.last_contact))

    def _rise(self) -> float:
        return float(self.object.pose.p[2]) - self.start_z

    # --- the behaviours: each returns its measures and ``success``

    def _push(self, observer: Observer) -> dict[str, Any]:
        arrived = self._drive(PUSH_TRAVEL_M - PLATE_FRONT, PUSH_SPEED, observer)
        ahead = self._since_contact()
        self._for(AFTER_S, observer)
        m = self._posture()
        m.update(arrived=arrived, travel_since_contact_at_stop_m=ahead, kept=ahead <= KEPT_M)
        m["success"] = (m["kept"] and m["object_along_m"] >= PUSHED_M and abs(m["object_across_m"]) < BASE_SIZE[1] / 2
                        and m["upright"])
        return m

    def _shove(self, observer: Observer) -> dict[str, Any]:
        self._drive(self.near_face + SHOVE_FOLLOW_M - PLATE_FRONT + 1.0, SHOVE_SPEED, observer,
                    stop=lambda: self._base_along() + PLATE_FRONT >= self.near_face + SHOVE_FOLLOW_M)
        self._for(SHOVE_WATCH_S, observer)
        m = self._posture()
        m["touched"] = self.last_contact is not None
        m["travel_after_contact_m"] = self._since_contact()
        m["success"] = m["travel_after_contact_m"] >= ROLLED_M and m["upright"]
        return m

    def _grasp(self, observer: Observer, *, lift: bool = False) -> dict[str, Any]:
        """Drive the paddles over the object and close them (and lift, when ``lift``); the hold measures."""
        arrived = self._drive(-GRASP_X, GRASP_SPEED, observer)
        self.robot.grip(lift=0.0, close=FINGER_TRAVEL)
        self._for(GRIP_S, observer)
        m = {**self._posture(), **self._held(), "arrived": arrived}
        m["grasped"] = m["success"] = m["held"] and m["upright"]
        if lift:
            self.robot.grip(lift=LIFT_TRAVEL, close=FINGER_TRAVEL)
            self._for(LIFT_TRAVEL / LIFT_SPEED + HOLD_S / 2, observer)
            rises: list[float] = []
            self._for(HOLD_S / 2, observer, lambda: rises.append(self._rise()))
            m["lowest_rise_m"] = min(rises)
            m["lifted"] = m["grasped"] and m["lowest_rise_m"] >= LIFTED_M
        return m

    def _lift(self, observer: Observer) -> dict[str, Any]:
        m = self._grasp(observer, lift=True)
        m["success"] = m["lifted"]
        return m

    def _drag(self, observer: Observer) -> dict[str, Any]:
        m = self._grasp(observer)
        start = self._along()
        self._drive(-GRASP_X - HAUL_M, HAUL_SPEED, observer, reverse=True)
        self._for(AFTER_S, observer)
        after = {**self._posture(), **self._held()}
        followed = start - self._along()
        m.update({f"end_{k}": v for k, v in after.items()}, followed_m=followed)
        m["success"] = (m["grasped"] and followed >= FOLLOWED_FRACTION * HAUL_M and after["both_paddles_touch"]
                        and after["upright"])
        return m

    def _carry(self, observer: Observer) -> dict[str, Any]:
        m = self._grasp(observer, lift=True)
        start = self._along()
        self._drive(-GRASP_X + HAUL_M, HAUL_SPEED, observer)
        self._for(AFTER_S, observer)
        followed = self._along() - start
        m.update(followed_m=followed, end_rise_m=self._rise(), base_tipped_deg=self.tipped)
        m["success"] = (m["lifted"] and followed >= FOLLOWED_FRACTION * HAUL_M and m["end_rise_m"] >= LIFTED_M
                        and self.tipped < TIPPED_DEG)
        return m

    def _traverse(self, observer: Observer) -> dict[str, Any]:
        self.robot.grip(lift=LIFT_TRAVEL, close=0.0)
        self._for(LIFT_TRAVEL / LIFT_SPEED, observer)
        arrived = self._drive(TRAVERSE_BEYOND_M + BASE_SIZE[0] / 2, TRAVERSE_SPEED, observer)
        self._for(AFTER_S, observer)
        m = self._posture()
        shift = float(np.linalg.norm(self.object.pose.p[:2]))
        m.update(arrived=arrived, object_shift_m=shift)
        m["success"] = (arrived and m["object_along_m"] < m["base_along_m"] - BASE_SIZE[0] / 2
                        and shift < TRAVERSED_SHIFT_M and self.tipped < TIPPED_DEG)
        return m


class Quiet:
    """An observer that records nothing (:func:`try_behaviour`, and the clean-up attempts of
    :mod:`recorder.hermans2011_online`)."""

    def event(self, episode: Any, phase: str) -> None: ...

    def stepped(self, episode: Any) -> None: ...


def try_behaviour(instance_id: str, behaviour: str, approach_deg: float, draw: TrialDraw | None = None) -> Attempt:
    """Try ``behaviour`` on ``instance_id`` from ``approach_deg`` in the situation ``draw`` (None: nominal;
    physics only, nothing recorded); the criteria are in the module docstring."""
    trying = Trying(instance_id, behaviour, approach_deg, draw)
    trying.run(Quiet())
    assert trying.outcome is not None
    return trying.outcome


def attempt_draw(level: str, seed: int) -> TrialDraw:
    """The situation of the attempt of trial seed ``seed`` at variability ``level``."""
    return load_model(VARIABILITY, level).draw(stream(seed, "draw"))


def affordances(attempts: Iterable[Attempt]) -> dict[str, dict[str, bool]]:
    """Per instance, each affordance tried: present only if every approach of its behaviour succeeded."""
    labels: dict[str, dict[str, bool]] = {}
    for attempt in attempts:
        name = AFFORDANCES[attempt.behaviour]
        row = labels.setdefault(attempt.instance, {})
        row[name] = row.get(name, True) and attempt.success
    return labels


def _scale_friction(entity: sapien.Entity, scale: float) -> None:
    """Scale the friction coefficients of every collision shape of the static ``entity`` (the floor)."""
    for shape in entity.find_component_by_type(sapien.physx.PhysxRigidStaticComponent).collision_shapes:
        material = shape.physical_material
        shape.set_physical_material(sapien.physx.PhysxMaterial(material.static_friction * scale,
                                                               material.dynamic_friction * scale,
                                                               material.restitution))


def _tilt_deg(pose: sapien.Pose) -> float:
    """How far ``pose``'s z axis leans from the vertical, in degrees."""
    up = pose.to_transformation_matrix()[2, 2]
    return float(np.rad2deg(np.arccos(np.clip(up, -1.0, 1.0))))


def record_attempt(task: TrialTask, config: Config) -> dict[str, Any]:
    """Record trial ``task.index`` of a behaviour session (:meth:`Config.attempt`) to ``task.path``; returns
    its summary (the attempt's outcome and measures)."""
    instance_id, behaviour, approach = config.attempt(task.index)
    trying = Trying(instance_id, behaviour, approach, attempt_draw(config.variability, task.seed),
                    config.variability)
    with RecordingWriter(task.path, compression=config.compression, metadata=task.metadata(),
                         queue_size=RECORDING_QUEUE_SIZE) as writer:
        log = StateLog(writer, task, trying)
        trying.run(log)
    assert trying.outcome is not None
    return {**trying.outcome.to_json(), "category": trying.instance.category,
            "affordance": AFFORDANCES[behaviour], "seed": task.seed, "duration_s": round(trying.stage.time_s, 6),
            "object_end": _rounded(trying.object.pose.p)}
