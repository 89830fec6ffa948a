"""Object appearance change over a push (ridge2009 section 4.2.2).

A colour model from the object's segmentation in the first frame is back-projected (Swain & Ballard's
ratio histogram, OpenCV ``calcBackProject``) inside a broad window around the tracker's estimate, and
mean shift on the back-projection localises the object in it. Colour and edge-orientation histograms of
that inner rectangle are compared between consecutive frames with the Bhattacharyya distance
(``compareHist``); their averages from the start of motion to the end are the three appearance features.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

Rect = tuple[int, int, int, int]


@dataclass(frozen=True)
class AppearanceParams:
    """Tuning of the localisation and the histograms; recorded in the table's provenance."""

    window_scale: float = 2.0
    edge_bins: int = 18
    canny_low: int = 40
    canny_high: int = 120

    def as_dict(self) -> dict[str, object]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)


def clip_rect(rect: Rect, shape: tuple[int, ...]) -> Rect:
    """``rect`` (x, y, w, h) cut to the image; at least one pixel."""
    x, y, w, h = rect
    x0, y0 = min(max(x, 0), shape[1] - 1), min(max(y, 0), shape[0] - 1)
    x1, y1 = max(min(x + w, shape[1]), x0 + 1), max(min(y + h, shape[0]), y0 + 1)
    return x0, y0, x1 - x0, y1 - y0


def bhattacharyya(first: np.ndarray, second: np.ndarray) -> float:
    """OpenCV's Bhattacharyya distance of two histograms; 0 for two empty ones."""
    if not first.any() and not second.any():
        return 0.0
    return float(cv2.compareHist(first, second, cv2.HISTCMP_BHATTACHARYYA))


class AppearanceMeter:
    """Localises the object in each frame and records histogram differences between consecutive frames."""

    def __init__(self, bins: np.ndarray, mask: np.ndarray, bin_count: int,
                 params: AppearanceParams | None = None) -> None:
        """``bins``: the first frame's quantised colours; ``mask``: the object there."""
        self.params = params or AppearanceParams()
        self._bin_count = bin_count
        plane = np.ascontiguousarray(bins, dtype=np.uint8)
        ranges = [0, bin_count]
        model = cv2.calcHist([plane], [0], mask.astype(np.uint8), [bin_count], ranges)
        scene = cv2.calcHist([plane], [0], None, [bin_count], ranges)
        # Ratio histogram: colours frequent on the object but rare in the scene back-project brightest.
        ratio = np.minimum(model / np.maximum(model.sum(), 1.0) / np.maximum(scene / scene.sum(), 1e-12), 1.0)
        self._model = (ratio / max(float(ratio.max()), 1e-12) * 255.0).astype(np.float32)
        self._size = tuple(cv2.boundingRect(mask.astype(np.uint8))[2:])
        self._previous: tuple[np.ndarray, np.ndarray] | None = None
        self.colour_differences: list[float] = []
        self.edge_differences: list[float] = []

    def localise(self, bins: np.ndarray, centre: tuple[float, float], size: float = 1.0) -> Rect:
        """The inner rectangle: mean shift on the back-projection in a window around ``centre``; ``size``
        scales the object's first-frame box (it grows as the object nears the camera)."""
        w, h = (max(1, round(size * side)) for side in self._size)
        scale = self.params.window_scale
        window = clip_rect((round(centre[0] - scale * w / 2), round(centre[1] - scale * h / 2),
                            round(scale * w), round(scale * h)), bins.shape)
        wx, wy, ww, wh = window
        crop = np.ascontiguousarray(bins[wy:wy + wh, wx:wx + ww], dtype=np.uint8)
        back = cv2.calcBackProject([crop], [0], self._model, [0, self._bin_count], 1)
        start = clip_rect((round(centre[0] - w / 2) - wx, round(centre[1] - h / 2) - wy, w, h),
                          crop.shape)
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 10, 1.0)
        _, (x, y, rw, rh) = cv2.meanShift(back, start, criteria)
        return x + wx, y + wy, rw, rh

    def update(self, bins: np.ndarray, grey: np.ndarray, centre: tuple[float, float], size: float = 1.0) -> Rect:
        """Localise the object in this frame and record its histogram differences to the previous one."""
        x, y, w, h = self.localise(bins, centre, size)
        plane = np.ascontiguousarray(bins[y:y + h, x:x + w], dtype=np.uint8)
        colour = cv2.calcHist([plane], [0], None, [self._bin_count], [0, self._bin_count])
        edges = self._edge_histogram(np.ascontiguousarray(grey[y:y + h, x:x + w]))
        if self._previous is not None:
            self.colour_differences.append(bhattacharyya(self._previous[0], colour))
            self.edge_differences.append(bhattacharyya(self._previous[1], edges))
        self._previous = (colour, edges)
        return x, y, w, h

    def features(self, start: int) -> tuple[float, float, float]:
        """Mean colour and edge differences between consecutive frames from frame ``start`` on, and their
        product (zeros when fewer than two frames follow ``start``)."""
        colour = self.colour_differences[max(start, 0):]  # entry i compares frames i and i + 1
        edge = self.edge_differences[max(start, 0):]
        if not colour:
            return 0.0, 0.0, 0.0
        mean_colour, mean_edge = float(np.mean(colour)), float(np.mean(edge))
        return mean_colour, mean_edge, mean_colour * mean_edge

    def _edge_histogram(self, grey: np.ndarray) -> np.ndarray:
        """Orientations (0–180°) of the Canny edge pixels of a grey patch."""
        p = self.params
        edges = cv2.Canny(grey, p.canny_low, p.canny_high)
        gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
        gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
        angle = np.mod(cv2.phase(gx, gy, angleInDegrees=True), 180.0).astype(np.float32)
        return cv2.calcHist([angle], [0], edges, [p.edge_bins], [0, 180])
