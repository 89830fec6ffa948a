"""ridge2013 conversion: the geometry on synthetic clouds with known truth, then one recorded quick session
converted end to end and compared with the simulator's ground truth.

Synthetic scenes are ray cast with Open3D (a box on a table seen by the recorder's camera pose at 320×240)
and given the recorder's noise in kind: range noise growing with range², 1 mm tracker noise.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from afford_data.cli import main
from afford_data.reader import open_bag
from afford_data.schemas import RIDGE2013
from afford_data.tables import read_table
from converters import ridge2013
from converters.perception.geometry import TransformTree, quaternion_matrix, rigid
from converters.pipeline import trial_windows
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


def test_the_contact_on_a_face_met_obliquely_is_where_the_line_crosses_it() -> None:
    """A face at 70° to the push, and the top face the tube grazes farther on: the crossing, not the
    front-most point within the tube (which is 15 mm × tan 70° ≈ 4 cm short) nor a point of the top."""
    rng = np.random.default_rng(6)
    slope = np.tan(np.radians(70.0))
    across, up = rng.uniform(-0.03, 0.03, 4000), rng.uniform(-0.04, 0.008, 4000)
    face = np.column_stack([across, 0.05 + slope * across, up])  # t = y along the push (0, 1, 0)
    top = np.column_stack([rng.uniform(-0.03, 0.03, 2000), rng.uniform(0.0, 0.2, 2000), np.full(2000, 0.008)])
    cloud = np.concatenate([face, top[top[:, 1] > 0.05 + slope * top[:, 0]]])
    cloud += rng.normal(0, 0.001, cloud.shape)
    line = fit_line(np.column_stack([np.zeros(20), np.linspace(-0.1, 0.1, 20), np.zeros(20)]))
    assert np.linalg.norm(contact_point(line, cloud, radius_m=0.015) - [0.0, 0.05, 0.0]) < 0.003


# --- a recorded quick session, end to end -----------------------------------------------------------------
#
# Bounds from the recorder's noise model (recorder/assets/variability/ridge2013.yaml): depth σ = 0.0016·z²
# (≈ 1 mm at the 0.8 m of the workspace) in disparity steps of 1/8 px (≈ 2 mm), holes at depth edges; the
# tracker 1.5 mm per axis per sample (30 samples a control point); the hand's sway 3 mm across and 1.5 mm
# up (σ, clipped at 1 and 0.5 cm) about the planned line whose contact and direction are the truth.

CALIBRATION_RMS_M = 0.002  # the marker centre: ≈ 0.3 mm of averaged noise plus up to a disparity step of bias
CALIBRATION_ROTATION_DEG, CALIBRATION_TRANSLATION_M = 0.5, 0.003
CONTACT_M = 0.01  # the fitted line sways a few mm off the planned one; an oblique face turns that into more along it
TABLE_NORMAL_DEG = 0.5  # thousands of table points
PUSH_DIRECTION_DEG = 3.0  # a sway of ≤ 1 cm over a 10–20 cm push tilts the fitted line by a few degrees at most
MASK_IOU = 0.85  # edge holes cost a ring of pixels round a 40–60 px silhouette at 320×240


def transform_matrix(stamped) -> np.ndarray:
    t, q = stamped.transform.translation, stamped.transform.rotation
    return rigid(quaternion_matrix((q.w, q.x, q.y, q.z)), (t.x, t.y, t.z))


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0))))


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One quick ridge2013 session (every object pushed once, 320×240) and its calibration."""
    recorder = pytest.importorskip("recorder.ridge2013")
    return recorder.record_session(tmp_path_factory.mktemp("ridge2013") / "quick", quick=True, seed=0)


@pytest.fixture(scope="module")
def calibrated(session: Path):
    (calibration,) = ridge2013.calibrate_inputs([session], None).values()
    return calibration


@pytest.fixture(scope="module")
def analyses(session: Path, calibrated) -> list[dict]:
    """Per trial: the converter's analysis and the simulator's truth."""
    results = []
    for path in sorted(session.glob("trial-*.mcap")):
        with open_bag(path) as bag:
            (window,) = trial_windows(bag)
            tree = TransformTree()
            for _, _, message in bag.messages(["/tf_static"]):
                tree.add_message(message)
            camera_from_table = tree.lookup("camera_color_optical_frame", "table")
            (_, _, contact), *_ = bag.messages(["/groundtruth/contact"])
            parameters: dict = {}
            for _, _, event in bag.messages(["/afford/trial"]):
                parameters.update(json.loads(event.parameters_json))
            results.append({
                "name": path.name, "analysis": ridge2013.analyse_trial(bag, window, calibrated),
                "contact": np.array([contact.point.x, contact.point.y, contact.point.z]),
                "up": camera_from_table[:3, 2],
                "push": camera_from_table[:3, :3] @ np.array(parameters["push"]["direction"]),
                "masks": [mask > 0 for _, mask in bag.images("/groundtruth/mask")],
            })
    return results


def test_the_calibration_recovers_the_true_tracker_to_camera_transform(session: Path, calibrated) -> None:
    with open_bag(session / "calibration.mcap") as bag:
        (_, _, stamped), *_ = bag.messages(["/groundtruth/tracker_to_camera"])
    truth = transform_matrix(stamped)
    rotation_error = np.degrees(np.arccos(np.clip((np.trace(truth[:3, :3].T @ calibrated.transform[:3, :3]) - 1) / 2,
                                                  -1.0, 1.0)))
    assert not calibrated.skipped and len(calibrated.residuals) >= 8
    assert calibrated.rms_m < CALIBRATION_RMS_M
    assert rotation_error < CALIBRATION_ROTATION_DEG
    assert np.linalg.norm(truth[:3, 3] - calibrated.transform[:3, 3]) < CALIBRATION_TRANSLATION_M


def test_contact_points_lie_near_the_true_contact(analyses) -> None:
    errors = {trial["name"]: float(np.linalg.norm(trial["analysis"].contact - trial["contact"])) for trial in analyses}
    assert max(errors.values()) < CONTACT_M, errors


def test_the_action_frame_axes_follow_the_table_and_the_planned_push(analyses) -> None:
    for trial in analyses:
        axes = trial["analysis"].frame.axes
        assert angle_deg(axes[:, 2], trial["up"]) < TABLE_NORMAL_DEG, trial["name"]
        assert angle_deg(axes[:, 1], trial["push"]) < PUSH_DIRECTION_DEG, trial["name"]
        assert angle_deg(axes[:, 0], np.cross(trial["up"], trial["push"])) < PUSH_DIRECTION_DEG, trial["name"]


def test_the_object_clouds_cover_the_true_masks(analyses) -> None:
    for trial in analyses:
        for cloud, truth in zip((trial["analysis"].before, trial["analysis"].after), trial["masks"], strict=True):
            mask = cloud.mask()
            assert (mask & truth).sum() / (mask | truth).sum() > MASK_IOU, trial["name"]


def test_a_session_converts_into_a_table_that_passes_doctor(session: Path, tmp_path: Path) -> None:
    out = tmp_path / "t.parquet"
    assert main(["convert", str(session), "--protocol", "ridge2013", "--out", str(out)]) == 0
    assert main(["doctor", str(out)]) == 0
    table = read_table(out)
    rows = table.table.to_pylist()
    assert len(rows) == len(list(session.glob("trial-*.mcap")))  # the calibration is no trial
    assert {row["affordance"] for row in rows} <= {"left_rotation", "right_rotation", "forward_translation",
                                                   "forward_topple"}
    assert all(np.isfinite(row[column]) for row in rows for view in RIDGE2013.views
               for column in RIDGE2013.view_columns(view))
    (recorded,) = table.schema_meta["provenance"]["converter"]["params"]["calibrations"]
    assert recorded["source"] == f"{session.name}/calibration.mcap" and recorded["residual_rms_m"] < CALIBRATION_RMS_M


def test_a_calibration_bag_given_by_name_is_read_as_the_calibration_not_a_trial(
        session: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "t.parquet"
    assert main(["convert", str(session / "calibration.mcap"), str(session / "trial-00000.mcap"),
                 "--protocol", "ridge2013", "--out", str(out)]) == 0  # no "failed: calibration.mcap"
    assert len(read_table(out)) == 1
    capsys.readouterr()
    assert main(["convert", str(session / "calibration.mcap"), "--protocol", "ridge2013",
                 "--out", str(tmp_path / "alone.parquet")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [f"afford: error: {session / 'calibration.mcap'} holds no trials (it is read beside them, as "
                   "calibration.mcap); give the trials or their session directory"]
    assert not (tmp_path / "alone.parquet").exists()


def test_trials_without_their_calibration_are_one_error_line(session: Path, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture) -> None:
    lonely = tmp_path / "lonely"
    lonely.mkdir()
    shutil.copy(session / "trial-00000.mcap", lonely)
    out = tmp_path / "t.parquet"
    assert main(["convert", str(lonely), "--protocol", "ridge2013", "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"afford: error: {lonely}: no calibration bag (calibration.mcap or ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lonely"]  # nothing written


def test_a_calibration_lacking_the_colour_images_is_one_error_line(session: Path, tmp_path: Path, copy_bag,
                                                                   capsys: pytest.CaptureFixture) -> None:
    broken = tmp_path / "broken"
    broken.mkdir()
    shutil.copy(session / "trial-00000.mcap", broken)
    copy_bag([session / "calibration.mcap"], broken / "calibration.mcap", drop=("/camera/color/image_raw",))
    assert main(["convert", str(broken), "--protocol", "ridge2013", "--out", str(tmp_path / "t.parquet")]) == 2
    assert capsys.readouterr().err == ("afford: error: calibration broken/calibration.mcap: missing topic "
                                       "/camera/color/image_raw\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken"]


def test_a_trial_missing_a_topic_is_one_error_line_naming_it(session: Path, tmp_path: Path, copy_bag,
                                                             capsys: pytest.CaptureFixture) -> None:
    broken = tmp_path / "broken"
    broken.mkdir()
    shutil.copy(session / "calibration.mcap", broken)
    copy_bag([session / "trial-00000.mcap"], broken / "trial-00000.mcap", drop=("/tracker/pose",))
    out = tmp_path / "t.parquet"
    assert main(["convert", str(broken), "--protocol", "ridge2013", "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("afford: error: no trial converted (1 failed); "
                                               "broken/trial-00000.mcap: missing required topic /tracker/pose")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken"]  # nothing written


def test_a_robot_bag_with_other_topic_names_converts_through_a_topic_map(session: Path, tmp_path: Path, copy_bag,
                                                                          analyses) -> None:
    names = {"/afford/trial": "/trial_events", "/camera/depth/image_raw": "/kinect/depth_registered/image_raw",
             "/camera/color/image_raw": "/kinect/rgb/image_raw", "/camera/color/camera_info": "/kinect/rgb/camera_info",
             "/tracker/pose": "/patriot/sensor1/pose"}
    robot = tmp_path / "robot"
    robot.mkdir()
    for name in ("calibration.mcap", "trial-00000.mcap"):
        copy_bag([session / name], robot / name, rename=names, drop=tuple(ridge2013.GROUNDTRUTH_TOPICS))
    topic_map = tmp_path / "map.yaml"
    topic_map.write_text("version: 1\ntopics:\n" + "".join(f"  {raw}: {ours}\n" for ours, raw in names.items()))
    out = tmp_path / "robot.parquet"
    assert ridge2013.convert([robot], out, topic_map=topic_map).ok
    (row,) = read_table(out).table.to_pylist()
    columns = [column for view in RIDGE2013.views for column in RIDGE2013.view_columns(view)]
    assert {c: row[c] for c in columns} == {c: analyses[0]["analysis"].row[c] for c in columns}  # depth is lossless
