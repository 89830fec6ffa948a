"""The hand of the mar2015 rig: a fist holding a tool rigidly, built as one kinematic compound body.

The hand frame's origin is the hand centre (the grip on the handle); with the identity orientation its axes
are the table frame's, and the tool hangs from it with its tooltip at :data:`recorder.tools.TOOLTIP_IN_HAND`,
turned about the handle by the grasp (:func:`recorder.tools.grasp_yaw`). The body is driven by kinematic
targets, one per physics step, along minimum-jerk paths (as the iCub's Cartesian controller moves), so
PhysX sees its velocity and it pushes whatever it meets through contact.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import sapien

from recorder import tools
from recorder.scene import Stage

FIST = (0.05, 0.06, 0.08)
"""Size of the fist around the top of the handle (m)."""
TOOL_FRICTION = (0.40, 0.35)
TOOL_COLOUR = (0.10, 0.30, 0.90)
"""The tools' paint: flat (emissive), so a tool reads as one colour from every side."""
HAND_COLOUR = (0.80, 0.62, 0.50)
VERTICAL = float(np.cos(np.deg2rad(5.0)))
ANGULAR_SPEED = 1.5
"""Turning speed of moves that also rotate the hand (rad/s)."""


def yaw_rotation(yaw: float) -> list[float]:
    """The quaternion (w, x, y, z) of a turn by ``yaw`` radians about z."""
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


class Hand:
    """A hand holding ``tool`` in grasp ``pose`` (turned a further ``turn_deg`` about the handle) on
    ``stage``; :meth:`update` runs before every physics step (it is registered in ``stage.before_step``)."""

    def __init__(self, stage: Stage, tool: tools.ToolSpec, pose: str, *, turn_deg: float = 0.0,
                 render: bool = True) -> None:
        self._stage = stage
        self.tool = tool
        self.grasp = sapien.Pose(list(tools.TOOLTIP_IN_HAND),
                                 yaw_rotation(tools.grasp_yaw(pose) + float(np.deg2rad(turn_deg))))
        """The tool frame (origin at the tooltip) in the hand frame: the grasp's turn about the handle plus
        ``turn_deg``, how far this hand-over missed it; the tooltip stays on the handle axis."""
        builder = stage.scene.create_actor_builder()
        material = sapien.physx.PhysxMaterial(*TOOL_FRICTION, 0.0)
        paint = sapien.render.RenderMaterial(base_color=[0.0, 0.0, 0.0, 1.0], emission=[*TOOL_COLOUR, 1.0],
                                             roughness=1.0, specular=0.0)
        skin = sapien.render.RenderMaterial(base_color=[*HAND_COLOUR, 1.0], roughness=0.7, specular=0.2)
        parts = [(self.grasp * sapien.Pose(list(box.centre)), box.size, paint) for box in tool.boxes]
        for local, size, look in [*parts, (sapien.Pose(), FIST, skin)]:
            half = [s / 2 for s in size]
            builder.add_box_collision(local, half_size=half, material=material)
            if render:
                builder.add_box_visual(local, half_size=half, material=look)
        self.entity = builder.build_kinematic(name="hand")
        self.body = self.entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        self._plan: deque[sapien.Pose] = deque()
        self.commanded = sapien.Pose()
        """The last kinematic target (or placement) of the hand, in world."""
        stage.before_step.append(self.update)

    # --- where things are -----------------------------------------------------------------------------

    @property
    def pose(self) -> sapien.Pose:
        """The hand frame in world."""
        return self.entity.pose

    def tooltip_pose(self, hand_pose: sapien.Pose | None = None) -> sapien.Pose:
        """The tool frame (origin at the tooltip) in world, for the current or a given hand pose."""
        return (self.pose if hand_pose is None else hand_pose) * self.grasp

    def hand_for_tooltip(self, tooltip_world: np.ndarray, orientation: sapien.Pose | None = None) -> sapien.Pose:
        """The hand pose that puts the tooltip at ``tooltip_world`` with the hand's ``orientation``
        (default: aligned with the world axes)."""
        turn = sapien.Pose() if orientation is None else sapien.Pose(q=orientation.q)
        offset = (turn * sapien.Pose(list(tools.TOOLTIP_IN_HAND))).p
        return sapien.Pose(list(np.asarray(tooltip_world, dtype=np.float64) - offset), list(turn.q))

    # --- motion ---------------------------------------------------------------------------------------

    def place(self, pose: sapien.Pose) -> None:
        """Put the hand at ``pose`` at once (only where the tool touches nothing) and forget queued moves."""
        self._plan.clear()
        self.entity.set_pose(pose)
        self.body.set_kinematic_target(pose)
        self.commanded = pose

    def move_to(self, target: sapien.Pose, speed: float) -> float:
        """Queue a minimum-jerk move from the last queued pose to ``target`` (world) at a mean ``speed``
        (m/s; turns at most :data:`ANGULAR_SPEED`); returns its duration in seconds."""
        start = self._plan[-1] if self._plan else self.commanded
        distance = float(np.linalg.norm(target.p - start.p))
        turn = 2.0 * float(np.arccos(min(1.0, abs(float(np.dot(start.q, target.q))))))
        duration = max(distance / speed, turn / ANGULAR_SPEED)
        steps = self._stage.steps_for(duration) if duration > 0 else 0
        for step in range(1, steps + 1):
            tau = step / steps
            s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
            self._plan.append(sapien.Pose(list(start.p + (target.p - start.p) * s), _slerp(start.q, target.q, s)))
        return duration

    @property
    def idle(self) -> bool:
        """Whether every queued move has been played."""
        return not self._plan

    def stop(self) -> None:
        """Drop the queued moves; the hand stays where its last target put it."""
        self._plan.clear()

    def update(self) -> None:
        """Send the next kinematic target of the queued moves (nothing when idle: the hand holds still)."""
        if self._plan:
            self.commanded = self._plan.popleft()
            self.body.set_kinematic_target(self.commanded)

    def comes_down_on(self, entity: sapien.Entity, gap: float) -> bool:
        """Whether the hand or its tool, moving down, is within ``gap`` (m) of the top of ``entity``: a contact
        of the last step closer than ``gap`` whose normal is within 5° of vertical (over it, not beside it)."""
        pair = {self.entity.per_scene_id, entity.per_scene_id}
        for contact in self._stage.scene.get_contacts():
            bodies = {contact.bodies[0].entity.per_scene_id, contact.bodies[1].entity.per_scene_id}
            if bodies == pair and any(p.separation < gap and abs(p.normal[2]) > VERTICAL for p in contact.points):
                return True
        return False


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
