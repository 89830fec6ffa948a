"""Cameras: the range-noise model, and depth, intrinsics and optical frame agreeing with the scene."""

from __future__ import annotations

import numpy as np
import pytest

from recorder.scene import Stage
from recorder.sensors import Camera, CameraSpec, DepthNoise, depth_edges, look_at


def test_no_noise_is_the_identity_and_draws_nothing() -> None:
    depth = np.linspace(0.3, 2.0, 400, dtype=np.float32).reshape(20, 20)
    rng = np.random.default_rng(0)
    assert np.array_equal(DepthNoise().apply(depth, rng), depth)
    assert rng.random() == np.random.default_rng(0).random()


def test_noise_grows_with_the_square_of_distance() -> None:
    noise = DepthNoise(base=0.0005, quadratic=0.002)
    rng = np.random.default_rng(1)
    for z in (0.5, 2.0):
        depth = np.full((200, 200), z, dtype=np.float32)
        error = noise.apply(depth, rng) - depth
        assert np.std(error) == pytest.approx(0.0005 + 0.002 * z * z, rel=0.05)


def test_holes_only_along_depth_edges_and_beyond_range() -> None:
    depth = np.full((40, 40), 0.8, dtype=np.float32)
    depth[:, 20:] = 1.0
    depth[:5, :5] = 3.0
    noisy = DepthNoise(edge_jump=0.05, edge_width=2, edge_hole_probability=1.0, max_range=2.5).apply(
        depth, np.random.default_rng(2))
    holes = np.isnan(noisy)
    expected = depth_edges(depth, 0.05, 2) | (depth > 2.5)
    assert np.array_equal(holes, expected)
    assert holes[:, 18:22].all() and not holes[10:, :17].any() and not holes[10:, 23:].any()


def test_depth_edges_grow_with_width() -> None:
    depth = np.ones((9, 9), dtype=np.float32)
    depth[4, 4] = 2.0
    assert depth_edges(depth, 0.1, 1).sum() == 5
    assert depth_edges(depth, 0.1, 2).sum() == 13


def test_look_at_points_the_camera_at_its_target() -> None:
    for eye in ((1.0, 0.5, 1.2), (0.0, 0.0, 1.0)):
        pose = look_at(np.array(eye), np.zeros(3))
        matrix = pose.to_transformation_matrix()
        assert np.allclose(matrix[:3, 0], -np.array(eye) / np.linalg.norm(eye), atol=1e-6)
        assert np.isclose(np.linalg.det(matrix[:3, :3]), 1.0, atol=1e-6)


def test_depth_of_a_camera_looking_straight_down_is_its_height() -> None:
    stage = Stage()
    camera = Camera(stage, CameraSpec("down", "down_optical", 64, 48, fovx_deg=40.0, eye=(0.1, 0.0, 0.5),
                                      target=(0.1, 0.0, 0.0)))
    camera.capture()
    assert np.allclose(camera.depth(), 0.5, atol=1e-5)


def test_back_projected_table_pixels_lie_on_the_table() -> None:
    """CameraInfo's K (pixel centres at integers), the depth image and the optical pose agree."""
    stage = Stage()
    camera = Camera(stage, CameraSpec("oblique", "oblique_optical", 160, 120, fovx_deg=55.0,
                                      eye=(0.9, -0.3, 0.7), target=(0.1, 0.0, 0.0)))
    camera.capture()
    depth = camera.depth()
    on_table = (camera.segmentation() == stage.table.per_scene_id) & np.isfinite(depth)
    v, u = np.nonzero(on_table)
    info = camera.camera_info(1)
    k = np.asarray(info.k).reshape(3, 3)
    z = depth[v, u].astype(np.float64)
    points = np.stack([(u - k[0, 2]) / k[0, 0] * z, (v - k[1, 2]) / k[1, 1] * z, z])
    matrix = camera.optical_pose.to_transformation_matrix()
    world = matrix[:3, :3] @ points + matrix[:3, 3:4]
    assert np.abs(world[2] - stage.spec.table_height).max() < 1e-4  # half a pixel off would be ~4 mm
    assert (info.width, info.height) == (160, 120)
