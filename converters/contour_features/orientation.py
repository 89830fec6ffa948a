"""Orientation normalisation of a tool blob by the hand-to-tooltip direction, and the crop that keeps the
tool's end (from the tooltip to about 3/4 of the way to the hand)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class ToolView:
    """A tool mask with the tooltip and hand-centre pixels ``(x, y)`` in its own coordinates."""

    mask: np.ndarray
    tooltip: tuple[float, float]
    hand: tuple[float, float]


def normalise_orientation(mask: np.ndarray, tooltip_px: Sequence[float], hand_px: Sequence[float], *,
                          pad: int = 2) -> ToolView:
    """Rotate ``mask`` (bilinear, thresholded at 1/2) so that the hand-to-tooltip direction points up (−y).

    The output canvas is the rotated foreground pixel centres' bounding box plus ``pad`` pixels each side.
    """
    image, tip, hand = _inputs(mask, tooltip_px, hand_px)
    if not image.any():
        raise ValueError("mask has no foreground pixels")
    dx, dy = tip - hand
    angle = -np.pi / 2 - np.arctan2(dy, dx)
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s], [s, c]])
    rows, cols = np.nonzero(image)
    turned = (np.stack([cols, rows], axis=1) - hand) @ rotation.T
    low = np.floor(turned.min(axis=0)) - pad
    size = (np.ceil(turned.max(axis=0)) + pad - low + 1).astype(int)
    affine = np.hstack([rotation, (-rotation @ hand - low)[:, None]])
    out = cv2.warpAffine(image.astype(np.float32), affine, (int(size[0]), int(size[1])), flags=cv2.INTER_LINEAR)
    moved = np.array([tip, hand]) @ rotation.T + affine[:, 2]
    return ToolView(out >= 0.5, tuple(moved[0]), tuple(moved[1]))


def crop_tool_end(mask: np.ndarray, tooltip_px: Sequence[float], hand_px: Sequence[float], *,
                  keep_fraction: float = 0.75, pad: int = 2) -> ToolView:
    """Keep the foreground whose projection on the tooltip→hand axis is at most ``keep_fraction`` of the
    way to the hand (everything beyond the tooltip included), cropped to its bounding box plus ``pad``."""
    image, tip, hand = _inputs(mask, tooltip_px, hand_px)
    if not 0.0 < keep_fraction <= 1.0:
        raise ValueError(f"keep_fraction must be in (0, 1], got {keep_fraction}")
    axis = hand - tip
    rows, cols = np.mgrid[: image.shape[0], : image.shape[1]]
    along = ((cols - tip[0]) * axis[0] + (rows - tip[1]) * axis[1]) / float(axis @ axis)
    kept = image & (along <= keep_fraction + 1e-9)  # a cut exactly on a pixel row keeps it
    if not kept.any():
        raise ValueError("no foreground between the tooltip and the cut")
    r, c = np.nonzero(kept)
    shift = np.array([c.min() - pad, r.min() - pad])
    crop = np.zeros((np.ptp(r) + 1 + 2 * pad, np.ptp(c) + 1 + 2 * pad), dtype=bool)
    crop[r - shift[1], c - shift[0]] = True
    return ToolView(crop, tuple(tip - shift), tuple(hand - shift))


def tool_end_mask(mask: np.ndarray, tooltip_px: Sequence[float], hand_px: Sequence[float], *,
                  keep_fraction: float = 0.75) -> np.ndarray:
    """:func:`normalise_orientation` then :func:`crop_tool_end`: the oriented, cropped tool-end mask."""
    view = normalise_orientation(mask, tooltip_px, hand_px)
    return crop_tool_end(view.mask, view.tooltip, view.hand, keep_fraction=keep_fraction).mask


def _inputs(mask: np.ndarray, tooltip_px: Sequence[float], hand_px: Sequence[float]
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    image = np.asarray(mask)
    if image.ndim != 2:
        raise ValueError(f"mask must be a 2-D array, got shape {image.shape}")
    tip, hand = (np.asarray(p, dtype=np.float64).reshape(2) for p in (tooltip_px, hand_px))
    if np.allclose(tip, hand):
        raise ValueError(f"tooltip {tuple(tip)} and hand {tuple(hand)} coincide; no orientation")
    return image != 0, tip, hand
