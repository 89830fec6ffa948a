"""The articulated arm: a five-joint arm with a two-finger gripper after the Katana 6M (``assets/katana6m``),
position-driven joint by joint from inverse kinematics on SAPIEN's pinocchio model.

Motions are straight Cartesian lines of the fingertip centre (``ee_link``) at a fixed speed with short
constant-acceleration ramps, at a fixed tool orientation. A line is planned up front (one IK solve per
physics step, warm-started from the previous one) and played back through the joint drives, so the arm
moves and pushes through real contact. The links carry no gravity load, as the Katana's controller
compensates it; the drives are stiff enough that contact forces bend the path by well under a millimetre
(``stiffness_scale`` softens or stiffens them per trial, :mod:`recorder.variability`). Only :meth:`Arm.place`
sets the joints directly, before a trial, where the arm touches nothing.
"""

from __future__ import annotations

from collections import deque
from importlib import resources
from typing import Any

import numpy as np
import sapien

from afford_data import messages
from afford_data.errors import InputError
from recorder.scene import Stage

URDF = resources.files("recorder") / "assets" / "katana6m" / "katana6m.urdf"
EE_LINK = "ee_link"
ARM_JOINTS = 5
STIFFNESS = 3000.0
DAMPING = 150.0
LINK_FRICTION = (0.30, 0.25)
"""Static and dynamic friction of the arm's plastic shells and fingers."""
_SELF_COLLISION_GROUP = 1 << 30
TOOL_DOWN = (0.0, 0.0, 1.0, 0.0)
"""Quaternion (w, x, y, z) pointing the fingers straight down (half a turn about y)."""


class UnreachablePose(InputError):
    """A commanded pose the arm cannot reach."""


def tool_down(yaw: float = 0.0) -> np.ndarray:
    """The tool orientation with the fingers pointing down and the gripper turned by ``yaw`` about z."""
    turn = sapien.Pose(q=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    return (turn * sapien.Pose(q=list(TOOL_DOWN))).q


class Arm:
    """The arm fixed at ``base`` (a table-frame position) on ``stage``; call :meth:`update` before every
    physics step (it is registered in ``stage.before_step``); ``stiffness_scale`` scales the joint drives'
    stiffness (and their damping by its square root, keeping the damping ratio)."""

    def __init__(self, stage: Stage, base: tuple[float, float, float], *, yaw: float = 0.0,
                 stiffness_scale: float = 1.0) -> None:
        self._stage = stage
        loader = stage.scene.create_urdf_loader()
        builder = loader.load_file_as_articulation_builder(str(URDF))
        if not stage.render:
            for link in builder.link_builders:
                link.visual_records = []
        self.base_pose = sapien.Pose(stage.to_world(base), [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        builder.set_initial_pose(self.base_pose)
        self.articulation = builder.build(fix_root_link=True)
        self.articulation.name = "arm"
        material = sapien.physx.PhysxMaterial(*LINK_FRICTION, 0.0)
        for link in self.articulation.links:
            link.disable_gravity = True
            for shape in link.collision_shapes:
                shape.set_collision_groups([1, 1, _SELF_COLLISION_GROUP, 0])
                shape.set_physical_material(material)
        self.joints = self.articulation.active_joints
        self.joint_names = [joint.name for joint in self.joints]
        for joint in self.joints:
            joint.set_drive_property(STIFFNESS * stiffness_scale, DAMPING * float(np.sqrt(stiffness_scale)))
        self.links = {link.name: link for link in self.articulation.links}
        self._ee_index = [link.name for link in self.articulation.links].index(EE_LINK)
        self._model = self.articulation.create_pinocchio_model()
        self._mask = [1] * ARM_JOINTS + [0] * (len(self.joints) - ARM_JOINTS)
        self._plan: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque()
        self._target = np.zeros(len(self.joints))
        self.commanded = np.zeros(3)
        """The fingertip position (world) the current drive targets were solved for."""
        self.orientation = np.asarray(tool_down(yaw))
        stage.before_step.append(self.update)

    # --- kinematics --------------------------------------------------------------------------------

    def solve(self, position: np.ndarray, orientation: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """Joint positions putting the fingertip centre at ``position`` (world) with ``orientation``."""
        target = self.base_pose.inv() * sapien.Pose(list(position), list(orientation))
        q, ok, error = self._model.compute_inverse_kinematics(
            self._ee_index, target, initial_qpos=seed, active_qmask=self._mask, eps=1e-6, max_iterations=200)
        limits = np.array([joint.limit[0] for joint in self.joints])
        inside = bool(np.all(q >= limits[:, 0] - 1e-6) and np.all(q <= limits[:, 1] + 1e-6))
        if not ok or not inside:
            where = np.round(self._stage.to_table(position), 4).tolist()
            raise UnreachablePose(f"the arm cannot reach {where} (table frame): IK error {np.linalg.norm(error):.2g}"
                                  + ("" if inside else ", joint limits exceeded"))
        return np.asarray(q, dtype=np.float64)

    def place(self, position_table: tuple[float, float, float]) -> None:
        """Put the arm at rest with the fingertips at ``position_table``, kinematically (before a trial)."""
        position = self._stage.to_world(position_table)
        seed = np.array([0.0, 0.8, 1.5, 0.8] + [0.0] * (len(self.joints) - 4))
        q = self.solve(position, self.orientation, seed)
        self.articulation.set_qpos(q)
        self.articulation.set_qvel(np.zeros_like(q))
        self._plan.clear()
        self._hold(q, position)

    # --- motion ------------------------------------------------------------------------------------

    def move_line(self, end_table: tuple[float, float, float], speed: float, acceleration: float = 1.0) -> float:
        """Queue a straight line from the last commanded point to ``end_table`` at ``speed`` (m/s), with
        ramps at ``acceleration`` (m/s²); returns its duration in seconds."""
        start = self._plan[-1][2] if self._plan else self.commanded
        end = self._stage.to_world(end_table)
        dt = self._stage.spec.timestep
        distances, duration = _trapezoid(float(np.linalg.norm(end - start)), speed, acceleration, dt)
        direction = (end - start) / max(float(np.linalg.norm(end - start)), 1e-12)
        q = self._plan[-1][0] if self._plan else self._target
        for distance in distances:
            point = start + direction * distance
            q_next = self.solve(point, self.orientation, q)
            self._plan.append((q_next, (q_next - q) / dt, point))
            q = q_next
        return duration

    @property
    def idle(self) -> bool:
        """Whether every queued motion has been played."""
        return not self._plan

    def update(self) -> None:
        """Drive the joints to the next planned target (or hold the last one)."""
        if self._plan:
            q, qd, point = self._plan.popleft()
            for joint, target, velocity in zip(self.joints, q, qd, strict=True):
                joint.set_drive_target(float(target))
                joint.set_drive_velocity_target(float(velocity))
            self._target, self.commanded = q, point
            if not self._plan:
                self._hold(q, point)

    def _hold(self, q: np.ndarray, point: np.ndarray) -> None:
        for joint, target in zip(self.joints, q, strict=True):
            joint.set_drive_target(float(target))
            joint.set_drive_velocity_target(0.0)
        self._target, self.commanded = q, np.asarray(point, dtype=np.float64)

    # --- state -------------------------------------------------------------------------------------

    def ee_pose(self) -> sapien.Pose:
        """The fingertip centre's pose in world."""
        return self.links[EE_LINK].entity_pose

    def joint_state(self, time_ns: int) -> Any:
        """``sensor_msgs/msg/JointState`` of every joint (arm and fingers): positions and velocities."""
        return messages.joint_state(time_ns, self.joint_names, self.articulation.qpos, self.articulation.qvel)

    def ee_pose_message(self, time_ns: int) -> Any:
        """``geometry_msgs/msg/PoseStamped`` of the fingertip centre in ``world``."""
        pose = self.ee_pose()
        return messages.pose_stamped(time_ns, "world", pose.p, pose.q)


def _trapezoid(length: float, speed: float, acceleration: float, dt: float) -> tuple[list[float], float]:
    """Distances along a line of ``length`` at every step of a trapezoidal speed profile, and its duration."""
    if length <= 0.0:
        return [], 0.0
    ramp = speed / acceleration
    if length < speed * ramp:  # too short to reach full speed: a triangle profile
        ramp = np.sqrt(length / acceleration)
        speed = acceleration * ramp
    duration = 2 * ramp + (length - speed * ramp) / speed
    distances = []
    for step in range(1, int(np.ceil(duration / dt - 1e-9)) + 1):
        t = min(step * dt, duration)
        if t < ramp:
            distances.append(0.5 * acceleration * t * t)
        elif t > duration - ramp:
            distances.append(length - 0.5 * acceleration * (duration - t) ** 2)
        else:
            distances.append(0.5 * acceleration * ramp * ramp + speed * (t - ramp))
    return distances, duration
