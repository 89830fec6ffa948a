"""The object library: household objects defined as data in ``assets/objects.yaml``, built as SAPIEN bodies.

An object is a list of primitive parts (box, cylinder, sphere) in its own frame: origin at the centre of its
bounding box, z up as it rests. Mass is spread over the colliding parts by volume and set explicitly, so a
compound's inertia is that of its real shape. Cylinders collide as capsules of the same radius and overall
length: PhysX's own cylinder gains energy while rolling, a capsule rolls smoothly, and a lying cylinder
touches the table along the same line either way; a part marked ``flat_ends`` (an upright bottle, which a
capsule's round end could not stand on) collides as PhysX's cylinder. PhysX has no rolling resistance, so
:class:`RollingResistance` applies it as a torque each step.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any, Literal

import numpy as np
import sapien
import yaml

from afford_data.errors import InputError

Shape = Literal["box", "cylinder", "sphere"]
GRAVITY = 9.81
_AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}
# SAPIEN's cylinders and capsules run along their local x axis; these rotations turn x onto each axis.
_AXIS_ROTATIONS = {"x": [1.0, 0.0, 0.0, 0.0], "y": [0.7071067811865476, 0.0, 0.0, 0.7071067811865476],
                   "z": [0.7071067811865476, 0.0, -0.7071067811865476, 0.0]}


class UnknownObject(InputError):
    """An object id that is not in the library."""


@dataclass(frozen=True)
class Part:
    """One primitive of an object, placed at ``offset`` in the object frame."""

    shape: Shape
    colour: tuple[float, float, float]
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    axis: Literal["x", "y", "z"] = "z"
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    collide: bool = True
    flat_ends: bool = False
    """A cylinder that collides as PhysX's flat-ended cylinder, not a capsule: one that stands on an end."""

    @property
    def volume(self) -> float:
        """Volume in m³."""
        if self.shape == "box":
            return float(np.prod(self.size))
        if self.shape == "cylinder":
            return float(np.pi * self.radius**2 * self.length)
        return float(4.0 / 3.0 * np.pi * self.radius**3)

    def inertia(self, mass: float) -> np.ndarray:
        """The 3×3 inertia tensor about the part's own centre, in the object frame, for ``mass``."""
        if self.shape == "box":
            x, y, z = self.size
            return np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * mass / 12.0
        if self.shape == "sphere":
            return np.eye(3) * 0.4 * mass * self.radius**2
        axis = _AXES[self.axis]
        along = 0.5 * mass * self.radius**2
        across = mass * (3.0 * self.radius**2 + self.length**2) / 12.0
        return across * np.eye(3) + (along - across) * np.outer(axis, axis)

    def lowest_z(self, rotation: np.ndarray, centre: np.ndarray) -> float:
        """The lowest world z of the part's surface for an object at ``rotation`` whose part centre is at
        ``centre`` (world)."""
        if self.shape == "box":
            return float(centre[2] - 0.5 * np.abs(rotation[2]) @ np.asarray(self.size))
        if self.shape == "sphere":
            return float(centre[2] - self.radius)
        up = float((rotation @ _AXES[self.axis])[2])
        return float(centre[2] - 0.5 * self.length * abs(up) - self.radius * np.sqrt(max(0.0, 1.0 - up * up)))

    def local_pose(self) -> sapien.Pose:
        """The pose of SAPIEN's primitive for this part in the object frame."""
        if self.shape == "cylinder":
            return sapien.Pose(list(self.offset), _AXIS_ROTATIONS[self.axis])
        return sapien.Pose(list(self.offset))


@dataclass(frozen=True)
class ObjectSpec:
    """An object of the library: parts, mass (kg), surface friction, restitution, rolling resistance."""

    id: str
    mass: float
    static_friction: float
    dynamic_friction: float
    parts: tuple[Part, ...]
    restitution: float = 0.1
    rolling_resistance: float = 0.0

    @property
    def colliding(self) -> tuple[Part, ...]:
        """The parts that take part in physics."""
        return tuple(p for p in self.parts if p.collide)

    @property
    def rest_height(self) -> float:
        """Height of the object origin above a support it rests on upright."""
        return -min(p.lowest_z(np.eye(3), np.asarray(p.offset)) for p in self.colliding)

    def lowest_z(self, pose: sapien.Pose) -> float:
        """The lowest world z of the object's colliding surface at ``pose``."""
        rotation = pose.to_transformation_matrix()[:3, :3]
        return min(p.lowest_z(rotation, pose.p + rotation @ np.asarray(p.offset)) for p in self.colliding)

    def mass_properties(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre of mass, 3×3 inertia tensor about it), in the object frame."""
        parts = self.colliding
        volumes = np.array([p.volume for p in parts])
        masses = self.mass * volumes / volumes.sum()
        centres = np.array([p.offset for p in parts], dtype=np.float64)
        com = masses @ centres / self.mass
        inertia = np.zeros((3, 3))
        for part, mass, centre in zip(parts, masses, centres, strict=True):
            d = centre - com
            inertia += part.inertia(float(mass)) + mass * (d @ d * np.eye(3) - np.outer(d, d))
        return com, inertia


def _part(data: dict[str, Any]) -> Part:
    fields = dict(data)
    for key in ("colour", "size", "offset"):
        if key in fields:
            fields[key] = tuple(float(v) for v in fields[key])
    part = Part(**fields)
    if part.shape not in ("box", "cylinder", "sphere"):
        raise ValueError(f"unknown part shape {part.shape!r}")
    if part.volume <= 0.0:
        raise ValueError(f"{part.shape} part with no volume: {data}")
    return part


@cache
def library(asset: str = "objects.yaml") -> dict[str, ObjectSpec]:
    """Every object of ``assets/<asset>`` (default the shared library; a protocol may keep its own) by id."""
    text = (resources.files("recorder") / "assets" / asset).read_text()
    specs = {}
    for object_id, data in yaml.safe_load(text).items():
        try:
            spec = ObjectSpec(
                id=object_id, mass=float(data["mass"]),
                static_friction=float(data["friction"]["static"]),
                dynamic_friction=float(data["friction"]["dynamic"]),
                restitution=float(data.get("restitution", 0.1)),
                rolling_resistance=float(data.get("rolling_resistance", 0.0)),
                parts=tuple(_part(p) for p in data["parts"]),
            )
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"{asset}: object {object_id!r} is malformed: {error}") from None
        if not spec.colliding:
            raise ValueError(f"{asset}: object {object_id!r} has no colliding part")
        specs[object_id] = spec
    return specs


def get(object_id: str, asset: str = "objects.yaml") -> ObjectSpec:
    """The object ``object_id`` of library ``asset``, or UnknownObject naming the known ids."""
    try:
        return library(asset)[object_id]
    except KeyError:
        raise UnknownObject(f"unknown object id {object_id!r}; known objects: {', '.join(library(asset))}") from None


def build(scene: sapien.Scene, spec: ObjectSpec, *, render: bool = True) -> sapien.Entity:
    """Add ``spec`` to ``scene`` as a dynamic body named after its id (visual parts only when ``render``)."""
    builder = scene.create_actor_builder()
    material = sapien.physx.PhysxMaterial(spec.static_friction, spec.dynamic_friction, spec.restitution)
    for part in spec.colliding:
        if part.shape == "box":
            builder.add_box_collision(part.local_pose(), half_size=[s / 2 for s in part.size], material=material)
        elif part.shape == "sphere":
            builder.add_sphere_collision(part.local_pose(), radius=part.radius, material=material)
        elif part.flat_ends:
            builder.add_cylinder_collision(part.local_pose(), radius=part.radius, half_length=part.length / 2,
                                           material=material)
        else:
            half_length = max(part.length / 2 - part.radius, 1e-4)
            builder.add_capsule_collision(part.local_pose(), radius=part.radius, half_length=half_length,
                                          material=material)
    if render:
        for part in spec.parts:
            look = sapien.render.RenderMaterial(base_color=[*part.colour, 1.0], roughness=0.55, specular=0.4)
            if part.shape == "box":
                builder.add_box_visual(part.local_pose(), half_size=[s / 2 for s in part.size], material=look)
            elif part.shape == "sphere":
                builder.add_sphere_visual(part.local_pose(), radius=part.radius, material=look)
            else:
                builder.add_cylinder_visual(part.local_pose(), radius=part.radius, half_length=part.length / 2,
                                            material=look)
    com, inertia = spec.mass_properties()
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    frame = np.eye(4)
    frame[:3, :3], frame[:3, 3] = axes, com
    builder.set_mass_and_inertia(spec.mass, sapien.Pose(frame), moments)
    return builder.build(name=spec.id)


def body_of(entity: sapien.Entity) -> sapien.physx.PhysxRigidDynamicComponent:
    """The dynamic rigid body of an object entity."""
    return entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)


class RollingResistance:
    """Rolling resistance of a round object: a torque of ``c·m·g·r`` against its horizontal spin, applied
    before every physics step (``r`` its rest height); it never reverses the spin within one step."""

    def __init__(self, entity: sapien.Entity, spec: ObjectSpec, timestep: float) -> None:
        self._body = body_of(entity)
        self._timestep = timestep
        radius = spec.rest_height
        self._torque = spec.rolling_resistance * spec.mass * GRAVITY * radius
        self._rolling_inertia = float(np.max(self._body.inertia)) + spec.mass * radius**2

    def apply(self) -> None:
        """Add this step's resisting torque, unless the body sleeps or does not spin."""
        if self._body.is_sleeping:
            return
        spin = np.asarray(self._body.angular_velocity, dtype=np.float64)
        spin[2] = 0.0
        speed = float(np.linalg.norm(spin))
        if speed < 1e-9:
            return
        magnitude = min(self._torque, speed * self._rolling_inertia / self._timestep)
        self._body.add_force_torque(np.zeros(3), -magnitude * spin / speed)
