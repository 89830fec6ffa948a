"""Range + intensity segmentation on synthetic captures with known masks."""

from __future__ import annotations

import numpy as np
import pytest

from converters.perception.geometry import TransformTree, apply, depth_points, invert, quaternion_matrix, rigid
from converters.perception.segmentation import (
    SegmentationError,
    SegmentationParams,
    fit_table_plane,
    segment_object,
)
from converters.perception.surface import curvature_features, top_surface


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.count_nonzero(a & b) / np.count_nonzero(a | b))


@pytest.mark.parametrize("kind", ["box", "cylinder"])
@pytest.mark.parametrize("seed", range(3))
def test_segmentation_recovers_the_object_mask(range_scene, kind: str, seed: int) -> None:
    scene = range_scene(kind, seed)
    segmentation = segment_object(scene.intensity, scene.depth, scene.camera_matrix)
    assert iou(segmentation.mask, scene.mask) >= 0.95
    assert segmentation.height_m == pytest.approx(scene.body.height, abs=0.006)


def test_object_centre_is_the_footprint_centre(range_scene) -> None:
    scene = range_scene("box", 5)
    segmentation = segment_object(scene.intensity, scene.depth, scene.camera_matrix)
    centre = apply(scene.world_from_camera, segmentation.centre()[None])[0]
    assert centre == pytest.approx(scene.body.centre(), abs=0.004)


def test_curvature_separates_cylinders_from_boxes(range_scene) -> None:
    def low_curvature(kind: str, seed: int) -> float:
        scene = range_scene(kind, seed)
        segmentation = segment_object(scene.intensity, scene.depth, scene.camera_matrix)
        frame = segmentation.plane_frame()
        return curvature_features(top_surface((segmentation.points - frame[:3, 3]) @ frame[:3, :3]))[0]

    boxes = [low_curvature("box", seed) for seed in range(3)]
    cylinders = [low_curvature("cylinder", seed) for seed in range(3)]
    assert max(cylinders) < -15 and min(boxes) > -3


def test_plane_fit_is_reproducible_and_faces_the_camera(range_scene) -> None:
    scene = range_scene("box", 1)
    points, _ = depth_points(scene.depth, scene.camera_matrix)
    planes = [fit_table_plane(points, SegmentationParams()) for _ in range(3)]
    assert all(np.array_equal(p.normal, planes[0].normal) and p.offset == planes[0].offset for p in planes)
    table_normal = scene.world_from_camera[:3, :3].T @ [0.0, 0.0, 1.0]
    assert planes[0].normal @ table_normal == pytest.approx(1.0, abs=1e-4)
    assert planes[0].offset == pytest.approx(scene.world_from_camera[2, 3], abs=0.002)


def test_an_empty_table_is_a_segmentation_error(range_scene) -> None:
    scene = range_scene("box", 0)
    flat = scene.depth.copy()
    flat[scene.mask] = np.nan  # no range returns from the object: only the table is left
    with pytest.raises(SegmentationError, match="above the table"):
        segment_object(scene.intensity, flat, scene.camera_matrix)


def test_segmentation_rejects_unregistered_images(range_scene) -> None:
    scene = range_scene("box", 0)
    with pytest.raises(SegmentationError, match="registered"):
        segment_object(scene.intensity[:-1], scene.depth, scene.camera_matrix)


def test_transform_tree_chains_static_transforms() -> None:
    tree = TransformTree()
    a = rigid(quaternion_matrix((np.cos(0.3), 0.0, 0.0, np.sin(0.3))), (1.0, 2.0, 0.5))
    b = rigid(quaternion_matrix((np.cos(0.2), np.sin(0.2), 0.0, 0.0)), (-0.3, 0.1, 0.9))
    tree.add("world", "table", a)
    tree.add("world", "camera", b)
    assert tree.lookup("table", "camera") == pytest.approx(invert(a) @ b)
    assert tree.lookup("camera", "camera") == pytest.approx(np.eye(4))
