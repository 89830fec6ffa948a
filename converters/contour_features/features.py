"""The 75 contour features of Mar et al. (ICRA 2015), in the order of spec §6.3.

Every feature is computed from the largest external contour of a binary tool-blob mask (integer pixel
points, as ``cv2.findContours(..., RETR_EXTERNAL, CHAIN_APPROX_NONE)`` returns them). Image
coordinates: x = column, y = row (downwards).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from afford_data.schemas import MAR2015
from converters.contour_features import signatures
from converters.contour_features.orientation import tool_end_mask
from converters.contour_features.segmentation import segment_tool
from converters.contour_features.thinning import branch_counts, zhang_suen

FEATURE_NAMES: tuple[str, ...] = MAR2015.views["tool"]
"""Names of the 75 features in extraction order, as the mar2015 table schema declares them:
convexity defects (0–12), skeleton joints and ends left/right/below/over the mass centre (13–20; "below"
is y ≤ cy in image rows, the original's naming), nu02/nu20/nu11 (21–23), shape descriptors (24–36),
angle-signature histogram (37–44), then ``fourier_p``/``wavelet_p`` interleaved (45–74)."""


@dataclass(frozen=True)
class ContourFeatureConfig:
    """Parameters of the extractor; the defaults follow spec §6.3 (the original code's behaviour)."""

    min_defect_depth_px: float = 4.0  # convexity defects at most this deep are ignored
    resample_points: int = 1024  # centroid-distance signature length
    wavelet_resolution: int = 28  # R of the scaling-function encoder
    truncate_centre: bool = True  # the mass centre is truncated to integer pixels
    circular_angle_mean: bool = False  # the original averages angles arithmetically across 0/360
    # Where the contour (and so the Fourier/wavelet signature) starts: "raster" keeps findContours' first
    # point (the original); "above_centre" starts at the point straight above the mass centre, which
    # does not jump along a flat top edge when an oriented blob is re-rasterised.
    start_point: Literal["raster", "above_centre"] = "raster"

    def __post_init__(self) -> None:
        if self.min_defect_depth_px < 0:
            raise ValueError(f"min_defect_depth_px must be ≥ 0, got {self.min_defect_depth_px}")
        if self.resample_points < 29:
            raise ValueError(f"resample_points must be ≥ 29 (15 CCS values), got {self.resample_points}")
        if self.wavelet_resolution < 1:
            raise ValueError(f"wavelet_resolution must be ≥ 1, got {self.wavelet_resolution}")
        if self.start_point not in ("raster", "above_centre"):
            raise ValueError(f"start_point must be 'raster' or 'above_centre', got {self.start_point!r}")


@dataclass(frozen=True)
class PolygonMoments:
    """Raw moments m00 … m02 of a polygon (Green's theorem), sign-normalised so that m00 ≥ 0."""

    m00: float
    m10: float
    m01: float
    m20: float
    m11: float
    m02: float

    @property
    def centre(self) -> tuple[float, float]:
        """(x, y) of the mass centre."""
        return self.m10 / self.m00, self.m01 / self.m00

    def nu(self) -> tuple[float, float, float]:
        """Normalised central moments (nu02, nu20, nu11) = mu_pq / m00²."""
        cx, cy = self.centre
        mu20 = self.m20 - cx * self.m10
        mu02 = self.m02 - cy * self.m01
        mu11 = self.m11 - cx * self.m01
        scale = self.m00**2
        return mu02 / scale, mu20 / scale, mu11 / scale


def polygon_moments(points: np.ndarray) -> PolygonMoments:
    """Moments of the area enclosed by the closed polygon ``points`` (n, 2)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    a = x * yn - xn * y
    m00 = a.sum() / 2.0
    if m00 == 0.0:
        raise ValueError("the contour encloses no area")
    sign = np.sign(m00)
    return PolygonMoments(
        m00=abs(m00),
        m10=sign * ((x + xn) * a).sum() / 6.0,
        m01=sign * ((y + yn) * a).sum() / 6.0,
        m20=sign * ((x * x + x * xn + xn * xn) * a).sum() / 12.0,
        m11=sign * ((x * yn + 2.0 * x * y + 2.0 * xn * yn + xn * y) * a).sum() / 24.0,
        m02=sign * ((y * y + y * yn + yn * yn) * a).sum() / 12.0,
    )


def largest_contour(mask: np.ndarray) -> np.ndarray:
    """The largest-area external contour of ``mask`` (nonzero = foreground) as int32 points (n, 2)."""
    image = np.asarray(mask)
    if image.ndim != 2:
        raise ValueError(f"mask must be a 2-D array, got shape {image.shape}")
    contours, _ = cv2.findContours((image != 0).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise ValueError("mask has no foreground pixels")
    return max(contours, key=cv2.contourArea).reshape(-1, 2)


def interior_image(points: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
    """The bounding-box crop in which pixels strictly inside the polygon are True (contour pixels and
    outside pixels False), and the crop's top-left (x, y)."""
    pts = np.asarray(points, dtype=np.int32).reshape(-1, 2)
    x, y, w, h = cv2.boundingRect(pts)
    local = pts - (x, y)
    inside = np.zeros((h, w), dtype=np.uint8)
    cv2.fillPoly(inside, [local], 1)
    inside[local[:, 1], local[:, 0]] = 0
    return inside.astype(bool), (x, y)


def contour_features(mask: np.ndarray, config: ContourFeatureConfig | None = None) -> np.ndarray:
    """The 75 features (``FEATURE_NAMES`` order) of the largest external contour of ``mask``."""
    return features_of_contour(largest_contour(mask), config)


def tool_view_features(image: np.ndarray, tooltip_px: tuple[float, float], hand_px: tuple[float, float], *,
                       keep_fraction: float = 0.75, config: ContourFeatureConfig | None = None,
                       **segmentation: float) -> np.ndarray:
    """The whole per-view pipeline: :func:`segment_tool` seeded at the tooltip, orientation normalisation
    and the tool-end crop (:func:`tool_end_mask`), then :func:`contour_features`."""
    mask = segment_tool(image, tooltip_px, **segmentation)
    return contour_features(tool_end_mask(mask, tooltip_px, hand_px, keep_fraction=keep_fraction), config)


def features_of_contour(points: np.ndarray, config: ContourFeatureConfig | None = None) -> np.ndarray:
    """The 75 features of a closed integer contour (n, 2), as :func:`contour_features`."""
    cfg = config or ContourFeatureConfig()
    pts = np.asarray(points, dtype=np.int32).reshape(-1, 2)
    if len(pts) < 5:
        raise ValueError(f"the contour has {len(pts)} points; at least 5 are needed (ellipse fit)")
    moments = polygon_moments(pts)
    centre = np.array(moments.centre)
    if cfg.truncate_centre:
        centre = np.trunc(centre)
    if cfg.start_point == "above_centre":
        offset = pts - centre
        pts = np.roll(pts, -int(np.argmin(np.abs(np.arctan2(offset[:, 0], -offset[:, 1])))), axis=0)
    theta = signatures.angle_signature(pts, circular=cfg.circular_angle_mean)

    depths, directions = _convexity_defects(pts, theta, cfg.min_defect_depth_px)
    joints, ends = _skeleton_counts(pts, centre)

    area = cv2.contourArea(pts)
    if area <= 0:
        raise ValueError("the contour encloses no area")
    perimeter = cv2.arcLength(pts, closed=True)
    (_, _), (width, length), _ = cv2.fitEllipse(pts)
    bx, _, bw, bh = cv2.boundingRect(pts)
    hull_area = cv2.contourArea(cv2.convexHull(pts))
    shape = [
        area, perimeter, 4.0 * np.pi * area / perimeter**2, length, width, bw / bh,
        abs(bx + bw - centre[0]), abs(bx - centre[0]), length / width, area / (width * length),
        hull_area, area / hull_area, signatures.bending_energy(theta),
    ]

    resampled = signatures.resample_closed(pts, cfg.resample_points)
    distance = np.hypot(*(resampled - centre).T)
    fourier = signatures.fourier_ccs(distance, 15)
    wavelet = signatures.wavelet_encode(distance, 15, resolution=cfg.wavelet_resolution)
    return np.concatenate([
        depths, directions, joints, ends, moments.nu(), shape, signatures.angle_histogram(theta),
        np.stack([fourier, wavelet], axis=1).ravel(),
    ]).astype(np.float64)


def _convexity_defects(pts: np.ndarray, theta: np.ndarray, min_depth: float) -> tuple[np.ndarray, np.ndarray]:
    """The 5 largest defect depths (px, zero-padded) and the 8-bin histogram of defect directions."""
    depths, hist = np.zeros(5), np.zeros(8)
    hull = np.sort(cv2.convexHull(pts, returnPoints=False).ravel()).astype(np.int32)
    if len(hull) <= 4:
        return depths, hist
    defects = cv2.convexityDefects(pts, hull.reshape(-1, 1))
    if defects is None:
        return depths, hist
    defects = defects.reshape(-1, 4)
    kept = defects[defects[:, 3] > min_depth * 256.0]
    deepest = np.sort(kept[:, 3] / 256.0)[::-1][:5]
    depths[: len(deepest)] = deepest
    far = kept[:, 2]
    hist = signatures.angle_histogram(np.mod((theta[far] + theta[far - 1]) / 2.0, 360.0))
    return depths, hist


def _skeleton_counts(pts: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Skeleton joints (≥ 3 branches) and end points (1 branch) left/right/below/over of ``centre``."""
    inside, origin = interior_image(pts)
    coords, branches = branch_counts(zhang_suen(inside))
    cx, cy = centre - origin
    rows, cols = coords[:, 0], coords[:, 1]
    sides = np.stack([cols - cx <= 0, cols - cx > 0, rows - cy <= 0, rows - cy > 0])
    return (sides & (branches >= 3)).sum(axis=1).astype(float), (sides & (branches == 1)).sum(axis=1).astype(float)
