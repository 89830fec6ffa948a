"""A background image learned from a video's first frames, foreground masks, and the start of motion.

The start of motion is found as in Fitzpatrick et al.: the first frame whose foreground (what differs from
the learned background, e.g. the arm moving in towards the object) expands well beyond its level while
the background was learned.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np


class BackgroundModel:
    """Per-pixel median of the learning frames; a pixel is foreground when it differs by more than a
    threshold derived from the learning frames' own noise."""

    def __init__(self, frames: Sequence[np.ndarray], *, noise_sigmas: float = 4.0, min_difference: int = 20):
        if not frames:
            raise ValueError("a background model needs at least one frame")
        stack = np.stack(frames)
        self.image = np.median(stack, axis=0).astype(np.uint8) if len(frames) > 1 else stack[0].copy()
        # Sensor noise from consecutive learning frames (the difference of two has sqrt(2) times its spread).
        noise = 0.0
        if len(frames) > 1:
            difference = np.maximum.reduce(cv2.split(cv2.absdiff(stack[1], stack[0])))
            noise = 1.4826 * float(np.median(difference)) / np.sqrt(2.0)
        self.threshold = max(float(min_difference), noise_sigmas * noise)
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))

    def foreground(self, frame: np.ndarray) -> np.ndarray:
        """Boolean foreground mask of an (H, W, 3) frame (largest channel difference, opened once)."""
        difference = np.maximum.reduce(cv2.split(cv2.absdiff(frame, self.image)))
        mask = (difference > self.threshold).astype(np.uint8)
        return cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._kernel) > 0


def motion_start(areas: Sequence[float], learning_frames: int, min_expansion: float) -> int:
    """Index of the first frame whose foreground area exceeds the learning frames' level by a margin.

    The margin is ``min_expansion`` pixels or five robust deviations of the learning frames' areas,
    whichever is larger. Returns ``len(areas)`` when the foreground never expands.
    """
    values = np.asarray(areas, dtype=np.float64)
    baseline = values[: max(1, learning_frames)]
    level = float(np.median(baseline))
    spread = 1.4826 * float(np.median(np.abs(baseline - level)))
    expanded = np.flatnonzero(values > level + max(min_expansion, 5.0 * spread))
    return int(expanded[0]) if len(expanded) else len(values)
