"""Segmenting the tool blob in a view image, seeded at the tooltip's projection.

The simulated rig renders the tool against a plain background, so a flood fill from the tooltip pixel
(neighbour-to-neighbour colour differences within ``tolerance``, which follows smooth shading) stands in
for the paper's seeded graph-based segmentation.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np


def border_colour(image: np.ndarray) -> np.ndarray:
    """Per-channel median of the image's outermost pixel ring (the plain background's colour)."""
    pixels = _channels(image)
    ring = np.concatenate([pixels[0], pixels[-1], pixels[1:-1, 0], pixels[1:-1, -1]])
    return np.median(ring, axis=0)


def segment_tool(image: np.ndarray, tooltip_px: Sequence[float], *, tolerance: float = 12.0,
                 background_distance: float = 40.0, search_radius: int = 8,
                 background: Sequence[float] | None = None) -> np.ndarray:
    """Bool mask of the tool blob containing (or nearest to) the tooltip pixel ``(x, y)``.

    The seed is the pixel nearest the tooltip, within ``search_radius`` px, whose colour is farther than
    ``background_distance`` (Euclidean, image units) from ``background`` (default: :func:`border_colour`),
    so a tooltip projected just off the tool's edge still lands on it. The blob is grown from the seed by
    8-connected flood fill accepting neighbours whose channels each differ by at most ``tolerance``.
    """
    pixels = _channels(image)
    height, width = pixels.shape[:2]
    x, y = (round(float(v)) for v in tooltip_px)
    if not (0 <= x < width and 0 <= y < height):
        raise ValueError(f"tooltip pixel ({x}, {y}) is outside the {width}×{height} image")
    if search_radius < 0 or tolerance < 0 or background_distance < 0:
        raise ValueError("tolerance, background_distance and search_radius must be ≥ 0")
    reference = border_colour(image) if background is None else np.asarray(background, dtype=np.float64)
    seed = _seed(pixels, (x, y), reference, background_distance, search_radius)
    fill = np.zeros((height + 2, width + 2), dtype=np.uint8)
    flags = 8 | cv2.FLOODFILL_MASK_ONLY | (1 << 8)
    diff = (tolerance,) * 3
    cv2.floodFill(np.ascontiguousarray(pixels.astype(np.float32)), fill, seed, 0, diff, diff, flags)
    return fill[1:-1, 1:-1].astype(bool)


def _seed(pixels: np.ndarray, xy: tuple[int, int], reference: np.ndarray, min_distance: float,
          radius: int) -> tuple[int, int]:
    x, y = xy
    y0, x0 = max(0, y - radius), max(0, x - radius)
    window = pixels[y0:y + radius + 1, x0:x + radius + 1].astype(np.float64)
    rows, cols = np.mgrid[y0:y0 + window.shape[0], x0:x0 + window.shape[1]]
    offset = np.hypot(cols - x, rows - y)
    candidate = (np.linalg.norm(window - reference, axis=-1) > min_distance) & (offset <= radius)
    if not candidate.any():
        raise ValueError(f"no tool-coloured pixel within {radius} px of the tooltip pixel ({x}, {y})")
    best = np.argmin(np.where(candidate, offset, np.inf))
    return int(cols.flat[best]), int(rows.flat[best])


def _channels(image: np.ndarray) -> np.ndarray:
    pixels = np.asarray(image)
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    if pixels.ndim != 3 or pixels.shape[2] not in (1, 3) or min(pixels.shape[:2]) < 2:
        raise ValueError(f"image must be H×W or H×W×3 (at least 2×2), got shape {np.shape(image)}")
    return pixels
