"""The hand of the mar2015 rig: a fist holding a tool rigidly, one dynamic compound body driven to its targets.

The hand frame's origin is the hand centre; the tool is fixed in it by its tool set's grasp
(:meth:`recorder.tools.ToolSet.grasp_rotation`), the tooltip at :attr:`Hand.grasp`. For the ``ours`` set the
identity hand orientation is the table frame's, the tool hanging from the hand; for ``paper`` the hand frame
is the iCub's (spec §4).

The body is dynamic and weightless (the arm's controller compensates gravity) and follows its targets
through a six-axis PhysX drive of finite stiffness and force, the stand-in for a position-controlled arm:
one target per physics step along minimum-jerk paths (as the iCub's Cartesian controller moves), with the
path's velocity as the drive's velocity target. Where the tool meets the cube, contact forces act both
ways: the tool lowered onto the cube rests on it and presses with at most the drive's force, and as it is
dragged it pushes, tilts or drags the cube, or slides over it, as the contact says; nothing is stopped or
placed by script. The tool meets the table too, unlike the paper's simulator, where tools passed through it
(spec §5): nothing passes through an object here, and a head swept under the table scoops the cube up from
below on the way back (a front hook at +5 cm carried the cube to the rest pose, out of the eye's view).
"""

from __future__ import annotations

from collections import deque

import numpy as np
import sapien

from recorder import tools
from recorder.scene import Stage

FIST = (0.05, 0.06, 0.08)
"""Size of the fist around the grip (m)."""
TOOL_COLOUR = (0.10, 0.30, 0.90)
"""The tools' paint: flat (emissive), so a tool reads as one colour from every side."""
HAND_COLOUR = (0.80, 0.62, 0.50)
ANGULAR_SPEED = 1.5
"""Turning speed of moves that also rotate the hand (rad/s)."""
LINEAR_DRIVE = (3000.0, 80.0, 30.0)
"""Stiffness (N/m), damping (N s/m) and force limit (N) of the drive along each axis [assumed: a stiff
position-controlled arm; it lags 3 mm under a 10 N load (a 1 kg cube dragged at friction 1) and presses
with at most 30 N]."""
ANGULAR_DRIVE = (300.0, 6.0, 15.0)
"""Stiffness (N m/rad), damping (N m s/rad) and torque limit (N m) of the drive's rotation [assumed: 10 N at
the end of a 25 cm tool turns it by half a degree]."""


def _pose(rotation: np.ndarray, position: np.ndarray | tuple[float, ...] = (0.0, 0.0, 0.0)) -> sapien.Pose:
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = rotation, position
    return sapien.Pose(matrix)


class Hand:
    """A hand holding ``tool`` of ``tool_set`` in grasp ``pose`` (turned a further ``turn_deg`` about the
    handle) on ``stage``; :meth:`update` runs before every physics step (it is registered in
    ``stage.before_step``). ``stiffness_scale`` (linear, angular) scales the drive's stiffness, and its damping
    by the square root (the same damping ratio): the compliance of the arm and of the grasp, which lets the
    tool turn in the hand under load (:mod:`recorder.variability`)."""

    def __init__(self, stage: Stage, tool: tools.ToolSpec, pose: str, *, turn_deg: float = 0.0,
                 render: bool = True, tool_set: tools.ToolSet | None = None,
                 stiffness_scale: tuple[float, float] = (1.0, 1.0)) -> None:
        self._stage = stage
        self.tool = tool
        self.tool_set = tool_set or tools.TOOL_SETS[tools.DEFAULT_TOOL_SET]
        self.model = _pose(self.tool_set.grasp_rotation(pose, turn_deg), self.tool_set.origin_in_hand)
        """The tool's own frame (where its boxes are given) in the hand frame."""
        self.grasp = self.model * sapien.Pose(list(self.tool_set.tooltip))
        """The tool frame moved to the tooltip, in the hand frame: the grasp's turn about the handle plus
        ``turn_deg``, how far this hand-over missed it; the tooltip stays on the handle axis."""
        builder = stage.scene.create_actor_builder()
        material = sapien.physx.PhysxMaterial(*self.tool_set.tool_friction, 0.0)
        paint = sapien.render.RenderMaterial(base_color=[0.0, 0.0, 0.0, 1.0], emission=[*TOOL_COLOUR, 1.0],
                                             roughness=1.0, specular=0.0)
        skin = sapien.render.RenderMaterial(base_color=[*HAND_COLOUR, 1.0], roughness=0.7, specular=0.2)
        parts = [(self.model * sapien.Pose(list(box.centre)), box.size, paint) for box in tool.boxes]
        for local, size, look in [*parts, (sapien.Pose(), FIST, skin)]:
            half = [s / 2 for s in size]
            builder.add_box_collision(local, half_size=half, material=material)
            if render:
                builder.add_box_visual(local, half_size=half, material=look)
        self.entity = builder.build(name="hand")
        self.body = self.entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        self.body.disable_gravity = True
        self.drive = sapien.physx.PhysxDriveComponent(self.body)
        linear, angular = (_scaled(drive, scale) for drive, scale in zip((LINEAR_DRIVE, ANGULAR_DRIVE),
                                                                          stiffness_scale, strict=True))
        for axis in (self.drive.set_drive_property_x, self.drive.set_drive_property_y,
                     self.drive.set_drive_property_z):
            axis(*linear)
        self.drive.set_drive_property_slerp(*angular)
        self.entity.add_component(self.drive)
        self._plan: deque[tuple[sapien.Pose, np.ndarray, np.ndarray]] = deque()
        """Queued drive targets: (pose, linear velocity, angular velocity), one per physics step."""
        self.commanded = sapien.Pose()
        """The last drive target (or placement) of the hand, in world."""
        self._moving = False
        stage.before_step.append(self.update)

    # --- where things are -----------------------------------------------------------------------------

    @property
    def pose(self) -> sapien.Pose:
        """The hand frame in world (where the body is, which may lag its target)."""
        return self.entity.pose

    def tooltip_pose(self, hand_pose: sapien.Pose | None = None) -> sapien.Pose:
        """The tool frame at the tooltip in world, for the current or a given hand pose."""
        return (self.pose if hand_pose is None else hand_pose) * self.grasp

    def hand_for_tooltip(self, tooltip_world: np.ndarray, orientation: sapien.Pose | None = None) -> sapien.Pose:
        """The hand pose that puts the tooltip at ``tooltip_world`` with the hand's ``orientation``
        (default: aligned with the world axes)."""
        turn = sapien.Pose() if orientation is None else sapien.Pose(q=orientation.q)
        offset = (turn * self.grasp).p
        return sapien.Pose(list(np.asarray(tooltip_world, dtype=np.float64) - offset), list(turn.q))

    def hand_for_view(self, middle_world: np.ndarray, view_rotation: np.ndarray) -> sapien.Pose:
        """The hand pose that turns the tool set's view frame (:meth:`recorder.tools.ToolSet.view_frame`) to
        ``view_rotation`` (world axes) with the midpoint of the hand centre and the tooltip at ``middle_world``."""
        rotation = view_rotation @ self.tool_set.view_frame().T
        return _pose(rotation, np.asarray(middle_world, dtype=np.float64) - rotation @ self.grasp.p / 2)

    def pull_orientation(self, target_table_xy: np.ndarray | tuple[float, float]) -> sapien.Pose:
        """The hand's orientation (a pose at the origin) for a pull aimed at ``target_table_xy``."""
        return _pose(self.tool_set.pull_rotation(target_table_xy))

    # --- motion ---------------------------------------------------------------------------------------

    def place(self, pose: sapien.Pose) -> None:
        """Put the hand at ``pose`` at once, at rest (only where the tool touches nothing), and forget queued
        moves."""
        self._plan.clear()
        self.entity.set_pose(pose)
        self.body.set_linear_velocity(np.zeros(3))
        self.body.set_angular_velocity(np.zeros(3))
        self._target((pose, _STILL, _STILL))

    def move_to(self, target: sapien.Pose, speed: float) -> float:
        """Queue a minimum-jerk move from the last queued pose to ``target`` (world) at a mean ``speed``
        (m/s; turns at most :data:`ANGULAR_SPEED`); returns its duration in seconds."""
        start = self._plan[-1][0] if self._plan else self.commanded
        distance = float(np.linalg.norm(target.p - start.p))
        turn = 2.0 * float(np.arccos(min(1.0, abs(float(np.dot(start.q, target.q))))))
        duration = max(distance / speed, turn / ANGULAR_SPEED)
        steps = self._stage.steps_for(duration) if duration > 0 else 0
        if not steps:
            return duration
        tau = np.arange(steps + 1) / steps
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        rate = np.diff(s) / self._stage.spec.timestep
        linear = np.outer(rate, target.p - start.p).astype(np.float32)
        angular = np.outer(rate, _rotation_vector(start.q, target.q)).astype(np.float32)
        for step in range(1, steps + 1):
            pose = sapien.Pose(list(start.p + (target.p - start.p) * s[step]), _slerp(start.q, target.q, s[step]))
            self._plan.append((pose, linear[step - 1], angular[step - 1]))
        return duration

    @property
    def idle(self) -> bool:
        """Whether every queued move has been played."""
        return not self._plan

    def update(self) -> None:
        """Send the next drive target of the queued moves with the path's velocity (when idle: hold the last
        target at rest)."""
        if self._plan:
            self._target(self._plan.popleft())
        elif self._moving:
            self._target((self.commanded, _STILL, _STILL))

    def _target(self, target: tuple[sapien.Pose, np.ndarray, np.ndarray]) -> None:
        pose, linear, angular = target
        self.commanded = pose
        self._moving = bool(linear.any() or angular.any())
        self.drive.set_drive_target(pose)
        self.drive.set_drive_velocity_target(linear, angular)


_STILL = np.zeros(3, dtype=np.float32)


def _scaled(drive: tuple[float, float, float], scale: float) -> tuple[float, float, float]:
    """A drive's (stiffness, damping, force limit) with the stiffness scaled and the damping ratio kept."""
    stiffness, damping, limit = drive
    return stiffness * scale, damping * float(np.sqrt(scale)), limit


def _rotation_vector(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The world-frame rotation vector (axis times angle, rad) that turns unit quaternion ``a`` into ``b``
    (w, x, y, z) the short way, as :func:`_slerp` does."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if float(np.dot(a, b)) < 0.0:
        b = -b
    # b * conj(a): the turn applied in the world frame.
    w = b[0] * a[0] + b[1:] @ a[1:]
    vector = a[0] * b[1:] - b[0] * a[1:] - np.cross(b[1:], a[1:])
    norm = float(np.linalg.norm(vector))
    return vector / norm * 2.0 * float(np.arctan2(norm, w)) if norm > 1e-12 else np.zeros(3)


def _slerp(a: np.ndarray, b: np.ndarray, s: float) -> list[float]:
    """Spherical interpolation between unit quaternions ``a`` and ``b`` (w, x, y, z)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    dot = float(np.dot(a, b))
    if dot < 0.0:
        b, dot = -b, -dot
    if dot > 0.9995:
        q = a + (b - a) * s
    else:
        angle = np.arccos(dot)
        q = (np.sin((1.0 - s) * angle) * a + np.sin(s * angle) * b) / np.sin(angle)
    return list(q / np.linalg.norm(q))
