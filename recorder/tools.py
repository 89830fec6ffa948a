"""The tools of the mar2015 protocol and the three grasps (tool-poses) the hand holds them in.

Every tool is a compound of boxes in its own frame: the origin is the **tooltip**, the lower end of the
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
behind the cube and never touch it), and a part that would come down on the cube stops the tool on top of
it, so the tool passes over the cube.
"""

from __future__ import annotations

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


def get(name: str) -> ToolSpec:
    """The tool ``name``, or UnknownToolPose naming the known ones."""
    try:
        return TOOLS[name]
    except KeyError:
        raise UnknownToolPose(f"unknown tool {name!r}; known tools: {', '.join(TOOLS)}") from None


def grasp_yaw(pose: str) -> float:
    """The turn of the tool about its handle axis (radians) for grasp ``pose``; UnknownToolPose if unknown."""
    try:
        return float(np.deg2rad(POSES[pose]))
    except KeyError:
        raise UnknownToolPose(f"unknown pose {pose!r}; known poses: {', '.join(POSES)}") from None
