"""Colour quantisation for histogram trackers: HSV bins with a separate value-only range for grey pixels.

As in Pérez et al.'s colour particle filter, chromatic pixels (enough saturation and value) fall into
``hue_bins × sat_bins`` bins and the others into ``val_bins`` grey bins, so illumination changes move
fewer pixels between bins than RGB quantisation would.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class ColourBins:
    """An HSV quantiser of RGB frames into ``count`` bins."""

    hue_bins: int = 10
    sat_bins: int = 8
    val_bins: int = 8
    min_saturation: int = 40
    min_value: int = 40

    @property
    def count(self) -> int:
        """Number of bins."""
        return self.hue_bins * self.sat_bins + self.val_bins

    def quantise(self, rgb: np.ndarray) -> np.ndarray:
        """The bin index (int32) of every pixel of an (H, W, 3) ``rgb8`` image."""
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        hue = hsv[..., 0].astype(np.int32) * self.hue_bins // 180
        sat = hsv[..., 1].astype(np.int32) * self.sat_bins // 256
        val = hsv[..., 2].astype(np.int32) * self.val_bins // 256
        chromatic = (hsv[..., 1] >= self.min_saturation) & (hsv[..., 2] >= self.min_value)
        return np.where(chromatic, hue * self.sat_bins + sat, self.hue_bins * self.sat_bins + val)

