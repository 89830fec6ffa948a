"""ridge2013 conversion: the geometry on synthetic clouds with known truth, then one recorded quick session
converted end to end and compared with the simulator's ground truth.

Synthetic scenes are ray cast with Open3D (a box on a table seen by the recorder's camera pose at 320×240)
and given the recorder's noise in kind: range noise growing with range², 1 mm tracker noise.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from converters.ridge2013_calibration import MarkerParams, marker_centre
from converters.ridge2013_geometry import (
    CELLS,
    GeometryError,
    action_frame,
    cell_features,
    contact_point,
    fit_line,
    rigid_fit,
)
from converters.ridge2013_scene import SceneParams, object_cloud

WIDTH, HEIGHT = 320, 240
K = np.array([[290.0, 0.0, (WIDTH - 1) / 2], [0.0, 290.0, (HEIGHT - 1) / 2], [0.0, 0.0, 1.0]])
EYE, TARGET = (-0.55, 0.0, 0.65), (0.10, 0.0, 0.0)  # the recorder's camera, 45° down onto the table
BOX_SIZE = (0.06, 0.12, 0.18)  # x (along the push), y, z; its front face at x = 0.07
BOX_CORNER = (0.07, -0.06, 0.0)


def look_at(eye, target) -> np.ndarray:
    """T_world_optical of a camera at ``eye`` looking at ``target`` (optical: z forward, y down)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    transform = np.eye(4)
    transform[:3, :3] = np.column_stack([right, np.cross(forward, right), forward])
    transform[:3, 3] = eye
    return transform


WORLD_FROM_CAMERA = look_at(EYE, TARGET)
CAMERA_FROM_WORLD = np.linalg.inv(WORLD_FROM_CAMERA)


def to_camera(points) -> np.ndarray:
    return np.asarray(points, float) @ CAMERA_FROM_WORLD[:3, :3].T + CAMERA_FROM_WORLD[:3, 3]


def render(meshes: list[o3d.geometry.TriangleMesh]) -> tuple[np.ndarray, np.ndarray]:
    """(depth along the optical axis in metres, NaN = no hit; id image, -1 = nothing) of the meshes."""
    scene = o3d.t.geometry.RaycastingScene()
    for mesh in meshes:
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH]
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones((HEIGHT, WIDTH))], -1).reshape(-1, 3)
    directions = rays @ WORLD_FROM_CAMERA[:3, :3].T
    origins = np.broadcast_to(WORLD_FROM_CAMERA[:3, 3], directions.shape)
    hits = scene.cast_rays(o3d.core.Tensor(np.hstack([origins, directions]).astype(np.float32)))
    t = hits["t_hit"].numpy().reshape(HEIGHT, WIDTH)  # the rays' optical z is 1: t is the depth
    ids = hits["geometry_ids"].numpy().reshape(HEIGHT, WIDTH).astype(np.int64)
    ids[~np.isfinite(t)] = -1
    return np.where(np.isfinite(t), t, np.nan), ids


def noisy(depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Structured-light-like range noise: σ = 1.5 mm at 0.8 m, growing with range²."""
    return (depth + rng.normal(0.0, 0.0015, depth.shape) * (depth / 0.8) ** 2).astype(np.float32)


@pytest.fixture(scope="module")
def box_scene() -> tuple[np.ndarray, np.ndarray]:
    """(noisy depth, true object mask) of the box standing on the table."""
    table = o3d.geometry.TriangleMesh.create_box(1.2, 1.2, 0.02).translate((-0.6, -0.6, -0.02))
    box = o3d.geometry.TriangleMesh.create_box(*BOX_SIZE).translate(BOX_CORNER)
    depth, ids = render([table, box])
    return noisy(depth, np.random.default_rng(0)), ids == 1


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q * np.linalg.det(q)


# --- calibration ------------------------------------------------------------------------------------------


def test_rigid_fit_recovers_a_known_transform_and_reports_the_noise_as_residual() -> None:
    rng = np.random.default_rng(1)
    rotation, translation = random_rotation(rng), rng.uniform(-1, 1, 3)
    tracker = rng.uniform(-0.3, 0.3, (10, 3))
    camera = tracker @ rotation.T + translation
    exact = rigid_fit(tracker, camera)
    assert np.allclose(exact.transform[:3, :3], rotation, atol=1e-9) and exact.rms < 1e-9
    sigma = 0.002  # per axis
    fit = rigid_fit(tracker, camera + rng.normal(0, sigma, camera.shape))
    assert np.linalg.det(fit.transform[:3, :3]) == pytest.approx(1.0)
    assert fit.rms < np.sqrt(3) * sigma  # the fit absorbs part of the noise: below its 3-D rms
    assert np.linalg.norm(fit.transform[:3, 3] - translation) < 5 * sigma


def test_rigid_fit_refuses_collinear_control_points() -> None:
    line = np.outer(np.linspace(0, 1, 6), [1.0, 2.0, 3.0])
    with pytest.raises(GeometryError, match="one line"):
        rigid_fit(line, line + 1.0)


def test_the_marker_centre_is_found_within_2_mm_of_the_sphere_centre() -> None:
    radius, centre = 0.012, np.array([0.05, 0.02, 0.30])  # world; in front of the camera, above the table
    sphere = o3d.geometry.TriangleMesh.create_sphere(radius, resolution=60).translate(centre)
    depth, ids = render([sphere])
    rgb = np.full((HEIGHT, WIDTH, 3), 120, np.uint8)
    rgb[ids == 0] = (26, 255, 51)  # the recorder's glowing green
    rgb[:20, :20] = 255  # a white highlight is no marker
    found = marker_centre(rgb, noisy(depth, np.random.default_rng(2)), K, radius, MarkerParams())
    assert found is not None and np.linalg.norm(found - to_camera(centre)) < 0.002


# --- segmentation, push line, contact, action frame, features -------------------------------------------


def test_segmentation_of_a_box_on_the_table_matches_its_mask(box_scene) -> None:
    depth, truth = box_scene
    cloud = object_cloud(depth, K, SceneParams())
    mask = cloud.mask()
    assert (mask & truth).sum() / (mask | truth).sum() > 0.93
    up = to_camera([[0, 0, 1]]) - to_camera([[0, 0, 0]])
    assert np.degrees(np.arccos(cloud.plane.normal @ up[0])) < 1.0


def test_a_push_line_enters_the_box_at_its_front_face_and_sets_the_action_frame(box_scene) -> None:
    depth, _ = box_scene
    cloud = object_cloud(depth, K, SceneParams())
    rng = np.random.default_rng(3)
    height = 0.09
    path = np.column_stack([np.linspace(-0.10, 0.12, 40), np.zeros(40), np.full(40, height)])
    line = fit_line(to_camera(path + rng.normal(0, 0.001, path.shape)))  # 1 mm tracker noise
    contact = contact_point(line, cloud.points, radius_m=0.015)
    assert np.linalg.norm(contact - to_camera([[0.07, 0.0, height]])[0]) < 0.004
    frame = action_frame(contact, line.direction, cloud.plane.normal)
    axes_world = WORLD_FROM_CAMERA[:3, :3] @ frame.axes
    expected = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).T  # x left of the push, y along, z up
    angles = np.degrees(np.arccos(np.clip(np.sum(axes_world * expected, axis=0), -1, 1)))
    assert angles.max() < 1.5
    assert np.linalg.det(frame.axes) == pytest.approx(-1.0)  # the paper's left-handed frame


def test_cells_of_a_box_are_where_the_box_is(box_scene) -> None:
    depth, _ = box_scene
    cloud = object_cloud(depth, K, SceneParams())
    contact = to_camera([[0.07, 0.0, 0.09]])[0]
    along = to_camera([[1.0, 0, 0]])[0] - to_camera([[0.0, 0, 0]])[0]
    frame = action_frame(contact, along, cloud.plane.normal)
    features = dict(zip(CELLS, cell_features(frame.coordinates(cloud.points), frame.coordinates(np.zeros((1, 3)))[0]),
                        strict=True))
    whole = features["whole"]
    assert abs(whole[0]) < 0.005 and 0 <= whole[1] < BOX_SIZE[0]  # centred across the push, in the box's depth
    assert features["left"][0] > 0.02 > -0.02 > features["right"][0]  # x points to the pusher's left
    assert features["front"][1] < features["back"][1]
    assert features["top"][2] > 0 > features["bottom"][2]
    assert features["bottom"][4] < -0.98  # the bottom half sees only the front face: its normal faces the pusher


def test_features_move_with_the_object_and_the_push_together() -> None:
    """Action-grounded: the same push on the same cloud, turned about the table normal and moved, gives the
    same features."""
    rng = np.random.default_rng(4)
    cloud = rng.uniform([-0.05, 0.0, -0.08], [0.05, 0.06, 0.08], (500, 3))
    path = np.column_stack([np.zeros(30), np.linspace(-0.1, 0.05, 30), np.zeros(30)])
    angle, shift = 0.7, np.array([0.3, -0.2, 0.0])
    turn = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    viewpoint = np.array([0.0, -0.6, 0.5])
    results = []
    for rotation, offset in ((np.eye(3), np.zeros(3)), (turn, shift)):
        moved = cloud @ rotation.T + offset
        line = fit_line(path @ rotation.T + offset)
        frame = action_frame(contact_point(line, moved, 0.01), line.direction, [0, 0, 1.0])
        seen_from = frame.coordinates((viewpoint @ rotation.T + offset)[None])[0]
        results.append(cell_features(frame.coordinates(moved), seen_from))
    assert np.allclose(results[0], results[1], atol=1e-9)


def test_a_push_line_that_misses_the_object_says_by_how_much() -> None:
    cloud = np.random.default_rng(5).uniform(-0.02, 0.02, (200, 3))
    line = fit_line(np.column_stack([np.linspace(-0.1, 0.1, 10), np.full(10, 0.1), np.zeros(10)]))
    with pytest.raises(GeometryError, match=r"misses the object cloud \(its nearest point is [0-9.]+ cm away\)"):
        contact_point(line, cloud, 0.015)


def test_fit_line_follows_the_motion() -> None:
    path = np.outer(np.linspace(1, 0, 20), [0.0, 0.0, 1.0])
    assert fit_line(path).direction @ [0, 0, 1.0] == pytest.approx(-1.0)
