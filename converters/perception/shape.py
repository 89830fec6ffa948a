"""Ten shape features of a binary segmentation, with scikit-image ``regionprops`` definitions.

Computed with OpenCV (moments, connected components, convex hull); scikit-image is only the tests' oracle.
Lengths are in pixels; moments are those of pixel centres, as ``regionprops`` takes them.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

SHAPE_FEATURES = (
    "area", "convex_area", "eccentricity", "equivalent_diameter", "euler_number", "extent", "filled_area",
    "major_axis_length", "minor_axis_length", "solidity",
)
# Pixel edge midpoints: regionprops takes a pixel's hull extent from these (skimage ``_offsets_diamond``).
_DIAMOND = np.array([[0.0, -0.5], [0.0, 0.5], [-0.5, 0.0], [0.5, 0.0]])
_HULL_TOLERANCE = 1e-9


def shape_features(mask: np.ndarray) -> dict[str, float]:
    """The ten features of the one region in ``mask`` (boolean or 0/1, any nonzero pixel is the region)."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        raise ValueError("the mask is empty; shape features need at least one pixel")
    top, left = rows.min(), cols.min()
    crop = np.ascontiguousarray(mask[top:rows.max() + 1, left:cols.max() + 1] != 0, dtype=np.uint8)
    area = float(len(rows))
    convex_area = float(np.count_nonzero(convex_hull_image(crop)))
    moments = cv2.moments(crop, binaryImage=True)
    covariance = np.array([[moments["mu20"], moments["mu11"]], [moments["mu11"], moments["mu02"]]]) / area
    minor_var, major_var = np.clip(np.linalg.eigvalsh(covariance), 0.0, None)
    eccentricity = 0.0 if major_var == 0 else math.sqrt(1.0 - minor_var / major_var)
    return {
        "area": area,
        "convex_area": convex_area,
        "eccentricity": eccentricity,
        "equivalent_diameter": math.sqrt(4.0 * area / math.pi),
        "euler_number": float(euler_number(crop)),
        "extent": area / crop.size,
        "filled_area": area + float(np.count_nonzero(_holes(crop, connectivity=8))),
        "major_axis_length": 4.0 * math.sqrt(major_var),
        "minor_axis_length": 4.0 * math.sqrt(minor_var),
        "solidity": area / convex_area,
    }


def convex_hull_image(mask: np.ndarray) -> np.ndarray:
    """Pixels whose centres lie in the convex hull of the region's pixel-edge midpoints (borders included)."""
    rows, cols = np.nonzero(mask)
    points = (np.column_stack([rows, cols])[:, None, :] + _DIAMOND).reshape(-1, 2)
    hull = cv2.convexHull(points[:, ::-1].astype(np.float32)).reshape(-1, 2).astype(np.float64)
    grid_rows, grid_cols = np.indices(mask.shape)
    inside = np.ones(mask.shape, dtype=bool)
    # cv2.convexHull returns the vertices in one consistent turn; keep pixels on the inner side of every edge.
    edges = np.roll(hull, -1, axis=0) - hull
    orientation = np.sign(np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1]))
    for (x0, y0), (dx, dy) in zip(hull, edges, strict=True):
        cross = dx * (grid_rows - y0) - dy * (grid_cols - x0)
        inside &= orientation * cross >= -_HULL_TOLERANCE
    return inside


def euler_number(mask: np.ndarray) -> int:
    """Objects (8-connected) minus holes (4-connected background not reaching the border)."""
    objects = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)[0] - 1
    return int(objects - _count_holes(mask, connectivity=4))


def _count_holes(mask: np.ndarray, connectivity: int) -> int:
    """Background components other than the one around the (padded) region."""
    padded = np.pad(mask == 0, 1, constant_values=True).astype(np.uint8)
    return cv2.connectedComponents(padded, connectivity=connectivity)[0] - 2


def _holes(mask: np.ndarray, connectivity: int) -> np.ndarray:
    """Background pixels not connected to the border (``binary_fill_holes`` with a full 3×3 structure)."""
    padded = np.pad(mask == 0, 1, constant_values=True).astype(np.uint8)
    labels = cv2.connectedComponents(padded, connectivity=connectivity)[1]
    return labels[1:-1, 1:-1] > 1  # label 0 is the region, 1 the background around it
