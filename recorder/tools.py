"""The tools of the mar2015 protocol, the three grasps (tool-poses) the hand holds them in, and the two tool
sets (:data:`TOOL_SETS`): ``ours`` (below; the tools datasets v1 were recorded with) and ``paper``, the
authors' seven simulated tools rebuilt from the numbers of ``shared/specs/mar2015-tools.md`` (§§2, 4-6).

**ours.** Every tool is a compound of boxes in its own frame: the origin is the **tooltip**, the lower end of the
handle's axis at mid-height of the end-effector; z runs up the handle towards the hand; x is the direction
the end-effector points (``e``), y = z × x (``s``). The handle is a 1.2 cm square bar rising 25 cm from the
tooltip; the end-effector's bars (1.2 cm wide, 1.5 cm high) lie in the plane z = 0, so during a pull they
slide along the table just above it while the handle stands upright.

A **pose** is a turn of the tool about its handle axis inside the hand: ``front`` 0°, ``left`` +90°,
``right`` −90°. During a pull the hand is aligned with the table frame (x away from the robot, y to its
left), so the end-effector points away from the robot, to its left or to its right. The tooltip sits on
the handle's axis, so its position relative to the hand (:data:`TOOLTIP_IN_HAND`) is the same in every
pose.

What each tool does to a cube that the tooltip is placed 3 cm behind and then dragged towards the robot:
what reaches it is the tool's lateral extent at the tooltip (parts pointing away from the robot trail
behind the cube and never touch it); a part that comes down on the cube presses on it through the hand's
compliant drive (:mod:`recorder.hand`) and pushes, tilts or drags it as the contact forces say.

**paper.** Each tool is its box parts in the model frame of the authors' meshes (z the handle axis, the butt
at negative z, the head at +z; one-sided effectors toward +x; y the head's width), every number multiplied
by the simulator's load scale 1.01. The model origin is fixed at hand-frame point (0, 0, 0.03) of the iCub's
hand frame, the handle along (1, -1, 0)/sqrt2 and pose 0's effector along (1, 1, 0)/sqrt2; a pose turns the
tool by its angle about the handle. The tooltip is model point (0, 0, 0.2240) (hand point (0.16, -0.16,
0.03)). During a pull the handle is horizontal, head away from the robot and turned towards the line from the
robot's waist to the target; pose 0's effector points down (front), +90 to the robot's left, -90 to its right.
Stick and Lstick use the spec's box fallback (square grip and shafts), hoe2's fillets three stepped boxes
a side. The cube is the spec's 5 cm, 1 kg green box.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from afford_data.errors import InputError

BAR = 0.012
"""In-plane width of every bar (m)."""
HEIGHT = 0.015
"""Height of the end-effector's bars (m)."""
HANDLE = 0.25
"""Handle length from the tooltip (m)."""
GRIP = 0.24
"""Distance from the tooltip up the handle to the hand centre (m)."""
TOOLTIP_IN_HAND = (0.0, 0.0, -GRIP)
"""The tooltip's position in the hand frame (m), in every pose."""
POSES: MappingProxyType[str, float] = MappingProxyType({"left": 90.0, "front": 0.0, "right": -90.0})
"""Grasp orientation → turn of the tool about its handle axis in the hand (degrees)."""


class UnknownToolPose(InputError):
    """A tool name or pose that the protocol does not know."""


@dataclass(frozen=True)
class Box:
    """A box of the tool: centre and full size (m) in the tool frame."""

    centre: tuple[float, float, float]
    size: tuple[float, float, float]


@dataclass(frozen=True)
class ToolSpec:
    """A tool: its name, what it looks like, and its boxes (the handle included)."""

    name: str
    description: str
    boxes: tuple[Box, ...]


def _handle() -> Box:
    bottom = -HEIGHT / 2
    return Box((0.0, 0.0, (bottom + HANDLE) / 2), (BAR, BAR, HANDLE - bottom))


def _along_e(start: float, end: float, s: float = 0.0) -> Box:
    """A bar along the pointing direction from ``start`` to ``end`` (m) at side offset ``s``."""
    return Box(((start + end) / 2, s, 0.0), (abs(end - start) + BAR, BAR, HEIGHT))


def _along_s(start: float, end: float, e: float = 0.0) -> Box:
    """A bar across the pointing direction from ``start`` to ``end`` (m) at ``e``."""
    return Box((e, (start + end) / 2, 0.0), (BAR, abs(end - start) + BAR, HEIGHT))


def _plate(e: tuple[float, float], s: tuple[float, float]) -> Box:
    """A flat rectangle spanning ``e`` × ``s`` (m)."""
    return Box(((e[0] + e[1]) / 2, (s[0] + s[1]) / 2, 0.0), (e[1] - e[0], s[1] - s[0], HEIGHT))


TOOLS: MappingProxyType[str, ToolSpec] = MappingProxyType({t.name: t for t in (
    ToolSpec("stick", "a straight stick: the handle alone, its end is the tooltip", (_handle(),)),
    ToolSpec("hook", "an L-hook: one 8 cm prong at right angles to the handle",
             (_handle(), _along_e(0.0, 0.08))),
    ToolSpec("crook", "a J-hook: a 7 cm prong with a 3 cm finger bent back across its end",
             (_handle(), _along_e(0.0, 0.07), _along_s(0.0, 0.03, e=0.07))),
    ToolSpec("double_hook", "a T-bar: two 6 cm prongs pointing opposite ways from the handle",
             (_handle(), _along_e(-0.06, 0.06))),
    ToolSpec("rake", "a rake: a 14 cm crossbar centred on the handle with three 3 cm teeth",
             (_handle(), _along_s(-0.07, 0.07), *(_along_e(0.0, 0.03, s) for s in (-0.06, 0.0, 0.06)))),
    ToolSpec("fork", "a fork: a 3 cm neck, a 5 cm crossbar and two 6 cm tines",
             (_handle(), _along_e(0.0, 0.03), _along_s(-0.025, 0.025, e=0.03),
              *(_along_e(0.03, 0.09, s) for s in (-0.025, 0.025)))),
    ToolSpec("blade", "a flat blade: a 10 × 4 cm plate to one side of the handle, like a spatula",
             (_handle(), _plate((0.0, 0.10), (-0.04, 0.0)))),
)})
"""The seven tools, in the order sessions interleave them."""


def grasp_yaw(pose: str) -> float:
    """The turn of the tool about its handle axis (radians) for grasp ``pose``; UnknownToolPose if unknown."""
    try:
        return float(np.deg2rad(POSES[pose]))
    except KeyError:
        raise UnknownToolPose(f"unknown pose {pose!r}; known poses: {', '.join(POSES)}") from None


# --- the paper's tools (shared/specs/mar2015-tools.md) ------------------------------------------------

SIM_SCALE = 1.01
"""iCub_SIM multiplies every mesh vertex by 1.01 on load (spec 'Frames'): every part below is 1 % larger."""
PAPER_TOOLTIP = (0.0, 0.0, 0.2240 * SIM_SCALE)
"""The controller's tool tip, in the model frame (spec §4): on the handle axis, inside the shaft."""
PAPER_ORIGIN_IN_HAND = (0.0, 0.0, 0.03)
"""Where the model origin is fixed in the iCub's hand frame (spec §4; already in simulator units)."""
PAPER_GRASP = np.column_stack([np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0), [0.0, 0.0, 1.0],
                               np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)])
"""The model axes in the hand frame at pose 0 (spec §4, as realised): effector (+x) along (1, 1, 0)/sqrt2, +y
along hand +z, the handle (+z) along (1, -1, 0)/sqrt2."""
PAPER_PULL = np.column_stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
"""The model axes in the table frame during a pull at pose 0, before the turn towards the target (spec §4's
table in our frame, x away from the robot, y to its left): effector down, +y to the left, the handle pointing
away from the robot."""
PAPER_WAIST = (-0.526, 0.100)
"""The robot's waist in the table frame, the cube home at its origin (spec §5: the cube rests at root
(-0.526, +0.100), 10 cm to the robot's right): during a pull the handle points along the line from it to the
target (KARMA's tool frame, spec §4)."""


def _paper_box(centre: tuple[float, float, float], size: tuple[float, float, float]) -> Box:
    """A box part of the spec's table (model frame, m) at the simulator's scale."""
    return Box(tuple(SIM_SCALE * c for c in centre), tuple(SIM_SCALE * s for s in size))  # type: ignore[arg-type]


def _hoe2_fillets(slabs: int = 3) -> tuple[Box, ...]:
    """hoe2's two fillets as ``slabs`` stepped boxes a side (spec §2): over x from -0.0074 to 0.0098 the plate
    widens from the neck's edge to the blade's along quarter circles of radius 0.0172 centred at (-0.0074,
    0.0239) and (-0.0074, -0.0281); each step's width is the circle's mean over its slab (area kept)."""
    x0, x1, radius, z, thickness = -0.0074, 0.0098, 0.0172, 0.24840, 0.0058
    edges = np.linspace(x0, x1, slabs + 1)
    boxes = []
    for start, end in itertools.pairwise(edges):
        x = np.linspace(start, end, 1001)
        depth = float(np.mean(radius - np.sqrt(np.maximum(radius**2 - (x - x0) ** 2, 0.0))))
        centre_x, width = (start + end) / 2, end - start
        boxes.append(_paper_box((centre_x, 0.0067 + depth / 2, z), (width, depth, thickness)))
        boxes.append(_paper_box((centre_x, -0.0109 - depth / 2, z), (width, depth, thickness)))
    return tuple(boxes)


_ICRA_GRIP = ((0.00245, 0.00330, -0.00595), (0.0249, 0.0264, 0.0945))
_ICRA_SHAFT = ((0.00245, 0.00330, 0.15010), (0.0181, 0.0192, 0.2176))
_PLATE_GRIP = ((0.00035, -0.00210, -0.00485), (0.0211, 0.0240, 0.0893))
_PLATE_SHAFT = ((0.00035, -0.00210, 0.14265), (0.0155, 0.0176, 0.2057))
_STICK = ((0.0, 0.0, 0.0), (0.040, 0.040, 0.080)), ((0.0, 0.0, 0.14), (0.020, 0.020, 0.200))
"""Stick and Lstick: the spec's box fallback (a 4 cm square grip for the 2 cm cylinder, a 2 cm square shaft
for the octagonal prism)."""

PAPER_TOOLS: MappingProxyType[str, ToolSpec] = MappingProxyType({t.name: t for t in (
    ToolSpec("flatTop", "a flat 8 x 9.2 cm plate centred across the shaft end (a T in both views)",
             tuple(_paper_box(*part) for part in (_PLATE_GRIP, _PLATE_SHAFT,
                                                  ((0.00250, -0.00210, 0.24840), (0.0798, 0.0920, 0.0058))))),
    ToolSpec("Stick", "a straight stick: grip and shaft, no effector", tuple(_paper_box(*part) for part in _STICK)),
    ToolSpec("Lstick", "an L-stick: a 10 cm arm at right angles, flush with the shaft end",
             tuple(_paper_box(*part) for part in (*_STICK, ((0.05505, 0.0, 0.2292), (0.0901, 0.020, 0.020))))),
    ToolSpec("hoe", "a hoe: a short, shaft-wide top bar reaching 5.2 cm to one side",
             tuple(_paper_box(*part) for part in (_ICRA_GRIP, _ICRA_SHAFT,
                                                  ((0.02375, 0.00330, 0.26195), (0.0607, 0.0192, 0.0061))))),
    ToolSpec("rake", "a rake: a thin plate 9.2 cm wide on the shaft end, to one side only",
             tuple(_paper_box(*part) for part in (_PLATE_GRIP, _PLATE_SHAFT,
                                                  ((0.01750, -0.00210, 0.24840), (0.0498, 0.0920, 0.0058))))),
    ToolSpec("hook", "a hook: a 9 cm top bar ending in a 5 cm finger pointing back toward the grip",
             tuple(_paper_box(*part) for part in (_ICRA_GRIP, _ICRA_SHAFT,
                                                  ((0.04245, 0.00330, 0.26195), (0.0981, 0.0192, 0.0061)),
                                                  ((0.08845, 0.00330, 0.23390), (0.0061, 0.0192, 0.0500))))),
    ToolSpec("hoe2", "a one-sided blade 5.2 cm wide on a filleted neck",
             (*(_paper_box(*part) for part in (_PLATE_GRIP, _PLATE_SHAFT,
                                               ((0.00120, -0.00210, 0.24840), (0.0172, 0.0176, 0.0058)),
                                               ((0.03110, -0.00210, 0.24840), (0.0426, 0.0520, 0.0058)))),
              *_hoe2_fillets())),
)})
"""The paper's seven simulated tools (spec §1: the ICRA2015 slots 3-9, not the fork), in the slots' order."""


# --- tool sets ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CubeSpec:
    """The cube a tool set pulls: edge (m), mass (kg), friction, restitution, colour (linear RGB)."""

    size: float
    mass: float
    static_friction: float
    dynamic_friction: float
    restitution: float
    colour: tuple[float, float, float]


@dataclass(frozen=True)
class ToolSet:
    """A set of tools with how the hand holds them, how a pull places them, and the cube they pull.

    The grasp of pose θ puts the tool frame at ``origin_in_hand`` with the rotation ``grasp`` (its axes in
    the hand frame at pose 0) turned by θ about the tool's z (the handle). ``handle_to_hand`` is the sign
    of the tool's z along the handle from the tooltip towards the hand. During a pull the hand turns the
    tool frame of pose 0 to ``pull`` (table frame), then about the vertical so the handle points along the
    line from ``waist`` (table frame; None: no turn) to the target; the tooltip starts ``tip_height_m`` above
    the table, lower by ``tip_drop`` times the offset's size, after an approach ``approach_height_m`` above.
    ``tool_friction`` is the tools' (static, dynamic) friction.
    """

    name: str
    description: str
    tools: Mapping[str, ToolSpec]
    quick: tuple[str, ...]
    tooltip: tuple[float, float, float]
    origin_in_hand: tuple[float, float, float]
    grasp: np.ndarray
    handle_to_hand: float
    pull: np.ndarray
    waist: tuple[float, float] | None
    tip_height_m: float
    tip_drop: float
    approach_height_m: float
    tool_friction: tuple[float, float]
    cube: CubeSpec

    def get(self, name: str) -> ToolSpec:
        """The tool ``name`` of this set, or UnknownToolPose naming the known ones."""
        try:
            return self.tools[name]
        except KeyError:
            raise UnknownToolPose(f"unknown tool {name!r}; known tools: {', '.join(self.tools)} "
                                  f"(tool set {self.name})") from None

    def grasp_rotation(self, pose: str, turn_deg: float = 0.0) -> np.ndarray:
        """The tool's axes in the hand frame for grasp ``pose`` turned a further ``turn_deg`` about the handle."""
        return self.grasp @ _about_z(grasp_yaw(pose) + float(np.deg2rad(turn_deg)))

    def view_frame(self) -> np.ndarray:
        """The view frame's axes in the hand frame: x the front grasp's effector, z along the handle from the
        tooltip towards the hand (what the tool view aims)."""
        return self.grasp @ np.diag([1.0, self.handle_to_hand, self.handle_to_hand])

    def pull_rotation(self, target_xy: tuple[float, float] | np.ndarray) -> np.ndarray:
        """The hand's axes in the table frame during a pull whose tooltip aims at ``target_xy`` (table)."""
        turn = np.eye(3)
        if self.waist is not None:
            turn = _about_z(float(np.arctan2(target_xy[1] - self.waist[1], target_xy[0] - self.waist[0])))
        return turn @ self.pull @ self.grasp.T

    def tip_height(self, offset_m: float) -> float:
        """The tooltip's height above the table at the start of the drag for approach offset ``offset_m``."""
        return self.tip_height_m - self.tip_drop * abs(offset_m)


def _about_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


TOOL_SETS: MappingProxyType[str, ToolSet] = MappingProxyType({s.name: s for s in (
    ToolSet("ours", "seven tools of our own design (datasets v1)", TOOLS, ("stick", "hook", "rake"),
            tooltip=(0.0, 0.0, 0.0), origin_in_hand=TOOLTIP_IN_HAND, grasp=np.eye(3), handle_to_hand=1.0,
            pull=np.eye(3), waist=None, tip_height_m=0.003 + HEIGHT / 2, tip_drop=0.0, approach_height_m=0.10,
            tool_friction=(0.40, 0.35), cube=CubeSpec(0.035, 0.04, 0.50, 0.40, 0.1, (0.12, 0.62, 0.18))),
    ToolSet("paper", "the authors' seven simulated tools (shared/specs/mar2015-tools.md)", PAPER_TOOLS,
            ("Stick", "hook", "rake"), tooltip=PAPER_TOOLTIP, origin_in_hand=PAPER_ORIGIN_IN_HAND,
            grasp=PAPER_GRASP, handle_to_hand=-1.0, pull=PAPER_PULL, waist=PAPER_WAIST,
            # Spec §6: the tip starts 5 cm above the table at a = 0 and |a|/2 lower; the approach 5 cm above.
            # Spec §5: iCub_SIM gives every dynamic box 1.0 kg; contacts with mu = infinity and bounce 0.01
            # ([assume] in SAPIEN: friction 1.0, restitution 0); colour RGB (0, 1, 0).
            tip_height_m=0.05, tip_drop=0.5, approach_height_m=0.05, tool_friction=(1.0, 1.0),
            cube=CubeSpec(0.05, 1.0, 1.0, 1.0, 0.0, (0.0, 1.0, 0.0))),
)})
"""The tool sets of ``--tool-set``; ``paper`` is the default since datasets v2 (v1 was recorded with ``ours``)."""
DEFAULT_TOOL_SET = "paper"


def tool_set(name: str) -> ToolSet:
    """The tool set ``name``, or UnknownToolPose naming the known ones."""
    try:
        return TOOL_SETS[name]
    except KeyError:
        raise UnknownToolPose(f"unknown tool set {name!r}; known tool sets: {', '.join(TOOL_SETS)}") from None
