"""Shape features against scikit-image's regionprops, and the quadric curvature fit."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage.measure import label, regionprops

from converters.perception.shape import SHAPE_FEATURES, convex_hull_image, shape_features
from converters.perception.surface import curvature_features, quadric_coefficients, top_surface

ORACLE = {
    "area": "area", "convex_area": "area_convex", "eccentricity": "eccentricity",
    "equivalent_diameter": "equivalent_diameter_area", "euler_number": "euler_number", "extent": "extent",
    "filled_area": "area_filled", "major_axis_length": "axis_major_length",
    "minor_axis_length": "axis_minor_length", "solidity": "solidity",
}


def random_region(rng: np.random.Generator) -> np.ndarray:
    """The largest 8-connected region of a few random ellipses, sometimes with pepper holes."""
    mask = np.zeros((60, 70), np.uint8)
    for _ in range(rng.integers(1, 4)):
        cv2.ellipse(mask, (int(rng.integers(15, 55)), int(rng.integers(15, 45))),
                    (int(rng.integers(2, 20)), int(rng.integers(1, 15))), float(rng.uniform(0, 180)), 0, 360, 1, -1)
    if rng.random() < 0.5:
        mask[rng.random(mask.shape) < 0.05] = 0
    labels = label(mask, connectivity=2)
    return labels == 1 + np.argmax(np.bincount(labels.ravel())[1:])


@pytest.mark.parametrize("seed", range(40))
def test_shape_features_match_regionprops(seed: int) -> None:
    mask = random_region(np.random.default_rng(seed))
    ours = shape_features(mask)
    oracle = regionprops(mask.astype(np.uint8))[0]
    assert list(ours) == list(SHAPE_FEATURES)
    for name, attribute in ORACLE.items():
        assert ours[name] == pytest.approx(getattr(oracle, attribute), rel=1e-9, abs=1e-9), name


def test_holes_count_in_euler_number_and_filled_area() -> None:
    ring = np.zeros((20, 20), bool)
    ring[3:17, 3:17] = True
    ring[7:10, 7:10] = False
    ring[12:14, 12:14] = False
    features = shape_features(ring)
    assert features["euler_number"] == -1
    assert features["filled_area"] == 14 * 14
    assert features["area"] == 14 * 14 - 9 - 4


def test_convex_hull_of_an_l_shape_covers_the_corner_triangle() -> None:
    shape = np.zeros((10, 10), bool)
    shape[1:9, 1:3] = True
    shape[7:9, 1:9] = True
    hull = convex_hull_image(shape)
    assert hull[shape].all() and hull[5, 4] and not hull[2, 7]


def test_shape_features_reject_an_empty_mask() -> None:
    with pytest.raises(ValueError, match="empty"):
        shape_features(np.zeros((5, 5), bool))


def test_quadric_fit_recovers_the_coefficients_and_hessian_eigenvalues() -> None:
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-0.05, 0.05, (2, 500))
    a, b, c, d, e, f = -20.0, 3.0, -2.0, 0.1, -0.2, 0.05
    z = 0.5 * a * x * x + b * x * y + 0.5 * c * y * y + d * x + e * y + f
    points = np.column_stack([x, y, z])
    assert quadric_coefficients(points) == pytest.approx([a, b, c, d, e, f], abs=1e-9)
    shifted = points + np.array([0.3, -0.2, 0.0])
    assert curvature_features(shifted) == pytest.approx(np.linalg.eigvalsh([[a, b], [b, c]]))


def test_top_surface_drops_vertical_faces() -> None:
    grid = np.linspace(-0.04, 0.04, 30)
    top = np.array([[x, y, 0.05] for x in grid for y in grid])
    side = np.array([[0.04, y, z] for y in grid for z in np.linspace(0.0, 0.05, 15)])
    kept = top_surface(np.vstack([top, side]))
    assert len(kept) >= 0.95 * len(top)
    assert np.count_nonzero(np.isclose(kept[:, 2], 0.05)) >= len(kept) - 0.1 * len(side)
    assert curvature_features(kept) == pytest.approx((0.0, 0.0), abs=2.0)


def test_cylinder_top_has_the_curvature_of_its_radius() -> None:
    radius = 0.035
    angles = np.linspace(-1.2, 1.2, 60)
    points = np.array([[radius * np.sin(t), y, radius + radius * np.cos(t)] for t in angles
                       for y in np.linspace(-0.06, 0.06, 25)])
    low, high = curvature_features(top_surface(points))
    assert -1.6 / radius < low < -0.8 / radius
    assert abs(high) < 1.0
