"""The hermans2011 objects: a seeded, procedural library of six categories (balls, books, boxes, containers,
shoes, towels) with the paper's 23 attributes, built as textured SAPIEN bodies.

Categories, kinds and their real ranges are data (``assets/hermans2011/categories.yaml``), the seven
materials' density, friction and looks too (``assets/hermans2011/materials.yaml``). An instance is a list of
convex parts (the collision decomposition and the visual meshes at once): a shoe is a sole, a heel and a
two-piece upper; a mug a cylinder with a handle of five segments; a towel a stack of soft-edged folded
layers. The object frame has its origin on the floor under the centre of the instance's footprint, z up as it
rests, so the measured height is the largest z and the width the longer side of the footprint (the paper's
"diameter of its footprint"). The instance's weight is drawn from its kind's real range (books: from a bound
book's density, towels: from the cloth's weight per area; a bottle's or pitcher's contents, water filling a drawn
share of its capacity, add theirs) and spread over the colliding parts in proportion to material density ×
volume. Each part's material gives it a procedural texture (wood grain, cloth weave, paper fibres, glossy
plastic, speckled rubber, brushed metal, glazed ceramic), seeded and baked with its colour.

The library is a pure function of :data:`LIBRARY_SEED` and the YAML: every session sees the same objects.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, replace
from functools import cache, cached_property
from importlib import resources
from typing import Any

import numpy as np
import sapien
import trimesh
import yaml

from afford_data.errors import InputError

LIBRARY_SEED = 2011
WATER_DENSITY = 1000.0
"""kg/m³, for a container's contents (``fill`` in ``categories.yaml``)."""
COLOURS = ("blue", "red", "yellow", "purple", "green", "orange", "black", "white", "gray")
SHAPES = ("2D-boxy", "3D-boxy", "cylindrical", "spherical")
MATERIALS = ("cloth", "ceramic", "metal", "paper", "plastic", "rubber", "wood")
ATTRIBUTES = (*(f"shape_{s.lower().replace('-', '_')}" for s in SHAPES), *(f"colour_{c}" for c in COLOURS),
              *(f"material_{m}" for m in MATERIALS), "height_cm", "width_cm", "weight_kg")
"""The paper's 23 attributes in a fixed order: 4 shapes, 9 colours, 7 materials (binary), height and width
(cm), weight (kg)."""
TEXTURE_SIZE = 128
TEXTURE_TILE_M = 0.08
"""Metres of surface one texture tile covers."""
RESTITUTION = 0.1


class UnknownInstance(InputError):
    """An instance id that is not in the library."""


@dataclass(frozen=True, eq=False)
class Part:
    """One convex piece of an instance: its points (object frame, metres), material and colour (a name of
    :data:`COLOURS` and its sRGB shade). ``trim`` parts are visual details whose colour is not a label;
    ``collide: False`` parts are visual only; ``secondary`` paints a second colour in a pattern."""

    name: str
    points: np.ndarray
    material: str
    colour: str
    rgb: tuple[float, float, float]
    smooth: bool = True
    collide: bool = True
    trim: bool = False
    sphere: float = 0.0
    """Radius when the part is a sphere about the mean of its points (it then collides as an exact sphere)."""
    secondary: tuple[str, tuple[float, float, float], str] | None = None
    """(colour name, sRGB, pattern: ``patches``, ``seams`` or ``band``)."""

    @cached_property
    def hull(self) -> trimesh.Trimesh:
        """The part's convex mesh (computed once; do not modify it)."""
        return trimesh.convex.convex_hull(self.points)


@dataclass(frozen=True, eq=False)
class Instance:
    """One object of the library with its attributes."""

    id: str
    category: str
    kind: str
    shape: tuple[str, ...]
    colours: tuple[str, ...]
    materials: tuple[str, ...]
    weight_kg: float
    parts: tuple[Part, ...]
    seed: int
    fill: float = 0.0
    """The share of a container's capacity filled with water (its weight is in ``weight_kg``)."""

    @property
    def colliding(self) -> tuple[Part, ...]:
        """The parts that take part in physics."""
        return tuple(p for p in self.parts if p.collide)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) lower and upper corner of all parts' points."""
        points = np.concatenate([p.points for p in self.parts])
        return np.stack([points.min(axis=0), points.max(axis=0)])

    @property
    def height_cm(self) -> float:
        """Height as it rests, in cm."""
        return float(self.bounds[1, 2] * 100.0)

    @property
    def width_cm(self) -> float:
        """The longer side of the footprint, in cm."""
        extent = self.bounds[1] - self.bounds[0]
        return float(max(extent[0], extent[1]) * 100.0)

    def attributes(self) -> dict[str, float]:
        """The 23 attributes (:data:`ATTRIBUTES`): binary ones as 0.0 or 1.0, sizes rounded to 0.01 cm,
        weight to 1 g."""
        values: dict[str, float] = {}
        for shape in SHAPES:
            values[f"shape_{shape.lower().replace('-', '_')}"] = float(shape in self.shape)
        for colour in COLOURS:
            values[f"colour_{colour}"] = float(colour in self.colours)
        for material in MATERIALS:
            values[f"material_{material}"] = float(material in self.materials)
        values["height_cm"] = round(self.height_cm, 2)
        values["width_cm"] = round(self.width_cm, 2)
        values["weight_kg"] = round(self.weight_kg, 3)
        return values

    def part_masses(self) -> np.ndarray:
        """Each colliding part's mass (kg): the weight in proportion to material density × volume."""
        share = np.array([materials()[p.material]["density"] * _volume(p) for p in self.colliding])
        return self.weight_kg * share / share.sum()

    def mass_properties(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre of mass, 3×3 inertia tensor about it) in the object frame."""
        masses = self.part_masses()
        centres, tensors = [], []
        for part, mass in zip(self.colliding, masses, strict=True):
            if part.sphere:
                centres.append(part.points.mean(axis=0))
                tensors.append(np.eye(3) * 0.4 * mass * part.sphere**2)
                continue
            hull = part.hull  # of density 1: its inertia scales with the part's density
            centres.append(hull.center_mass)
            tensors.append(hull.moment_inertia * mass / (hull.volume * hull.density))
        com = masses @ np.array(centres) / masses.sum()
        inertia = np.zeros((3, 3))
        for tensor, mass, centre in zip(tensors, masses, centres, strict=True):
            d = centre - com
            inertia += tensor + mass * (d @ d * np.eye(3) - np.outer(d, d))
        return com, inertia


def _volume(part: Part) -> float:
    return 4.0 / 3.0 * np.pi * part.sphere**3 if part.sphere else float(part.hull.volume)


# --- data ----------------------------------------------------------------------------------------------


def _asset(name: str) -> dict[str, Any]:
    return yaml.safe_load((resources.files("recorder") / "assets" / "hermans2011" / name).read_text())


@cache
def materials() -> dict[str, dict[str, Any]]:
    """``materials.yaml``: density, friction and looks of each material."""
    return _asset("materials.yaml")


@cache
def categories() -> dict[str, Any]:
    """``categories.yaml``: colours and the six categories."""
    return _asset("categories.yaml")


@cache
def library() -> tuple[Instance, ...]:
    """Every instance, category by category (``ball_01`` …), generated from :data:`LIBRARY_SEED`."""
    data = categories()
    instances = []
    for category_index, (category, spec) in enumerate(data["categories"].items()):
        kinds = list(spec["kinds"].items())
        for k in range(int(spec["count"])):
            kind, kind_spec = kinds[k % len(kinds)]
            seed = int(np.random.SeedSequence([LIBRARY_SEED, category_index, k]).generate_state(1)[0])
            instances.append(_instance(f"{category}_{k + 1:02d}", category, tuple(spec["shape"]), kind,
                                       kind_spec, np.random.default_rng(seed), seed))
    return tuple(instances)


def get(instance_id: str) -> Instance:
    """The instance ``instance_id``, or UnknownInstance naming the categories' ids."""
    for instance in library():
        if instance.id == instance_id:
            return instance
    raise UnknownInstance(f"unknown hermans2011 object {instance_id!r}; ids are ball_01 … "
                          f"({', '.join(categories()['categories'])})")


# --- generation -----------------------------------------------------------------------------------------


def _instance(instance_id: str, category: str, shape: tuple[str, ...], kind: str, spec: dict[str, Any],
              rng: np.random.Generator, seed: int) -> Instance:
    names = spec["colours"][int(rng.integers(len(spec["colours"])))]
    shades = [_shade(name, rng) for name in names]
    part_materials = dict(spec["materials"])
    for role, options in spec.get("alternatives", {}).items():
        choice = options[int(rng.integers(len(options)))]
        part_materials = {r: choice if m == part_materials[role] else m for r, m in part_materials.items()}
    geometry = spec["geometry"]
    parts, weight = GEOMETRIES[geometry](spec, rng, part_materials, list(zip(names, shades, strict=True)))
    if weight is None:
        weight = float(rng.uniform(*spec["weight"]))
    fill = float(rng.uniform(*spec["fill"])) if "fill" in spec else 0.0
    weight += fill * WATER_DENSITY * _capacity(parts)
    points = np.concatenate([p.points for p in parts])
    shift = np.array([*(points[:, :2].min(axis=0) + points[:, :2].max(axis=0)) / 2, points[:, 2].min()])
    parts = [replace(p, points=p.points - shift) for p in parts]  # the origin under the footprint's centre
    labelled = {p.colour for p in parts if not p.trim} | {p.secondary[0] for p in parts if p.secondary}
    used = {p.material for p in parts} | set(spec.get("extra_materials", ()))
    return Instance(id=instance_id, category=category, kind=kind, shape=shape,
                    colours=tuple(c for c in COLOURS if c in labelled),
                    materials=tuple(m for m in MATERIALS if m in used), weight_kg=float(weight),
                    parts=tuple(parts), seed=seed, fill=fill)


def _capacity(parts: list[Part]) -> float:
    """A container's capacity (m³): its body's hull, the walls' thickness neglected."""
    return sum(_volume(p) for p in parts if p.name == "body")


Colour = tuple[str, tuple[float, float, float]]


def _shade(name: str, rng: np.random.Generator) -> tuple[float, float, float]:
    """A shade of colour ``name``: its base sRGB scaled by 0.85–1.1, each channel nudged by up to 0.03."""
    base = np.asarray(categories()["colours"][name], dtype=np.float64)
    rgb = base * rng.uniform(0.85, 1.1) + rng.uniform(-0.03, 0.03, 3)
    return tuple(float(v) for v in np.clip(rgb, 0.0, 1.0))


def _darker(rgb: tuple[float, float, float], factor: float) -> tuple[float, float, float]:
    return tuple(float(v * factor) for v in rgb)


def _ring(radius: float | tuple[float, float], z: float, sections: int = 32, centre: tuple[float, float] = (0, 0),
          ) -> np.ndarray:
    rx, ry = (radius, radius) if isinstance(radius, float | int) else radius
    angles = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    return np.stack([centre[0] + rx * np.cos(angles), centre[1] + ry * np.sin(angles), np.full(sections, z)], axis=1)


def _cylinder(radius: float, z0: float, z1: float, sections: int = 32) -> np.ndarray:
    return np.concatenate([_ring(radius, z0, sections), _ring(radius, z1, sections)])


def _box(size: tuple[float, float, float], centre: tuple[float, float, float]) -> np.ndarray:
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    return corners * np.asarray(size) + np.asarray(centre)


def _rounded_box(size: tuple[float, float, float], radius: float, centre: tuple[float, float, float]) -> np.ndarray:
    """Points of a box with edges rounded by ``radius`` (the hull of eight corner spheres)."""
    sphere = trimesh.creation.icosphere(subdivisions=1, radius=radius).vertices
    inner = np.maximum(np.asarray(size) - 2 * radius, 1e-4)
    return np.concatenate([sphere + corner for corner in _box(tuple(inner), centre)])


def _ball(spec: dict[str, Any], rng: np.random.Generator, materials_: dict[str, str],
          colours: list[Colour]) -> tuple[list[Part], float | None]:
    radius = float(rng.uniform(*spec["diameter"])) / 2
    points = trimesh.creation.icosphere(subdivisions=3, radius=radius).vertices + np.array([0.0, 0.0, radius])
    (name, rgb), *rest = colours
    secondary = (rest[0][0], rest[0][1], spec.get("pattern", "patches")) if rest else None
    return [Part("shell", points, materials_["shell"], name, rgb, sphere=radius, secondary=secondary)], None


def _book(spec: dict[str, Any], rng: np.random.Generator, materials_: dict[str, str],
          colours: list[Colour]) -> tuple[list[Part], float | None]:
    length, width, thickness = (float(rng.uniform(*spec[key])) for key in ("length", "width", "thickness"))
    board = float(spec["board"])
    name, rgb = colours[0]
    cover = Part("cover", _box((width, length, thickness), (0.0, 0.0, thickness / 2)), materials_["cover"],
                 name, rgb, smooth=False)
    # The page block shows on the three edges away from the spine (at -x), between the covers.
    pages = Part("pages", _box((width - 0.004 + 0.001, length - 0.002 + 0.001, thickness - 2 * board),
                               (0.0025, 0.0, thickness / 2)),
                 materials_["pages"], "white", _shade("white", rng), smooth=False, collide=False, trim=True)
    weight = float(rng.uniform(*spec["density"])) * length * width * thickness
    return [cover, pages], weight


def _box_geometry(spec: dict[str, Any], rng: np.random.Generator, materials_: dict[str, str],
                  colours: list[Colour]) -> tuple[list[Part], float | None]:
    edges = np.sort(rng.uniform(*spec["edges"], 3))[::-1]
    height = float(edges[2] if rng.random() < 0.5 else edges[1])
    footprint = [float(e) for e in edges if e != height][:2]
    (name, rgb), *rest = colours
    secondary = (rest[0][0], rest[0][1], spec.get("pattern", "band")) if rest else None
    walls = Part("walls", _box((footprint[0], footprint[1], height), (0.0, 0.0, height / 2)), materials_["walls"],
                 name, rgb, smooth=False, secondary=secondary)
    return [walls], None


def _handle(radius: float, centre_x: float, z_low: float, z_high: float, thickness: float, material: str,
            colour: Colour) -> list[Part]:
    """A C-shaped handle on the +x side from ``z_low`` to ``z_high``, five convex segments."""
    middle, half = (z_low + z_high) / 2, (z_high - z_low) / 2
    angles = np.linspace(-np.pi / 2, np.pi / 2, 6)
    arc = np.stack([centre_x + radius * np.cos(angles), np.zeros(6), middle + half * np.sin(angles)], axis=1)
    blob = trimesh.creation.icosphere(subdivisions=1, radius=thickness / 2).vertices
    return [Part(f"handle_{i}", np.concatenate([blob + arc[i], blob + arc[i + 1]]), material, colour[0], colour[1])
            for i in range(5)]


def _mug(spec: dict[str, Any], rng: np.random.Generator, materials_: dict[str, str],
         colours: list[Colour]) -> tuple[list[Part], float | None]:
    radius = float(rng.uniform(*spec["diameter"])) / 2
    height = float(rng.uniform(*spec["height"]))
    name, rgb = colours[0]
    body = Part("body", _cylinder(radius, 0.0, height), materials_["body"], name, rgb)
    # The opening, seen from above: the shadowed inside of the wall.
    inside = Part("inside", _cylinder(radius - 0.005, height, height + 0.0003), materials_["body"], name,
                  _darker(rgb, 0.35), collide=False, trim=True)
    handle = _handle(0.3 * height, radius - 0.004, 0.2 * height, 0.85 * height, 0.011, materials_["handle"],
                     colours[0])
    return [body, inside, *handle], None


def _bottle(spec: dict[str, Any], rng: np.random.Generator, materials_: dict[str, str],
            colours: list[Colour]) -> tuple[list[Part], float | None]:
    radius = float(rng.uniform(*spec["diameter"])) / 2
    height = float(rng.uniform(*spec["height"]))
    neck = min(0.015, 0.4 * radius)
    (name, rgb), *rest = colours
    body = Part("body", np.concatenate([_cylinder(radius, 0.0, 0.68 * height), _ring(neck, 0.86 * height)]),
                materials_["body"], name, rgb)
    neck_part = Part("neck", _cylinder(neck, 0.85 * height, 0.95 * height, 20), materials_["body"], name, rgb)
    cap = Part("cap", _cylinder(neck + 0.0015, 0.94 * height, height, 20), materials_["cap"], name,
               _darker(rgb, 0.6), trim=True)
    parts = [body, neck_part, cap]
    if rest:
        label = _cylinder(radius + 0.0005, 0.25 * height, 0.55 * height)
        parts.append(Part("label", label, materials_["body"], rest[0][0], rest[0][1], collide=False))
    return parts, None


def _pitcher(spec: dict[str, Any], rng: np.random.Generator, materials_: dict[str, str],
             colours: list[Colour]) -> tuple[list[Part], float | None]:
    radius = float(rng.uniform(*spec["diameter"])) / 2
    height = float(rng.uniform(*spec["height"]))
    name, rgb = colours[0]
    body = Part("body", np.concatenate([_ring(radius, 0.0), _ring(1.05 * radius, 0.6 * height),
                                        _ring(0.92 * radius, height)]), materials_["body"], name, rgb)
    spout = Part("spout", np.array([[-0.85 * radius, -0.25 * radius, 0.8 * height],
                                    [-0.85 * radius, 0.25 * radius, 0.8 * height],
                                    [-1.2 * radius, 0.0, height + 0.004],
                                    [-0.85 * radius, -0.3 * radius, height], [-0.85 * radius, 0.3 * radius, height]]),
                 materials_["body"], name, rgb, smooth=False)
    inside = Part("inside", _cylinder(0.92 * radius - 0.005, height, height + 0.0003), materials_["body"], name,
                  _darker(rgb, 0.35), collide=False, trim=True)
    handle = _handle(0.3 * height, 0.95 * radius, 0.3 * height, 0.9 * height, 0.018, materials_["handle"],
                     colours[0])
    return [body, spout, inside, *handle], None


def _shoe(spec: dict[str, Any], rng: np.random.Generator, materials_: dict[str, str],
          colours: list[Colour]) -> tuple[list[Part], float | None]:
    length, width = float(rng.uniform(*spec["length"])), float(rng.uniform(*spec["width"]))
    upper_height, heel = float(rng.uniform(*spec["upper_height"])), float(rng.uniform(*spec["heel"]))
    sole_t = 0.010
    upper_colour = colours[0]
    sole_colour = colours[1] if len(colours) > 1 else colours[0]
    # Toe along +x: a half ellipse in front of the ball of the foot, a straight taper to a round heel.
    ball_x, heel_r = 0.18 * length, 0.36 * width
    heel_x = -length / 2 + heel_r
    angles = np.linspace(-np.pi / 2, np.pi / 2, 17)
    toe = np.stack([ball_x + (length / 2 - ball_x) * np.cos(angles), width / 2 * np.sin(angles)], axis=1)
    back = np.linspace(np.pi / 2, 3 * np.pi / 2, 13)
    heel_arc = np.stack([heel_x + heel_r * np.cos(back), heel_r * np.sin(back)], axis=1)
    waist = np.array([[-0.12 * length, 0.40 * width], [-0.12 * length, -0.40 * width]])

    def level(outline: np.ndarray, z: float, inset: float = 0.0) -> np.ndarray:
        centre = outline.mean(axis=0)
        shrunk = centre + (outline - centre) * (1 - inset)
        return np.c_[shrunk, np.full(len(shrunk), z)]

    def slab(outline: np.ndarray, z0: float, z1: float, inset: float = 0.0) -> np.ndarray:
        return np.concatenate([level(outline, z0, inset), level(outline, z1, inset)])

    front_outline = np.concatenate([toe, waist])
    rear_outline = np.concatenate([heel_arc, waist[::-1]])
    sole = Part("sole", slab(front_outline, 0.0, sole_t), materials_["sole"], *sole_colour, smooth=False)
    heel_part = Part("heel", slab(rear_outline, 0.0, sole_t + heel), materials_["heel"], *sole_colour, smooth=False)
    # The vamp: a dome over the forefoot rising towards the ankle; the quarter: the collar around the heel.
    dome = trimesh.creation.icosphere(subdivisions=2).vertices
    dome = dome[dome[:, 2] >= 0.0] * [0.46 * length, 0.47 * width, 0.9 * upper_height] + [0.0, 0, sole_t]
    vamp = Part("vamp", np.concatenate([dome, level(front_outline, sole_t, inset=0.04)]), materials_["upper"],
                *upper_colour)
    collar_top = sole_t + heel + upper_height
    quarter = Part("quarter", np.concatenate([level(rear_outline, sole_t + heel, inset=0.03),
                                              level(rear_outline, collar_top, inset=0.12)]),
                   materials_["upper"], *upper_colour)
    opening = Part("opening", slab(rear_outline, collar_top, collar_top + 0.0003, inset=0.3), materials_["upper"],
                   upper_colour[0], _darker(upper_colour[1], 0.25), collide=False, trim=True)
    return [sole, heel_part, vamp, quarter, opening], None


def _towel(spec: dict[str, Any], rng: np.random.Generator, materials_: dict[str, str],
           colours: list[Colour]) -> tuple[list[Part], float | None]:
    width, length = (float(rng.uniform(*bounds)) for bounds in spec["unfolded"])
    folds = int(rng.integers(spec["folds"][0], spec["folds"][1] + 1))
    weight = float(rng.uniform(*spec["gsm"])) / 1000.0 * width * length
    layer = float(rng.uniform(*spec["layer_thickness"]))
    sides = [width, length]
    for _ in range(folds):
        sides[int(np.argmax(sides))] /= 2
    thickness = layer * 2**folds
    slabs = min(2**folds, 4)  # the folded halves that show at its edges
    name, rgb = colours[0]
    parts, z = [], 0.0
    each = thickness / slabs
    for i in range(slabs):
        shrink = rng.uniform(0.0, 0.012, 2) if i else np.zeros(2)
        size = (sides[1] - shrink[0], sides[0] - shrink[1], each)
        shift = rng.uniform(-0.5, 0.5, 2) * shrink
        parts.append(Part(f"fold_{i}", _rounded_box(size, each / 2 * 0.95, (shift[0], shift[1], z + each / 2)),
                          materials_["cloth"], name, _darker(rgb, 1.0 - 0.04 * i)))
        z += each
    return parts, weight


GEOMETRIES = {"ball": _ball, "book": _book, "box": _box_geometry, "mug": _mug, "bottle": _bottle,
              "pitcher": _pitcher, "shoe": _shoe, "towel": _towel}


# --- looks ------------------------------------------------------------------------------------------------


def texture(material: str, rgb: tuple[float, float, float], seed: int,
            secondary: tuple[str, tuple[float, float, float], str] | None = None) -> np.ndarray:
    """The material's seeded pattern baked with colour ``rgb`` (sRGB), (128, 128, 4) uint8, tileable."""
    rng = np.random.default_rng(seed)
    n = TEXTURE_SIZE
    v, u = np.mgrid[0:n, 0:n] * (2 * np.pi / n)
    pattern = materials()[material]["texture"]
    noise = _tileable_noise(rng, n)
    if pattern == "grain":
        wave = 0.6 * np.sin(u + rng.uniform(0, 2 * np.pi)) + 0.3 * np.sin(2 * u + 1.0)
        shade = 1.0 + 0.16 * np.sin(7 * v + 3 * wave) + 0.06 * np.sin(23 * v + wave) + 0.05 * noise
    elif pattern == "weave":
        threads = 24
        warp, weft = np.sin(threads * u), np.sin(threads * v)
        over = (np.floor(threads * u / np.pi) + np.floor(threads * v / np.pi)) % 2
        shade = 0.92 + 0.08 * np.where(over > 0, np.abs(warp), np.abs(weft)) + 0.07 * noise
    elif pattern == "paper":
        shade = 1.0 + 0.03 * noise + 0.02 * np.sin(40 * v + 5 * noise)
    elif pattern == "gloss":
        shade = 1.0 + 0.015 * noise
    elif pattern == "speckle":
        shade = 0.95 + 0.05 * noise + 0.08 * (rng.random((n, n)) - 0.5)
    elif pattern == "brushed":
        shade = 1.0 + 0.06 * np.repeat(rng.normal(0, 1, (n, 1)), n, axis=1) * 0.5 + 0.02 * noise
    else:  # glaze
        shade = 1.0 + 0.02 * noise + 0.04 * (rng.random((n, n)) < 0.004)
    colour = np.broadcast_to(np.asarray(rgb, dtype=np.float64), (n, n, 3)).copy()
    if secondary is not None:
        mask = _pattern_mask(secondary[2], u, v, rng)[..., None]
        colour = colour * (1 - mask) + np.asarray(secondary[1]) * mask
    rgba = np.concatenate([np.clip(colour * shade[..., None], 0, 1), np.ones((n, n, 1))], axis=-1)
    return (rgba * 255).round().astype(np.uint8)


def _tileable_noise(rng: np.random.Generator, n: int) -> np.ndarray:
    """Smooth noise in about [-1, 1] that tiles: random low-frequency Fourier terms."""
    v, u = np.mgrid[0:n, 0:n] * (2 * np.pi / n)
    noise = np.zeros((n, n))
    for _ in range(12):
        fu, fv = rng.integers(1, 9, 2)
        noise += np.sin(fu * u + fv * v + rng.uniform(0, 2 * np.pi)) / np.hypot(fu, fv)
    return noise / np.abs(noise).max()


def _pattern_mask(pattern: str, u: np.ndarray, v: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Where the second colour shows: round patches, thin seams, or a broad band."""
    if pattern == "patches":
        return (np.cos(u) * np.cos(v) > 0.6).astype(np.float64)
    if pattern == "seams":
        return (np.abs(np.sin(u + 0.3 * np.sin(2 * v))) < 0.08).astype(np.float64)
    return (np.abs(np.sin(v / 2)) > 0.8).astype(np.float64)


def _uv(vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Texture coordinates by projecting along each vertex normal's dominant axis (a box mapping)."""
    axis = np.argmax(np.abs(normals), axis=1)
    others = np.array([[1, 2], [0, 2], [0, 1]])[axis]
    rows = np.arange(len(vertices))
    return np.stack([vertices[rows, others[:, 0]], vertices[rows, others[:, 1]]], axis=1) / TEXTURE_TILE_M


def _flat(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    flat = mesh.copy()
    flat.unmerge_vertices()
    return flat


def _render_shape(part: Part, seed: int) -> sapien.render.RenderShapeTriangleMesh:
    mesh = trimesh.graph.smooth_shade(part.hull, angle=np.deg2rad(40.0)) if part.smooth else _flat(part.hull)
    vertices = np.asarray(mesh.vertices, dtype=np.float32)
    normals = np.asarray(mesh.vertex_normals, dtype=np.float32)
    look = materials()[part.material]
    material = sapien.render.RenderMaterial(base_color=[1.0, 1.0, 1.0, 1.0], roughness=float(look["roughness"]),
                                            metallic=float(look["metallic"]), specular=float(look["specular"]))
    material.base_color_texture = sapien.render.RenderTexture2D(
        texture(part.material, part.rgb, seed, part.secondary), "R8G8B8A8Unorm", mipmap_levels=4, srgb=True)
    return sapien.render.RenderShapeTriangleMesh(vertices, np.asarray(mesh.faces, dtype=np.uint32), normals,
                                                 _uv(vertices, normals).astype(np.float32), material)


def build(scene: sapien.Scene, instance: Instance, pose: sapien.Pose, *, render: bool = True) -> sapien.Entity:
    """Add ``instance`` to ``scene`` at ``pose`` (world) as a dynamic body of convex parts (exact spheres for
    balls) with its mass and inertia; textured visuals only when ``render``."""
    entity = sapien.Entity()
    entity.name = instance.id
    body = sapien.physx.PhysxRigidDynamicComponent()
    for part in instance.colliding:
        friction = materials()[part.material]["friction"]
        physical = sapien.physx.PhysxMaterial(float(friction["static"]), float(friction["dynamic"]), RESTITUTION)
        if part.sphere:
            shape: Any = sapien.physx.PhysxCollisionShapeSphere(radius=part.sphere, material=physical)
            shape.local_pose = sapien.Pose(part.points.mean(axis=0))
        else:
            shape = sapien.physx.PhysxCollisionShapeConvexMesh(np.asarray(part.hull.vertices, dtype=np.float32),
                                                               np.ones(3, dtype=np.float32), physical)
        body.attach(shape)
    com, inertia = instance.mass_properties()
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    frame = np.eye(4)
    frame[:3, :3], frame[:3, 3] = axes, com
    body.mass = instance.weight_kg
    body.cmass_local_pose = sapien.Pose(frame)
    body.inertia = np.maximum(moments, 1e-9)
    if render:
        visual = sapien.render.RenderBodyComponent()
        for index, part in enumerate(instance.parts):
            visual.attach(_render_shape(part, instance.seed + index))
        entity.add_component(visual)
    entity.add_component(body)
    entity.set_pose(pose)
    scene.add_entity(entity)
    return entity


def by_category() -> dict[str, tuple[Instance, ...]]:
    """The library grouped by category, in the YAML's order."""
    groups: dict[str, list[Instance]] = {}
    for instance in library():
        groups.setdefault(instance.category, []).append(instance)
    return {category: tuple(group) for category, group in groups.items()}


def interleaved() -> Iterator[Instance]:
    """Every instance once, taking the categories in turn (so any prefix spans the categories)."""
    groups = list(by_category().values())
    for k in range(max(len(g) for g in groups)):
        for group in groups:
            if k < len(group):
                yield group[k]

