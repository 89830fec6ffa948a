"""Contour features on synthetic tools (stick, hook, rake drawn with OpenCV): shapes differ, the orientation
normalisation makes the features (nearly) rotation invariant, and segmentation recovers the drawn blob."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from afford_data.schemas import MAR2015
from converters.contour_features import (
    FEATURE_NAMES,
    ContourFeatureConfig,
    contour_features,
    crop_tool_end,
    normalise_orientation,
    segment_tool,
    tool_end_mask,
    tool_view_features,
)

FEATURE = {name: i for i, name in enumerate(FEATURE_NAMES)}
TOOLS = ("stick", "hook", "rake")
# Canonical frame: hand centre at (0, 0), tooltip at (0, −200) (the tool points up); polygons in px.
SHAFT = np.array([[-6, 20], [6, 20], [6, -200], [-6, -200]])
HEADS = {
    "stick": [],
    "hook": [np.array([[-6, -200], [50, -200], [50, -186], [-6, -186]]),
             np.array([[36, -200], [50, -200], [50, -160], [36, -160]])],
    "rake": [np.array([[-45, -200], [45, -200], [45, -188], [-45, -188]])],
}
TOOL_COLOUR, HAND_COLOUR, BACKGROUND = (40, 90, 150), (220, 170, 140), (205, 210, 215)
# Features that do not depend on where the contour starts or on staircase edges.
GEOMETRIC = ("area", "perimeter", "length", "width", "hull_area", "solidity", "nu02", "nu20", "defect_depth_0")


def draw_tool(kind: str, angle_deg: float = 0.0, size: int = 520) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mask of ``kind`` rotated by ``angle_deg`` about the hand, with the tooltip and hand pixels (x, y)."""
    a = np.radians(angle_deg)
    rotation = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    hand = np.array([size / 2, size / 2])
    mask = np.zeros((size, size), np.uint8)
    for polygon in [SHAFT, *HEADS[kind]]:
        cv2.fillPoly(mask, [np.round(polygon @ rotation.T + hand).astype(np.int32)], 1)
    return mask, np.array([0.0, -200.0]) @ rotation.T + hand, hand


def render(kind: str, angle_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """An RGB view: the tool (shaded along its length) on a plain background, a hand blob over its base."""
    mask, tooltip, hand = draw_tool(kind, angle_deg)
    image = np.empty((*mask.shape, 3), np.uint8)
    image[:] = BACKGROUND
    rows = np.arange(mask.shape[0])[:, None, None]
    shade = (np.array(TOOL_COLOUR) + 0.05 * rows).astype(np.uint8)  # a smooth lighting gradient
    image[mask.astype(bool)] = np.broadcast_to(shade, image.shape)[mask.astype(bool)]
    cv2.circle(image, tuple(int(v) for v in hand), 22, HAND_COLOUR, -1)
    tool = mask.astype(bool) & ~(image == HAND_COLOUR).all(axis=-1)
    return image, tool, tooltip, hand


def oriented_features(kind: str, angle_deg: float, config: ContourFeatureConfig | None = None) -> np.ndarray:
    mask, tooltip, hand = draw_tool(kind, angle_deg)
    return contour_features(tool_end_mask(mask, tooltip, hand), config)


def test_feature_names_are_the_schema_tool_view() -> None:
    assert len(FEATURE_NAMES) == 75 == len(set(FEATURE_NAMES))
    assert MAR2015.views["tool"] == FEATURE_NAMES
    assert FEATURE_NAMES[45:49] == ("fourier_0", "wavelet_0", "fourier_1", "wavelet_1")
    assert FEATURE_NAMES[21:24] == ("nu02", "nu20", "nu11")
    assert MAR2015.view_columns("effect")[0] == "effect_offset_m5"
    assert len(MAR2015.views["effect"]) == 11


@pytest.mark.parametrize("kind", TOOLS)
def test_features_are_finite_and_the_skeleton_sees_the_head(kind: str) -> None:
    f = dict(zip(FEATURE_NAMES, oriented_features(kind, 0.0), strict=True))
    assert all(np.isfinite(v) for v in f.values())
    joints = f["skeleton_joints_left"] + f["skeleton_joints_right"]
    ends = f["skeleton_ends_left"] + f["skeleton_ends_right"]
    assert joints == f["skeleton_joints_below"] + f["skeleton_joints_over"]
    assert ends == f["skeleton_ends_below"] + f["skeleton_ends_over"]
    assert (joints, ends) == {"stick": (0, 2), "hook": (0, 2), "rake": (1, 3)}[kind]
    assert f["wavelet_0"] > 10 and f["fourier_0"] > 1024 * 10  # s(0) and Σ s: centroid distances in px
    if kind == "stick":
        assert f["defect_depth_0"] == 0 and f["solidity"] > 0.95
    else:
        assert f["defect_depth_0"] > 10 and f["solidity"] < 0.8


def test_tools_differ() -> None:
    features = np.array([oriented_features(kind, 0.0) for kind in TOOLS])
    for i in range(3):
        for j in range(i + 1, 3):
            differs = ~np.isclose(features[i], features[j], rtol=0.05)
            assert differs.sum() > 30, (TOOLS[i], TOOLS[j])


@pytest.mark.parametrize("kind", TOOLS)
@pytest.mark.parametrize("angle", [90, 180, 270])
def test_right_angle_rotations_normalise_to_identical_features(kind: str, angle: int) -> None:
    np.testing.assert_array_equal(oriented_features(kind, angle), oriented_features(kind, 0))


@pytest.mark.parametrize("kind", TOOLS)
@pytest.mark.parametrize("angle", [-150, -30, 25, 60, 135, 200])
def test_oblique_rotations_keep_the_geometry(kind: str, angle: int) -> None:
    upright, turned = oriented_features(kind, 0), oriented_features(kind, angle)
    for name in GEOMETRIC:
        assert turned[FEATURE[name]] == pytest.approx(upright[FEATURE[name]], rel=0.12, abs=1.5), name
    for group in ("skeleton_joints", "skeleton_ends"):  # a staircase edge can grow one spur
        columns = [FEATURE[f"{group}_{side}"] for side in ("left", "right")]
        assert abs(turned[columns].sum() - upright[columns].sum()) <= 1, group


def test_normalised_rotations_stay_closer_to_their_tool_than_to_other_tools() -> None:
    """Re-rasterising a turned tool perturbs staircase-sensitive features (angle histogram, bending energy);
    starting the signature above the mass centre keeps the Fourier/wavelet phases stable too."""
    config = ContourFeatureConfig(start_point="above_centre")
    angles = (0, 25, 60, 135, 200, -30)
    features = {kind: np.array([oriented_features(kind, a, config) for a in angles]) for kind in TOOLS}
    pooled = np.vstack(list(features.values()))
    scale = pooled.std(axis=0) + 1e-9
    z = {kind: (f - pooled.mean(axis=0)) / scale for kind, f in features.items()}
    centres = {kind: v.mean(axis=0) for kind, v in z.items()}
    for kind, rows in z.items():
        own = np.linalg.norm(rows - centres[kind], axis=1).max()
        nearest_other = min(np.linalg.norm(centres[kind] - centres[o]) for o in TOOLS if o != kind)
        assert own < nearest_other, kind


def test_start_point_only_moves_the_signature_features() -> None:
    mask, tooltip, hand = draw_tool("hook", 0)
    cropped = tool_end_mask(mask, tooltip, hand)
    raster = contour_features(cropped)
    above = contour_features(cropped, ContourFeatureConfig(start_point="above_centre"))
    np.testing.assert_allclose(raster[:45], above[:45])
    assert not np.allclose(raster[45:], above[45:])
    # Where the signature starts changes the phases, never the magnitudes of the Fourier terms.
    def magnitudes(f: np.ndarray) -> np.ndarray:
        ccs = f[45::2]
        return np.hypot(ccs[1::2], ccs[2::2])
    np.testing.assert_allclose(magnitudes(raster), magnitudes(above), rtol=0.02, atol=30)


def test_normalise_orientation_points_the_tool_up() -> None:
    mask, tooltip, hand = draw_tool("rake", 120)
    view = normalise_orientation(mask, tooltip, hand)
    (tx, ty), (hx, hy) = view.tooltip, view.hand
    assert tx == pytest.approx(hx) and hy - ty == pytest.approx(200)
    assert view.mask.sum() == pytest.approx(mask.sum(), rel=0.02)
    rows, cols = np.nonzero(view.mask)
    height, width = view.mask.shape  # 2 px of padding; bilinear edges may move by a pixel
    for margin in (rows.min(), cols.min(), height - 1 - rows.max(), width - 1 - cols.max()):
        assert 1 <= margin <= 3
    assert rows.min() <= ty + 1  # nothing lost above the tooltip


def test_crop_keeps_three_quarters_of_the_way_to_the_hand() -> None:
    mask, tooltip, hand = draw_tool("stick", 0)
    view = crop_tool_end(mask, tooltip, hand, keep_fraction=0.75)
    rows = np.nonzero(view.mask)[0]
    assert rows.max() - view.tooltip[1] == pytest.approx(150, abs=1)
    assert rows.min() == pytest.approx(view.tooltip[1], abs=1)
    assert crop_tool_end(mask, tooltip, hand, keep_fraction=0.5).mask.sum() < view.mask.sum()
    with pytest.raises(ValueError, match="keep_fraction"):
        crop_tool_end(mask, tooltip, hand, keep_fraction=0.0)
    with pytest.raises(ValueError, match="coincide"):
        normalise_orientation(mask, tooltip, tooltip)


@pytest.mark.parametrize("kind", TOOLS)
def test_segment_tool_recovers_the_drawn_blob(kind: str) -> None:
    image, tool, tooltip, hand = render(kind, 35)
    off_tip = tooltip + 4 * (tooltip - hand) / np.linalg.norm(tooltip - hand)  # 4 px beyond the tip
    mask = segment_tool(image, off_tip)
    assert (mask & tool).sum() / (mask | tool).sum() > 0.99
    assert not (mask & ~tool).any()  # neither background nor the hand


def test_view_pipeline_equals_features_of_the_true_blob() -> None:
    image, tool, tooltip, hand = render("hook", -40)
    expected = contour_features(tool_end_mask(tool, tooltip, hand))
    np.testing.assert_allclose(tool_view_features(image, tooltip, hand), expected)


def test_segment_tool_errors() -> None:
    image, _, tooltip, _ = render("stick")
    with pytest.raises(ValueError, match="outside"):
        segment_tool(image, (-5, 10))
    with pytest.raises(ValueError, match="no tool-coloured pixel within 3 px"):
        segment_tool(image, (10, 10), search_radius=3)
    with pytest.raises(ValueError, match="H×W"):
        segment_tool(np.zeros((4, 4, 2)), (1, 1))
    assert segment_tool(image[..., 0], tooltip).sum() > 0  # grey images work too


def test_feature_errors() -> None:
    with pytest.raises(ValueError, match="no foreground"):
        contour_features(np.zeros((20, 20), np.uint8))
    tiny = np.zeros((10, 10), np.uint8)
    tiny[4, 4:6] = 1
    with pytest.raises(ValueError, match="at least 5"):
        contour_features(tiny)
    with pytest.raises(ValueError, match="start_point"):
        ContourFeatureConfig(start_point="middle")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="resample_points"):
        ContourFeatureConfig(resample_points=10)
