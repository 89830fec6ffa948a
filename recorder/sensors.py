"""Cameras on the stage: colour or intensity images, range images with a configurable noise model, ground
truth (per-pixel object masks, noise-free depth) and the messages that describe them.

Depth is the z coordinate in the camera's optical frame (ROS: x right, y down, z forward), from SAPIEN's
Position buffer; ``CameraInfo`` follows the ROS convention that pixel centres sit at integer coordinates.

Pictures are read back from the renderer once per capture and only when asked for, in the formats the
messages need: colour as 8-bit RGBA straight from the renderer (the same bytes as rounding its float colour,
without the conversion), and on the minimal shader position and segmentation as one 16-bit picture.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import cv2
import numpy as np
import sapien

from afford_data import messages
from recorder.scene import Stage, shader_dir

# The optical frame's axes expressed in SAPIEN's camera frame (x forward, y left, z up).
_OPTICAL_IN_CAMERA = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
# SAPIEN's picture formats, process-wide: 8-bit colour (rounded as ``round(clip(c) * 255)`` does), and the
# minimal shader's millimetre positions and entity ids in 16 bits (the far plane is 6 m, ids are small).
PICTURE_FORMATS = {"Color": "r8g8b8a8unorm", "PositionSegmentation": "r16g16b16a16sint"}


@dataclass(frozen=True)
class CameraSpec:
    """A pinhole camera at ``eye`` looking at ``target`` (table frame, metres); ``mode`` is what
    :meth:`Camera.image` returns: ``rgb8`` colour or ``mono8`` intensity."""

    name: str
    frame_id: str
    width: int
    height: int
    fovx_deg: float
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    mode: Literal["rgb8", "mono8"] = "rgb8"
    near: float = 0.05
    far: float = 6.0
    depth: bool = True
    """Whether the camera measures depth: it then renders with the stage preset's ``depth_shader``, otherwise
    with its ``colour_shader``."""


@dataclass(frozen=True)
class DepthNoise:
    """Range noise: Gaussian with ``sigma = base + quadratic·z²`` (metres), holes (no return) where the depth
    jumps by more than ``edge_jump`` within ``edge_width`` pixels, dropped with ``edge_hole_probability``,
    and no return beyond ``max_range``. The default is no noise at all."""

    base: float = 0.0
    quadratic: float = 0.0
    edge_jump: float = 0.01
    edge_width: int = 1
    edge_hole_probability: float = 0.0
    max_range: float = float("inf")

    @property
    def enabled(self) -> bool:
        """Whether this model changes any pixel."""
        return bool(self.base or self.quadratic or self.edge_hole_probability or np.isfinite(self.max_range))

    def apply(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A noisy copy of ``depth`` (metres, NaN = no return); consumes ``rng`` only when enabled."""
        if not self.enabled:
            return depth.copy()
        valid = np.isfinite(depth)
        sigma = self.base + self.quadratic * np.square(np.where(valid, depth, 0.0))
        noisy = (depth + rng.standard_normal(depth.shape) * sigma).astype(np.float32)
        holes = ~valid | (noisy > self.max_range)
        if self.edge_hole_probability > 0:
            edges = depth_edges(depth, self.edge_jump, self.edge_width)
            holes |= edges & (rng.random(depth.shape) < self.edge_hole_probability)
        noisy[holes] = np.nan
        return noisy


def depth_edges(depth: np.ndarray, jump: float, width: int) -> np.ndarray:
    """Pixels within ``width`` pixels of a 4-neighbour whose depth differs by more than ``jump`` (a pixel
    without return counts as infinitely far)."""
    filled = np.where(np.isfinite(depth), depth, np.inf)
    vertical = ~(np.abs(np.diff(filled, axis=0)) <= jump)
    horizontal = ~(np.abs(np.diff(filled, axis=1)) <= jump)
    edges = np.zeros(depth.shape, dtype=bool)
    edges[:-1] |= vertical
    edges[1:] |= vertical
    edges[:, :-1] |= horizontal
    edges[:, 1:] |= horizontal
    for _ in range(width - 1):
        grown = edges.copy()
        grown[1:] |= edges[:-1]
        grown[:-1] |= edges[1:]
        grown[:, 1:] |= edges[:, :-1]
        grown[:, :-1] |= edges[:, 1:]
        edges = grown
    return edges


def look_at(eye: np.ndarray, target: np.ndarray) -> sapien.Pose:
    """The SAPIEN camera pose (x forward, z up) at ``eye`` looking at ``target``; a camera looking straight
    down has the world's +x at the top of its image."""
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    left = np.cross([0.0, 0.0, 1.0], forward)
    if np.linalg.norm(left) < 1e-9:
        left = np.cross([1.0, 0.0, 0.0], forward)
    left = left / np.linalg.norm(left)
    up = np.cross(forward, left)
    matrix = np.eye(4)
    matrix[:3, 0], matrix[:3, 1], matrix[:3, 2], matrix[:3, 3] = forward, left, up, eye
    return sapien.Pose(matrix)


class Camera:
    """A camera mounted on the stage. :meth:`capture` renders the current state; the accessors read it."""

    def __init__(self, stage: Stage, spec: CameraSpec) -> None:
        self.spec = spec
        self._stage = stage
        self.shader = stage.preset.depth_shader if spec.depth else stage.preset.colour_shader
        for name, picture_format in PICTURE_FORMATS.items():
            sapien.render.set_picture_format(name, picture_format)
        self._component = sapien.render.RenderCameraComponent(spec.width, spec.height, shader_dir(self.shader))
        self.zoom(spec.fovx_deg)
        entity = sapien.Entity()
        entity.set_name(spec.name)
        entity.add_component(self._component)
        stage.scene.add_entity(entity)
        # SAPIEN puts pixel u's centre at u + 0.5; ROS at u.
        self.cx, self.cy = spec.width / 2 - 0.5, spec.height / 2 - 0.5
        self._pictures: dict[str, np.ndarray] = {}
        self.aim(spec.eye, spec.target)

    def zoom(self, fovx_deg: float) -> None:
        """Set the horizontal field of view (a zoom lens: the focal length changes, the principal point stays)."""
        spec = self.spec
        self.fx = self.fy = (spec.width / 2) / np.tan(np.deg2rad(fovx_deg) / 2)
        self._component.set_perspective_parameters(spec.near, spec.far, self.fx, self.fy,
                                                   spec.width / 2, spec.height / 2, 0.0)

    def aim(self, eye: tuple[float, float, float] | np.ndarray,
            target: tuple[float, float, float] | np.ndarray) -> None:
        """Put the camera at ``eye`` looking at ``target`` (table frame), as a moving head turns its eye."""
        self.pose = look_at(self._stage.to_world(eye), self._stage.to_world(target))
        self._component.entity.set_pose(self.pose)
        rotation = self.pose.to_transformation_matrix()[:3, :3] @ _OPTICAL_IN_CAMERA
        optical = np.eye(4)
        optical[:3, :3], optical[:3, 3] = rotation, self.pose.p
        self.optical_pose = sapien.Pose(optical)
        """Pose of the optical frame (x right, y down, z forward) in ``world``."""

    def capture(self) -> None:
        """Render the scene as it is now."""
        self._stage.scene.update_render()
        self._component.take_picture()
        self._pictures.clear()

    def _picture(self, name: str) -> np.ndarray:
        """The last capture's picture ``name``, read back from the renderer on first use."""
        picture = self._pictures.get(name)
        if picture is None:
            picture = self._pictures[name] = self._component.get_picture(name)
        return picture

    def rgb(self) -> np.ndarray:
        """The last capture's colour, (H, W, 3) uint8 (contiguous: OpenCV drops the alpha many times faster
        than numpy's strided copy)."""
        return cv2.cvtColor(self._picture("Color"), cv2.COLOR_RGBA2RGB)

    def intensity(self) -> np.ndarray:
        """The last capture's intensity (ITU-R BT.601 luma of the colour), (H, W) uint8."""
        rgb = self.rgb().astype(np.float32)
        luma = rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114
        return luma.round().astype(np.uint8)

    def image(self) -> np.ndarray:
        """The last capture in this camera's mode (``rgb8`` or ``mono8``)."""
        return self.rgb() if self.spec.mode == "rgb8" else self.intensity()

    def depth(self) -> np.ndarray:
        """The last capture's depth along the optical axis in metres, float32, NaN where nothing was hit (on
        the minimal shader whole millimetres, read as the middle of the millimetre it truncates to)."""
        if self.shader == "minimal":
            millimetres = -self._picture("PositionSegmentation")[..., 2].astype(np.float32)
            depth = (millimetres + 0.5) / 1000.0
            depth[~(millimetres > 0.0)] = np.nan
            return depth
        position = self._picture("Position")
        depth = (-position[..., 2]).astype(np.float32)
        depth[~(position[..., 3] < 1.0) | ~(depth > 0.0)] = np.nan
        return depth

    def segmentation(self) -> np.ndarray:
        """The last capture's per-pixel entity ids (``per_scene_id``; 0 = background), (H, W) int64."""
        return self._entity_ids().astype(np.int64)

    def _entity_ids(self) -> np.ndarray:
        if self.shader == "minimal":
            return self._picture("PositionSegmentation")[..., 3]
        return self._picture("Segmentation")[..., 1]

    def mask(self, entity: sapien.Entity) -> np.ndarray:
        """mono8 mask of ``entity`` in the last capture: 255 on it, 0 elsewhere."""
        return (self._entity_ids() == entity.per_scene_id).astype(np.uint8) * np.uint8(255)

    def camera_info(self, time_ns: int) -> Any:
        """``sensor_msgs/msg/CameraInfo`` of this camera."""
        return messages.camera_info(time_ns, self.spec.frame_id, self.spec.width, self.spec.height,
                                    self.fx, self.fy, self.cx, self.cy)

    def transform(self, time_ns: int, parent: str = "world") -> Any:
        """``geometry_msgs/msg/TransformStamped`` from ``parent`` (world) to the optical frame."""
        return messages.transform_stamped(time_ns, parent, self.spec.frame_id, self.optical_pose.p,
                                          self.optical_pose.q)
