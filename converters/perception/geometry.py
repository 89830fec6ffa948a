"""Rigid transforms, a static transform tree, and pinhole camera rays.

Transforms are 4×4 homogeneous matrices ``T_parent_child`` mapping child coordinates into the parent
frame; quaternions are (w, x, y, z) as the message helpers use.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np


class FrameError(LookupError):
    """A frame that the transform tree cannot reach."""


def quaternion_matrix(quaternion_wxyz: Iterable[float]) -> np.ndarray:
    """The 3×3 rotation matrix of a (w, x, y, z) quaternion (normalised first)."""
    quaternion = np.asarray(list(quaternion_wxyz), dtype=np.float64)
    w, x, y, z = quaternion / np.linalg.norm(quaternion)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rigid(rotation: np.ndarray, translation: Iterable[float]) -> np.ndarray:
    """A 4×4 transform from a 3×3 rotation and a translation."""
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = np.asarray(list(translation), dtype=np.float64)
    return matrix


def invert(transform: np.ndarray) -> np.ndarray:
    """The inverse of a rigid 4×4 transform."""
    rotation, translation = transform[:3, :3], transform[:3, 3]
    return rigid(rotation.T, -rotation.T @ translation)


def apply(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``points`` (N×3) mapped through a 4×4 transform."""
    return points @ transform[:3, :3].T + transform[:3, 3]


def pose_matrix(pose_msg: Any) -> np.ndarray:
    """The 4×4 transform of a ``geometry_msgs/msg/Pose``."""
    p, q = pose_msg.position, pose_msg.orientation
    return rigid(quaternion_matrix((q.w, q.x, q.y, q.z)), (p.x, p.y, p.z))


class TransformTree:
    """Static transforms (``/tf_static``), looked up between any two connected frames."""

    def __init__(self) -> None:
        self._edges: dict[str, dict[str, np.ndarray]] = {}

    def add_message(self, tf_msg: Any) -> None:
        """Add every ``TransformStamped`` of a ``tf2_msgs/msg/TFMessage``."""
        for stamped in tf_msg.transforms:
            t, q = stamped.transform.translation, stamped.transform.rotation
            matrix = rigid(quaternion_matrix((q.w, q.x, q.y, q.z)), (t.x, t.y, t.z))
            self.add(stamped.header.frame_id, stamped.child_frame_id, matrix)

    def add(self, parent: str, child: str, transform: np.ndarray) -> None:
        """Add ``T_parent_child`` (and its inverse)."""
        parent, child = parent.lstrip("/"), child.lstrip("/")
        self._edges.setdefault(parent, {})[child] = transform
        self._edges.setdefault(child, {})[parent] = invert(transform)

    @property
    def frames(self) -> set[str]:
        """Every frame the tree knows."""
        return set(self._edges)

    def lookup(self, target: str, source: str) -> np.ndarray:
        """``T_target_source``: maps ``source`` coordinates into ``target`` (breadth-first over the tree)."""
        target, source = target.lstrip("/"), source.lstrip("/")
        if source not in self._edges or target not in self._edges:
            missing = [f for f in (target, source) if f not in self._edges]
            raise FrameError(f"no transform for frame(s) {', '.join(missing)}; known: {sorted(self.frames)}")
        paths = {source: np.eye(4)}
        frontier = [source]
        while frontier and target not in paths:
            frame = frontier.pop(0)
            for neighbour, transform in self._edges[frame].items():
                if neighbour not in paths:
                    # T_neighbour_source = T_neighbour_frame @ T_frame_source
                    paths[neighbour] = invert(transform) @ paths[frame]
                    frontier.append(neighbour)
        if target not in paths:
            raise FrameError(f"frames {target!r} and {source!r} are not connected")
        return paths[target]


def pixel_rays(camera_matrix: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Unnormalised ray directions (N×3, z = 1) in the optical frame through pixel centres (u, v)."""
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    u, v = np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
    return np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], axis=-1)


def depth_points(depth: np.ndarray, camera_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3-D points (N×3, optical frame) of the finite pixels of a depth image in metres, and their flat indices."""
    rows, cols = np.nonzero(np.isfinite(depth))
    z = depth[rows, cols].astype(np.float64)
    points = pixel_rays(camera_matrix, cols, rows) * z[:, None]
    return points, rows * depth.shape[1] + cols


def project(camera_matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N×2, u, v) of optical-frame points (N×3) in front of the camera."""
    homogeneous = points @ camera_matrix.T
    return homogeneous[:, :2] / homogeneous[:, 2:3]


def intersect_plane(camera_to_frame: np.ndarray, rays: np.ndarray, height: float) -> np.ndarray:
    """Points (N×3, in the frame) where optical-frame ``rays`` meet the plane ``z = height`` of that frame."""
    origin = camera_to_frame[:3, 3]
    directions = rays @ camera_to_frame[:3, :3].T
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = (height - origin[2]) / directions[:, 2]
    return origin + directions * scale[:, None]
