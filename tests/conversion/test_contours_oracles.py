"""The contour-feature building blocks against independent oracles: a line-by-line transcription of
Zhang & Suen (1984), scikit-image, OpenCV, numpy.fft, PyWavelets, scipy.integrate and scipy.spatial."""

from __future__ import annotations

from itertools import pairwise

import cv2
import numpy as np
import pytest
import pywt
from scipy import ndimage
from scipy.integrate import quad
from scipy.spatial import ConvexHull
from scipy.spatial.distance import directed_hausdorff
from skimage.measure import regionprops
from skimage.morphology import skeletonize

from converters.contour_features import FEATURE_NAMES, contour_features, largest_contour, zhang_suen
from converters.contour_features.features import interior_image, polygon_moments
from converters.contour_features.signatures import (
    angle_histogram,
    angle_signature,
    bending_energy,
    fourier_ccs,
    resample_closed,
    scaling_function_table,
    wavelet_encode,
)
from converters.contour_features.thinning import BRANCHES, branch_counts

FEATURE = {name: i for i, name in enumerate(FEATURE_NAMES)}


def paper_zhang_suen(mask: np.ndarray) -> np.ndarray:
    """Zhang & Suen (1984) as printed: mark every deletable pixel of a sub-iteration, then delete."""
    img = (np.asarray(mask) != 0).astype(int)
    height, width = img.shape
    while True:
        changed = False
        for step in (0, 1):
            marked = []
            for r in range(1, height - 1):
                for c in range(1, width - 1):
                    if not img[r, c]:
                        continue
                    p2, p3, p4, p5, p6, p7, p8, p9 = (
                        img[r - 1, c], img[r - 1, c + 1], img[r, c + 1], img[r + 1, c + 1],
                        img[r + 1, c], img[r + 1, c - 1], img[r, c - 1], img[r - 1, c - 1],
                    )
                    ring = [p2, p3, p4, p5, p6, p7, p8, p9, p2]
                    b = sum(ring[:8])
                    a = sum(ring[i] == 0 and ring[i + 1] == 1 for i in range(8))
                    if not (2 <= b <= 6 and a == 1):
                        continue
                    if step == 0 and p2 * p4 * p6 == 0 and p4 * p6 * p8 == 0:
                        marked.append((r, c))
                    if step == 1 and p2 * p4 * p8 == 0 and p2 * p6 * p8 == 0:
                        marked.append((r, c))
            for r, c in marked:
                img[r, c] = 0
            changed |= bool(marked)
        if not changed:
            return img.astype(bool)


def random_masks(count: int, seed: int, max_side: int = 36) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    masks = []
    for i in range(count):
        h, w = rng.integers(3, max_side, 2)
        mask = (rng.random((h, w)) < rng.uniform(0.3, 0.95)).astype(np.uint8)
        if i % 2:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        masks.append(mask)
    return masks


def shape_masks() -> dict[str, np.ndarray]:
    shapes = {}
    for name, axes, angle in (("disk", (30, 30), 0), ("ellipse", (40, 18), 30), ("bar", (45, 6), 75)):
        mask = np.zeros((110, 110), np.uint8)
        cv2.ellipse(mask, (55, 55), axes, angle, 0, 360, 1, -1)
        shapes[name] = mask
    tee = np.zeros((120, 100), np.uint8)
    cv2.rectangle(tee, (45, 20), (56, 110), 1, -1)
    cv2.rectangle(tee, (15, 20), (85, 32), 1, -1)
    shapes["tee"] = tee
    ring = np.zeros((100, 100), np.uint8)
    cv2.circle(ring, (50, 50), 35, 1, 12)
    shapes["ring"] = ring
    return shapes


# --- Zhang–Suen thinning and branch counts ------------------------------------------------------------


@pytest.mark.parametrize("index", range(40))
def test_zhang_suen_equals_the_paper_on_random_masks(index: int) -> None:
    mask = random_masks(40, seed=1)[index]
    np.testing.assert_array_equal(zhang_suen(mask), paper_zhang_suen(mask))


@pytest.mark.parametrize("name", sorted(shape_masks()))
def test_zhang_suen_equals_the_paper_on_shapes(name: str) -> None:
    mask = shape_masks()[name]
    np.testing.assert_array_equal(zhang_suen(mask), paper_zhang_suen(mask))


@pytest.mark.parametrize("name", sorted(shape_masks()))
def test_zhang_suen_agrees_with_skimage_up_to_its_lookup_table(name: str) -> None:
    """skimage's ``method='zhang'`` uses a lookup table that differs from the paper's conditions
    (scikit-image issue #6175), so the skeletons agree in topology and position, not pixel for pixel."""
    mask = shape_masks()[name]
    ours, theirs = zhang_suen(mask), skeletonize(mask.astype(bool), method="zhang")
    assert not (ours & ~mask.astype(bool)).any()
    eight = np.ones((3, 3))
    assert ndimage.label(ours, eight)[1] == ndimage.label(theirs, eight)[1]
    a, b = np.argwhere(ours), np.argwhere(theirs)
    assert max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0]) <= 6.0
    assert abs(int(ours.sum()) - int(theirs.sum())) <= 0.2 * theirs.sum() + 3
    _, ours_branches = branch_counts(ours)
    _, their_branches = branch_counts(theirs)
    if name in ("tee", "ring", "bar"):
        assert (ours_branches >= 3).sum() == (their_branches >= 3).sum()
        assert (ours_branches == 1).sum() == (their_branches == 1).sum()


def test_zhang_suen_never_touches_the_image_border() -> None:
    mask = np.ones((12, 15), np.uint8)
    skeleton = zhang_suen(mask)
    border = np.ones(mask.shape, bool)
    border[1:-1, 1:-1] = False
    assert skeleton[border].all()


def test_zhang_suen_keeps_a_one_pixel_line_and_rejects_3d() -> None:
    line = np.zeros((5, 12), np.uint8)
    line[2, 1:11] = 1
    np.testing.assert_array_equal(zhang_suen(line), line.astype(bool))
    with pytest.raises(ValueError, match="2-D"):
        zhang_suen(np.zeros((3, 3, 3)))


def test_branch_table_counts_4_connected_background_components() -> None:
    four = ndimage.generate_binary_structure(2, 1)
    offsets = ((0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (1, 0), (0, 0))  # p2 … p9 in the 3×3 window
    for code in range(256):
        window = np.ones((3, 3), bool)
        for bit, (r, c) in enumerate(offsets):
            window[r, c] = bool((code >> bit) & 1)
        assert BRANCHES[code] == ndimage.label(~window, four)[1], code


def test_branch_counts_find_the_joint_and_ends_of_a_cross() -> None:
    cross = np.zeros((11, 11), np.uint8)
    cross[5, 1:10] = 1
    cross[1:10, 5] = 1
    coords, counts = branch_counts(cross)
    assert [tuple(c) for c in coords[counts >= 3]] == [(5, 5)]
    assert sorted(tuple(c) for c in coords[counts == 1]) == [(1, 5), (5, 1), (5, 9), (9, 5)]


# --- the binary image, moments and shape descriptors ---------------------------------------------------


@pytest.mark.parametrize("index", range(25))
def test_interior_image_is_point_polygon_test_strictly_inside(index: int) -> None:
    points = largest_contour(random_masks(25, seed=2, max_side=30)[index])
    inside, (x, y) = interior_image(points)
    polygon = points.reshape(-1, 1, 2).astype(np.int32)
    expected = np.array([[cv2.pointPolygonTest(polygon, (float(x + c), float(y + r)), False) > 0
                          for c in range(inside.shape[1])] for r in range(inside.shape[0])])
    np.testing.assert_array_equal(inside, expected)


@pytest.mark.parametrize("index", range(25))
def test_polygon_moments_match_cv2_moments(index: int) -> None:
    rng = np.random.default_rng(index)
    if index % 2:
        points = largest_contour(random_masks(25, seed=3)[index])
    else:  # an arbitrary float polygon, clockwise or not
        angles = np.sort(rng.uniform(0, 2 * np.pi, 12)) * (1 if index % 4 else -1)
        points = np.stack([np.cos(angles), np.sin(angles)], 1) * rng.uniform(5, 50, (12, 1)) + 60
    ours = polygon_moments(points)
    theirs = cv2.moments(points.astype(np.float32))
    scale = theirs["m00"]
    for key in ("m00", "m10", "m01", "m20", "m11", "m02"):
        assert getattr(ours, key) == pytest.approx(theirs[key], rel=1e-5, abs=1e-6 * scale * 60**2)
    np.testing.assert_allclose(ours.nu(), [theirs["nu02"], theirs["nu20"], theirs["nu11"]], rtol=1e-4, atol=1e-7)


def test_features_nu_and_area_are_opencvs() -> None:
    mask = shape_masks()["tee"]
    points = largest_contour(mask)
    moments = cv2.moments(points)
    f = contour_features(mask)
    np.testing.assert_allclose(f[[FEATURE["nu02"], FEATURE["nu20"], FEATURE["nu11"]]],
                               [moments["nu02"], moments["nu20"], moments["nu11"]], rtol=1e-9, atol=1e-12)
    assert f[FEATURE["area"]] == cv2.contourArea(points)
    assert f[FEATURE["perimeter"]] == pytest.approx(cv2.arcLength(points, True))


@pytest.mark.parametrize("name", ["disk", "ellipse", "bar", "tee"])
def test_shape_descriptors_against_regionprops_and_scipy(name: str) -> None:
    mask = shape_masks()[name]
    points = largest_contour(mask)
    f = dict(zip(FEATURE_NAMES, contour_features(mask), strict=True))
    props = regionprops(mask.astype(int))[0]
    min_row, min_col, max_row, max_col = props.bbox
    # The bounding box is the same box (regionprops' max is exclusive, like boundingRect's x + width).
    assert f["aspect_ratio"] == pytest.approx((max_col - min_col) / (max_row - min_row))
    centre_x = np.trunc(polygon_moments(points).centre[0])
    assert f["extent_right"] == pytest.approx(abs(max_col - centre_x))
    assert f["extent_left"] == pytest.approx(abs(min_col - centre_x))
    # Pick's theorem: polygon area = interior lattice points + boundary points / 2 − 1, and regionprops
    # counts interior and boundary pixels alike.
    inside, _ = interior_image(points)
    assert f["area"] == pytest.approx(inside.sum() + len(points) / 2 - 1)
    assert props.area == inside.sum() + len(points)
    assert f["hull_area"] == pytest.approx(ConvexHull(points).volume)
    assert f["solidity"] == pytest.approx(f["area"] / f["hull_area"])
    # Pixel counts exceed polygon areas by about half a pixel per boundary pixel.
    assert f["solidity"] == pytest.approx(props.solidity, rel=0.1)
    assert f["compactness"] == pytest.approx(4 * np.pi * f["area"] / f["perimeter"] ** 2)
    if name != "tee":  # for an ellipse the fitted ellipse and the moment ellipse coincide
        assert f["length"] == pytest.approx(props.axis_major_length, rel=0.04)
        assert f["width"] == pytest.approx(props.axis_minor_length, rel=0.08)
    assert f["elongation"] == pytest.approx(f["length"] / f["width"])
    assert f["rectangularity"] == pytest.approx(f["area"] / (f["length"] * f["width"]))


def test_disk_descriptors_are_those_of_a_disk() -> None:
    f = dict(zip(FEATURE_NAMES, contour_features(shape_masks()["disk"]), strict=True))
    assert f["length"] == pytest.approx(61, rel=0.03) and f["width"] == pytest.approx(61, rel=0.03)
    assert f["solidity"] > 0.97 and f["compactness"] > 0.85
    assert f["nu02"] == pytest.approx(1 / (4 * np.pi), rel=0.02) and abs(f["nu11"]) < 1e-4
    assert not f["defect_depth_0"] and not sum(f[f"skeleton_joints_{s}"] for s in ("left", "right"))


def test_convexity_defects_measure_a_notch() -> None:
    mask = np.zeros((90, 130), np.uint8)
    octagon = np.array([[30, 10], [100, 10], [120, 30], [120, 60], [100, 80], [30, 80], [10, 60], [10, 30]])
    cv2.fillPoly(mask, [octagon], 1)
    cv2.rectangle(mask, (60, 10), (70, 35), 0, -1)  # a 26-px-deep notch from the top edge
    f = dict(zip(FEATURE_NAMES, contour_features(mask), strict=True))
    assert f["defect_depth_0"] == pytest.approx(26, abs=1.0)
    assert f["defect_depth_1"] == 0
    # The notch's walls point sideways; the farthest point's direction is the mean of two θ values.
    assert sum(f[f"defect_direction_hist_{i}"] for i in range(8)) == 1


def test_defects_need_a_hull_of_more_than_four_points() -> None:
    mask = np.zeros((80, 120), np.uint8)
    cv2.rectangle(mask, (10, 10), (110, 70), 1, -1)
    cv2.rectangle(mask, (50, 10), (60, 35), 0, -1)  # notched, but the hull is the 4 rectangle corners
    f = dict(zip(FEATURE_NAMES, contour_features(mask), strict=True))
    assert f["defect_depth_0"] == 0 and sum(f[f"defect_direction_hist_{i}"] for i in range(8)) == 0


# --- signatures ---------------------------------------------------------------------------------------


def test_angle_signature_of_a_square_points_outwards() -> None:
    square = np.array([[0, 0], [0, 1], [0, 2], [1, 2], [2, 2], [2, 1], [2, 0], [1, 0]])  # as findContours
    theta = angle_signature(square, window=0)  # down the left edge (y grows downwards): normal 180° = −x
    np.testing.assert_allclose(theta, [180, 180, 90, 90, 0, 0, 270, 270])
    smoothed = angle_signature(square)
    assert smoothed[0] == pytest.approx(np.mean([270, 270, 180, 180, 90]))  # wraps around the start
    circular = np.degrees(np.arctan2(-1.0, -2.0)) + 360  # sin and cos sums of 270, 270, 180, 180, 90
    assert angle_signature(square, circular=True)[0] == pytest.approx(circular)
    np.testing.assert_array_equal(angle_histogram(theta), [2, 0, 2, 0, 2, 0, 2, 0])
    assert bending_energy(theta) == pytest.approx((90**2 * 3 + 270**2) / 8)


def test_resample_closed_is_equally_spaced_along_the_perimeter() -> None:
    square = np.array([[0, 0], [40, 0], [40, 40], [0, 40]])
    points = resample_closed(square, 16, integer=False)
    np.testing.assert_allclose(points[:5], [[0, 0], [10, 0], [20, 0], [30, 0], [40, 0]])
    steps = np.hypot(*np.diff(np.vstack([points, points[:1]]), axis=0).T)
    np.testing.assert_allclose(steps, 10)
    assert resample_closed(square, 1024).dtype == np.float64
    assert np.array_equal(resample_closed(square, 1024), np.rint(resample_closed(square, 1024)))


def test_fourier_ccs_is_opencv_dft_packing() -> None:
    signal = np.random.default_rng(0).uniform(20, 70, 1024)
    ours = fourier_ccs(signal)
    np.testing.assert_allclose(ours, cv2.dft(signal.reshape(-1, 1)).ravel()[:15], rtol=1e-12, atol=1e-9)
    spectrum = np.fft.fft(signal)
    np.testing.assert_allclose(ours[0], spectrum[0].real)
    np.testing.assert_allclose(ours[1::2], spectrum[1:8].real, atol=1e-9)
    np.testing.assert_allclose(ours[2::2], spectrum[1:8].imag, atol=1e-9)
    with pytest.raises(ValueError, match="fewer than 15"):
        fourier_ccs(signal[:10])


def test_scaling_function_table_is_pywavelets_db4_at_level_3() -> None:
    table = scaling_function_table()
    phi, _, x = pywt.Wavelet("db4").wavefun(level=3)
    assert len(table) == 57
    np.testing.assert_allclose(x, np.arange(57) / 8)
    np.testing.assert_allclose(table, phi, atol=1e-12)
    assert table[1] == pytest.approx(0.034583, abs=1e-6)
    assert table[8] == pytest.approx(1.008399, abs=1e-6)
    assert table[9] == pytest.approx(1.112135, abs=1e-6)


def _quad_coefficient(signal: np.ndarray, n: int, resolution: int) -> float:
    """c_{n+1} by adaptive quadrature over every breakpoint of the two interpolants."""
    x_s = np.linspace(0, 1, len(signal))
    u = np.arange(57) / 8
    phi = pywt.Wavelet("db4").wavefun(level=3)[0]
    lo, hi = n / resolution, (n + 7) / resolution
    breaks = np.union1d(x_s, (u + n) / resolution)
    breaks = np.concatenate([[lo], breaks[(breaks > lo) & (breaks < hi)], [hi]])

    def integrand(x: float) -> float:
        return (np.interp(x, x_s, signal) - signal[0]) * resolution * np.interp(resolution * x - n, u, phi)

    return sum(quad(integrand, a, b)[0] for a, b in pairwise(breaks))


@pytest.mark.parametrize("kind", ["smooth", "rough"])
def test_wavelet_encoder_matches_quadrature(kind: str) -> None:
    rng = np.random.default_rng(5)
    k = np.arange(1024)
    signal = 40 + 10 * np.sin(2 * np.pi * k / 1023 * 3) if kind == "smooth" else rng.uniform(10, 60, 1024)
    ours = wavelet_encode(signal)
    assert ours[0] == signal[0]
    expected = [_quad_coefficient(signal, n, 28) for n in range(14)]
    np.testing.assert_allclose(ours[1:], expected, rtol=1e-7, atol=1e-7)


def test_wavelet_encoder_of_a_constant_and_a_ramp() -> None:
    np.testing.assert_allclose(wavelet_encode(np.full(1024, 7.0)), [7.0] + [0.0] * 14, atol=1e-12)
    # ∫φ = 1 and ∫uφ(u)du = the first moment M1, so a ramp s(x) = x gives c_{n+1} = (n + M1)/R.
    u = np.arange(57) / 8
    table = scaling_function_table()
    first_moment = np.trapezoid(u * table, u) / np.trapezoid(table, u)
    ramp = wavelet_encode(np.linspace(0.0, 1.0, 1024), resolution=28)
    area = np.trapezoid(table, u)
    np.testing.assert_allclose(ramp[1:], (np.arange(14) + first_moment) / 28 * area, rtol=1e-3)


def test_wavelet_encoder_rejects_short_signals() -> None:
    with pytest.raises(ValueError, match="at least 2 samples"):
        wavelet_encode(np.ones(1))
