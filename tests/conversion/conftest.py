"""Fixtures of the converter tests: synthetic sensor data with known truth, and one recorded quick session.

The synthetic scenes need no simulator: a small numpy ray caster renders a box or a lying cylinder on a
wood-textured table, seen by a range + intensity camera and by a colour video camera while a grey arm
pushes the object along the table's x axis. ``synthetic_trial`` writes such a push as a trial MCAP with
the ridge2009 topics, so the pipeline can be tested in well under a second per trial.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from afford_data import messages
from afford_data.writer import RecordingWriter

WIDTH, HEIGHT = 320, 240
EPOCH_NS = 1_700_000_000_000_000_000
FPS = 30


# --- geometry --------------------------------------------------------------------------------------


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


def camera_matrix(width: int = WIDTH, height: int = HEIGHT, focal: float = 0.9 * WIDTH) -> np.ndarray:
    return np.array([[focal, 0.0, (width - 1) / 2], [0.0, focal, (height - 1) / 2], [0.0, 0.0, 1.0]])


def quaternion_wxyz(rotation: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix (no special cases needed for the cameras used here)."""
    w = np.sqrt(max(0.0, 1.0 + np.trace(rotation))) / 2
    if w > 1e-6:
        return np.array([w, (rotation[2, 1] - rotation[1, 2]) / (4 * w), (rotation[0, 2] - rotation[2, 0]) / (4 * w),
                         (rotation[1, 0] - rotation[0, 1]) / (4 * w)])
    x = np.sqrt(max(0.0, 1.0 + rotation[0, 0] - rotation[1, 1] - rotation[2, 2])) / 2
    return np.array([(rotation[2, 1] - rotation[1, 2]) / (4 * x), x, (rotation[0, 1] + rotation[1, 0]) / (4 * x),
                     (rotation[0, 2] + rotation[2, 0]) / (4 * x)])


def _ray_box(origin, directions, low, high):
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (low - origin) / directions, (high - origin) / directions
    near_axes = np.minimum(t1, t2)
    near, far = np.nanmax(near_axes, axis=1), np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (far >= near) & (near > 0)
    axis = np.nanargmax(near_axes, axis=1)
    normals = np.zeros_like(directions)
    rows = np.arange(len(axis))
    normals[rows, axis] = -np.sign(directions[rows, axis])
    return np.where(hit, near, np.inf), normals


def _ray_cylinder_y(origin, directions, radius, length):
    """A cylinder of the object frame's y axis, centred at the origin (side and caps)."""
    ox, oz = origin[0], origin[2]
    dx, dz = directions[:, 0], directions[:, 2]
    a, b, c = dx * dx + dz * dz, 2 * (ox * dx + oz * dz), ox * ox + oz * oz - radius * radius
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t_side = (-b - np.sqrt(disc)) / (2 * a)
    points = origin + t_side[:, None] * directions
    side = (disc >= 0) & (t_side > 0) & (np.abs(points[:, 1]) <= length / 2)
    t = np.where(side, t_side, np.inf)
    normals = np.zeros_like(directions)
    normals[:, 0], normals[:, 2] = points[:, 0] / radius, points[:, 2] / radius
    for sign in (-1.0, 1.0):
        with np.errstate(divide="ignore", invalid="ignore"):
            t_cap = (sign * length / 2 - origin[1]) / directions[:, 1]
        p = origin + t_cap[:, None] * directions
        closer = (t_cap > 0) & (p[:, 0] ** 2 + p[:, 2] ** 2 <= radius**2) & (t_cap < t)
        t = np.where(closer, t_cap, t)
        normals[closer] = [0.0, sign, 0.0]
    return t, normals


@dataclass
class Body:
    """A box (size x, y, z) or a cylinder lying along y (radius, length), resting on the table."""

    kind: str
    size: tuple[float, ...]
    colour: tuple[float, float, float]
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    roll_angle: float = 0.0
    lift: float = 0.0

    @property
    def height(self) -> float:
        return self.size[2] if self.kind == "box" else 2 * self.size[0]

    @property
    def half_length_x(self) -> float:
        return self.size[0] / 2 if self.kind == "box" else self.size[0]

    def centre(self) -> np.ndarray:
        return np.array([self.x, self.y, self.lift + self.height / 2])

    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def cast(self, origin, directions):
        rotation = self.rotation()
        local_origin = rotation.T @ (origin - self.centre())
        local = directions @ rotation
        if self.kind == "box":
            half = np.array(self.size) / 2
            t, normals = _ray_box(local_origin, local, -half, half)
        else:
            t, normals = _ray_cylinder_y(local_origin, local, *self.size)
        points = local_origin + np.where(np.isfinite(t), t, 0.0)[:, None] * local
        return t, normals @ rotation.T, points

    def albedo(self, local_points: np.ndarray) -> np.ndarray:
        """Colour with a label band (and, on cylinders, a stripe that turns as the object rolls)."""
        colour = np.tile(np.asarray(self.colour), (len(local_points), 1))
        band = np.abs(local_points[:, 1]) < 0.15 * self.size[1]
        colour[band] = [0.9, 0.85, 0.2]
        if self.kind == "cylinder":
            angle = np.arctan2(local_points[:, 2], local_points[:, 0]) + self.roll_angle
            colour[np.cos(angle) > 0.8] = [0.95, 0.95, 0.95]
        return colour


class Renderer:
    """Ray casts bodies on the textured table z = 0 for one camera; the table is cast once, bodies only in
    their projected bounding boxes."""

    def __init__(self, world_from_camera: np.ndarray, K: np.ndarray, width: int = WIDTH, height: int = HEIGHT):
        self.pose, self.K, self.shape = world_from_camera, K, (height, width)
        v, u = np.mgrid[0:height, 0:width]
        rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones((height, width))], -1)
        self.directions = rays.reshape(-1, 3) @ world_from_camera[:3, :3].T
        self.origin = world_from_camera[:3, 3]
        t = -self.origin[2] / self.directions[:, 2]
        t[t <= 0] = np.inf
        self.table_t = t
        points = self.origin + np.where(np.isfinite(t), t, 0.0)[:, None] * self.directions
        grain = 0.5 + 0.3 * np.sin(points[:, 0] * 80 + 5 * np.sin(points[:, 1] * 20))
        self.table_colour = np.stack([0.55 + 0.25 * grain, 0.38 + 0.2 * grain, 0.22 + 0.12 * grain], -1)

    def _footprint(self, body: Body) -> np.ndarray:
        """Flat indices of the pixels whose rays may hit ``body``."""
        reach = 0.5 * np.linalg.norm([2 * body.half_length_x, body.size[1], body.height])  # bounding sphere
        corners = body.centre() + np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * reach
        camera = (corners - self.origin) @ self.pose[:3, :3]
        pixels = camera[:, :2] / camera[:, 2:3] * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]]
        (u0, v0), (u1, v1) = np.floor(pixels.min(axis=0)).astype(int), np.ceil(pixels.max(axis=0)).astype(int)
        height, width = self.shape
        u0, u1, v0, v1 = max(u0, 0), min(u1, width - 1), max(v0, 0), min(v1, height - 1)
        if u0 > u1 or v0 > v1:
            return np.zeros(0, dtype=int)
        rows, cols = np.mgrid[v0:v1 + 1, u0:u1 + 1]
        return (rows * width + cols).ravel()

    def render(self, bodies: list[Body], rng: np.random.Generator):
        """(depth m, rgb float 0..1, id image: -1 table, i body i)."""
        t = self.table_t.copy()
        ids = np.full(len(t), -1)
        normals = np.tile([0.0, 0.0, 1.0], (len(t), 1))
        colour = self.table_colour.copy()
        for index, body in enumerate(bodies):
            where = self._footprint(body)
            t_body, n_body, p_body = body.cast(self.origin, self.directions[where])
            closer = t_body < t[where]
            hit = where[closer]
            t[hit], ids[hit], normals[hit] = t_body[closer], index, n_body[closer]
            colour[hit] = body.albedo(p_body[closer])
        light = np.array([0.3, -0.4, 1.0]) / np.linalg.norm([0.3, -0.4, 1.0])
        shade = 0.35 + 0.65 * np.clip(normals @ light, 0.0, 1.0)
        rgb = np.clip(colour * shade[:, None] + rng.normal(0, 0.01, colour.shape), 0, 1)
        depth = t * (self.directions @ self.pose[:3, 2])
        height, width = self.shape
        return depth.reshape(height, width), rgb.reshape(height, width, 3), ids.reshape(height, width)


# --- range scene and video --------------------------------------------------------------------------

STEREO_EYE, STEREO_TARGET = (0.30, -0.28, 0.70), (0.0, 0.0, 0.0)
COLOUR_EYE, COLOUR_TARGET = (0.10, -0.55, 0.62), (0.10, 0.0, 0.0)


@dataclass(frozen=True)
class RangeScene:
    intensity: np.ndarray
    depth: np.ndarray
    camera_matrix: np.ndarray
    world_from_camera: np.ndarray
    mask: np.ndarray
    body: Body


def random_body(kind: str, rng: np.random.Generator) -> Body:
    colour = tuple(rng.uniform(0.1, 0.9, 3))
    if kind == "box":
        size = (rng.uniform(0.07, 0.16), rng.uniform(0.10, 0.22), rng.uniform(0.025, 0.08))
    elif kind == "cylinder":
        size = (rng.uniform(0.03, 0.045), rng.uniform(0.11, 0.2))
    else:
        raise ValueError(kind)
    return Body(kind, size, colour, x=rng.uniform(-0.015, 0.015), y=rng.uniform(-0.015, 0.015),
                yaw=rng.uniform(-0.2, 0.2))


def stereo_capture(body: Body, rng: np.random.Generator) -> RangeScene:
    K = camera_matrix()
    pose = look_at(STEREO_EYE, STEREO_TARGET)
    depth, rgb, ids = Renderer(pose, K).render([body], rng)
    noisy = depth + rng.normal(0, 0.0015, depth.shape) * (depth / 0.8) ** 2
    noisy[rng.random(depth.shape) < 0.02] = np.nan
    intensity = np.clip(rgb.mean(axis=2) * 255 + rng.normal(0, 2, depth.shape), 0, 255).astype(np.uint8)
    return RangeScene(intensity, noisy.astype(np.float32), K, pose, ids == 0, body)


def push_positions(frames: int, still: int, rolling: bool) -> np.ndarray:
    """The object's x displacement per frame: at rest, pushed at 0.12 m/s for 0.5 s, then rolling on or
    stopping."""
    x, speed, positions = 0.0, 0.0, []
    for index in range(frames):
        if still <= index < still + 15:
            speed = 0.12 / FPS
        elif index >= still + 15:
            speed *= 0.97 if rolling else 0.5
        x += speed
        positions.append(x)
    return np.array(positions)


@dataclass(frozen=True)
class EllipseVideo:
    frames: list[np.ndarray]
    centres: np.ndarray
    axes: tuple[float, float]


def make_ellipse_video(seed: int = 0, frames: int = 60, still: int = 10, rolling: bool = True) -> EllipseVideo:
    """A blue ellipse on a wood-like texture, at rest, then pushed down the image by a grey bar and either
    rolling on (a stripe pattern turning on it) or stopping soon."""
    import cv2

    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH]
    grain = np.sin(u * 0.35 + 3 * np.sin(v * 0.05)) * 25
    background = np.clip(np.stack([150 + grain, 115 + 0.8 * grain, 80 + 0.5 * grain], -1), 0, 255)
    axes, centre = (22.0, 14.0), np.array([WIDTH * 0.5, HEIGHT * 0.3])
    speed = np.array([0.0, 2.2 if rolling else 1.4])
    images, centres = [], []
    for index in range(frames):
        if index >= still:
            centre = centre + speed * (0.985 if rolling else 0.9) ** (index - still)
        image = background.copy()
        colour = np.array([40.0, 90.0, 210.0])
        inside = np.zeros((HEIGHT, WIDTH), np.uint8)
        cv2.ellipse(inside, (round(centre[0]), round(centre[1])), (round(axes[0]), round(axes[1])), 0, 0, 360, 1, -1)
        turn = index * 2 if rolling and index >= still else 0
        stripes = ((v + turn) // 5 % 2)[..., None] * 0.25 + 0.75
        image = np.where(inside[..., None] > 0, colour * stripes, image)
        tip = centre[1] - axes[1] - 2 if index >= still else centre[1] - axes[1] - 40 + 38 * index / still
        cv2.rectangle(image, (round(centre[0]) - 10, 0), (round(centre[0]) + 10, round(tip)), (128, 128, 128), -1)
        images.append(np.clip(image + rng.normal(0, 3, image.shape), 0, 255).astype(np.uint8))
        centres.append(centre.copy())
    return EllipseVideo(images, np.array(centres), axes)


# --- synthetic trial MCAP ---------------------------------------------------------------------------


@dataclass
class SyntheticTruth:
    kind: str
    body: Body
    stereo_mask: np.ndarray
    centres_px: list[tuple[float, float]] = field(default_factory=list)
    final_xy: tuple[float, float] = (0.0, 0.0)


def write_synthetic_trial(path: Path, kind: str, *, seed: int = 0, trial_index: int = 0,
                          session: str = "synthetic", frames: int = 45, still: int = 10,
                          groundtruth: bool = True, protocol: str = "ridge2009") -> SyntheticTruth:
    """Write one ridge2009-like trial MCAP of a synthetic push; return its truth."""
    rng = np.random.default_rng(seed)
    body = random_body(kind, rng)
    object_id = "synthetic_can" if kind == "cylinder" else "synthetic_box"
    capture = stereo_capture(body, rng)
    K_colour = camera_matrix()
    colour_pose = look_at(COLOUR_EYE, COLOUR_TARGET)
    video_renderer = Renderer(colour_pose, K_colour)
    t0 = EPOCH_NS + trial_index * 10 * messages.NANOSECONDS
    truth = SyntheticTruth(kind, body, capture.mask)
    event = {"protocol": protocol, "session": session, "trial_index": trial_index, "object_id": object_id,
             "action": "push", "seed": seed,
             "parameters_json": json.dumps({"push_index": trial_index, "affordance":
                                            "roll" if kind == "cylinder" else "slide"})}
    transforms = [messages.transform_stamped(t0, "world", "table", (0, 0, 0), (1, 0, 0, 0))]
    for name, pose in (("stereo_optical", capture.world_from_camera), ("camera_color_optical", colour_pose)):
        transforms.append(messages.transform_stamped(t0, "world", name, pose[:3, 3], quaternion_wxyz(pose[:3, :3])))
    displacement = push_positions(frames, still, kind == "cylinder")
    start_x = body.x
    with RecordingWriter(path, fsync=False) as writer:
        writer.write("/tf_static", messages.tf_message(transforms), t0)
        writer.write("/afford/trial", messages.trial_event(t0, phase="trial_start", **event), t0)
        capture_ns = t0 + 10_000_000
        writer.write("/afford/trial", messages.trial_event(capture_ns, phase="pre_capture", **event), capture_ns)
        writer.write("/stereo/left/image_raw",
                     messages.image_from_array(capture.intensity, "mono8", capture_ns, "stereo_optical"), capture_ns)
        writer.write("/stereo/depth/image_raw",
                     messages.image_from_array(messages.metres_to_depth_mm(capture.depth), "16UC1", capture_ns,
                                               "stereo_optical"), capture_ns)
        writer.write("/stereo/left/camera_info",
                     messages.camera_info(capture_ns, "stereo_optical", WIDTH, HEIGHT, capture.camera_matrix[0, 0],
                                          capture.camera_matrix[1, 1], capture.camera_matrix[0, 2],
                                          capture.camera_matrix[1, 2]), capture_ns)
        if groundtruth:
            mask = (capture.mask * 255).astype(np.uint8)
            writer.write("/groundtruth/stereo/mask",
                         messages.image_from_array(mask, "mono8", capture_ns, "stereo_optical"), capture_ns)
        video_start = capture_ns + 20_000_000
        for index in range(frames):
            stamp_ns = video_start + index * messages.NANOSECONDS // FPS
            if index == still:
                writer.write("/afford/trial", messages.trial_event(stamp_ns, phase="action_start", **event),
                             stamp_ns)
            body.x = start_x + displacement[index]
            if kind == "cylinder":
                body.roll_angle = displacement[index] / body.size[0]
            contact = start_x + displacement[min(index, still + 14)] - body.half_length_x - 0.015
            arm_x = start_x - body.half_length_x - 0.2 + 0.185 * index / still if index < still else contact
            arm = Body("box", (0.03, 0.04, 0.3), (0.5, 0.5, 0.52), x=arm_x, y=body.y, lift=0.01)
            _, rgb, ids = video_renderer.render([body, arm], rng)
            image = (rgb * 255).astype(np.uint8)
            writer.write("/camera/color/image_raw", messages.image_from_array(image, "rgb8", stamp_ns,
                                                                              "camera_color_optical"), stamp_ns)
            writer.write("/camera/color/camera_info",
                         messages.camera_info(stamp_ns, "camera_color_optical", WIDTH, HEIGHT, K_colour[0, 0],
                                              K_colour[1, 1], K_colour[0, 2], K_colour[1, 2]), stamp_ns)
            rows, cols = np.nonzero(ids == 0)
            truth.centres_px.append((float(cols.mean()), float(rows.mean())))
            if groundtruth:
                writer.write("/groundtruth/camera/color/mask",
                             messages.image_from_array(((ids == 0) * 255).astype(np.uint8), "mono8", stamp_ns,
                                                       "camera_color_optical"), stamp_ns)
        truth.final_xy = (body.x, body.y)
        end_ns = video_start + frames * messages.NANOSECONDS // FPS
        for phase, offset in (("action_end", 0), ("post_capture", 1), ("trial_end", 2)):
            writer.write("/afford/trial", messages.trial_event(end_ns + offset, phase=phase, **event), end_ns + offset)
    return truth


@pytest.fixture(scope="session")
def synthetic_session(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[SyntheticTruth]]:
    """A directory of four synthetic trials (two boxes, two cylinders) and their truth."""
    directory = tmp_path_factory.mktemp("synthetic") / "session"
    directory.mkdir()
    truths = [write_synthetic_trial(directory / f"trial-{index:05d}.mcap", kind, seed=index, trial_index=index,
                                    frames=30, still=8)
              for index, kind in enumerate(["box", "cylinder", "box", "cylinder"])]
    return directory, truths


@pytest.fixture(scope="session")
def synthetic_trial():
    """``write_synthetic_trial(path, kind, seed=..., trial_index=..., ...)`` → SyntheticTruth."""
    return write_synthetic_trial


@pytest.fixture(scope="session")
def range_scene():
    """``range_scene(kind, seed)`` → RangeScene: a stereo-like capture of a ``box`` or ``cylinder``."""
    return lambda kind, seed=0: stereo_capture(random_body(kind, np.random.default_rng(seed)),
                                               np.random.default_rng(seed + 1000))


# --- a recorded quick session (SAPIEN), shared by the ground-truth tests ------------------------------


@dataclass(frozen=True)
class RecordedTruth:
    """What ``/groundtruth/…`` says about one trial."""

    stereo_mask: np.ndarray
    centres_px: dict[int, tuple[float, float]]
    """Centroid of the object's mask per video frame time."""
    final_xy: np.ndarray
    """The object's last position in the table frame."""


def recorded_truth(bag) -> RecordedTruth:
    from converters.perception.geometry import TransformTree, pose_matrix

    tree = TransformTree()
    for _, _, message in bag.messages(["/tf_static"]):
        tree.add_message(message)
    stereo_mask = next(bag.images("/groundtruth/stereo/mask"))[1] > 0
    centres = {}
    for time_ns, mask in bag.images("/groundtruth/camera/color/mask"):
        rows, cols = np.nonzero(mask)
        centres[time_ns] = (float(cols.mean()), float(rows.mean())) if len(rows) else (np.nan, np.nan)
    *_, (_, _, last) = bag.messages(["/groundtruth/objects"])
    final = (tree.lookup("table", "world") @ pose_matrix(last.pose))[:2, 3]
    return RecordedTruth(stereo_mask, centres, final)


@pytest.fixture(scope="session")
def quick_session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One quick ridge2009 session (all eight objects, one push each) recorded in the simulator, on the clean rig:
    these tests pin the converter's accuracy against the ground truth there (with --variability paper's image
    noise and light the tracker's median error on the book grew from under 5 px to 8 px, docs/variability.md)."""
    recorder = pytest.importorskip("recorder.ridge2009")
    return recorder.record_session(tmp_path_factory.mktemp("ridge2009") / "quick", quick=True, seed=0,
                                   variability="none")


@pytest.fixture(scope="session")
def quick_results(quick_session: Path) -> list[tuple[Path, object, RecordedTruth]]:
    """(trial file, TrialAnalysis, RecordedTruth) of every trial of the quick session."""
    from afford_data.reader import open_bag
    from converters import ridge2009
    from converters.pipeline import trial_windows

    results = []
    for path in sorted(quick_session.glob("trial-*.mcap")):
        with open_bag(path) as bag:
            (window,) = trial_windows(bag)
            results.append((path, ridge2009.analyse_trial(bag, window), recorded_truth(bag)))
    return results


@pytest.fixture(scope="session")
def ellipse_video():
    """``ellipse_video(seed=0, frames=60, still=10, rolling=True)`` → EllipseVideo."""
    return make_ellipse_video


def copy_recording(sources: list[Path], target: Path, *, drop: tuple[str, ...] = (),
                   rename: dict[str, str] | None = None) -> Path:
    """Copy the messages of one or more recordings into one MCAP, leaving out ``drop`` and renaming topics."""
    from afford_data.reader import open_bag

    rename = rename or {}
    with RecordingWriter(target, fsync=False) as writer:
        for source in sources:
            with open_bag(source) as bag:
                topics = [t for t in bag.topics if t not in drop]
                for topic, log_time, message in bag.messages(topics):
                    writer.write(rename.get(topic, topic), message, log_time)
    return target


@pytest.fixture(scope="session")
def copy_bag():
    """``copy_bag(sources, target, drop=(), rename={})`` → target: messages copied into one MCAP."""
    return copy_recording
