"""The geometry of ridge2013's action-grounded features (section II-B, II-C), as pure numpy functions.

A least-squares rigid transform maps the tracker's control points onto the camera's (``x' = c + R x``); a
3-D line fitted to the push trajectory by orthogonal distance regression (SVD) meets the pre-push object
cloud at the contact point; the action frame has its origin there, y along the push parallel to the table,
z up from the table and x completing a left-handed frame (x = z × y, pointing to the pusher's left); the
object cloud in that frame is cut into seven overlapping cells, each described by its centroid and the x, y
components of its fitted plane's normal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CELLS = ("whole", "left", "right", "front", "back", "top", "bottom")
"""The seven cells: the whole cloud; its halves along x (left: x above the midpoint, x pointing left), along
y (front: the half nearer the pusher, y below the midpoint; back: the far half) and along z (top, bottom)."""
QUANTITIES = ("cx", "cy", "cz", "nx", "ny")
"""Per cell: its centroid (x, y, z) and the x, y components of its plane's unit normal (facing the camera)."""
CENTROIDS = QUANTITIES[:3]
MIN_CELL_POINTS = 3


class GeometryError(ValueError):
    """Data from which the geometry cannot be computed (too few points, a degenerate configuration)."""


@dataclass(frozen=True)
class RigidFit:
    """A least-squares rigid transform and how well it fits its control points."""

    transform: np.ndarray
    """4×4 ``T_target_source``: ``target ≈ R source + c``."""
    residuals: np.ndarray
    """(N,) distance of each transformed source point from its target (m)."""

    @property
    def rms(self) -> float:
        """Root-mean-square residual (m)."""
        return float(np.sqrt(np.mean(self.residuals**2)))


def rigid_fit(source: np.ndarray, target: np.ndarray) -> RigidFit:
    """The rotation and translation minimising ``Σ‖R sᵢ + c − tᵢ‖²`` (Kabsch/Umeyama without scale: the SVD
    of the centred cross-covariance, its sign fixed so that R is a proper rotation). Needs ≥ 3 points not
    on one line."""
    source, target = np.asarray(source, np.float64), np.asarray(target, np.float64)
    if source.shape != target.shape or source.ndim != 2 or source.shape[1] != 3 or len(source) < 3:
        raise GeometryError(f"need matching (N ≥ 3, 3) control points, got {source.shape} and {target.shape}")
    source_mean, target_mean = source.mean(axis=0), target.mean(axis=0)
    left, singular, right_t = np.linalg.svd((target - target_mean).T @ (source - source_mean))
    if singular[1] < 1e-9 * max(singular[0], 1e-300):
        raise GeometryError("the control points lie on one line; the rotation is undetermined")
    sign = np.diag([1.0, 1.0, np.sign(np.linalg.det(left @ right_t)) or 1.0])
    rotation = left @ sign @ right_t
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = target_mean - rotation @ source_mean
    residuals = np.linalg.norm(source @ rotation.T + transform[:3, 3] - target, axis=1)
    return RigidFit(transform=transform, residuals=residuals)


@dataclass(frozen=True)
class Line:
    """A 3-D line ``point + t · direction`` (unit direction)."""

    point: np.ndarray
    direction: np.ndarray

    def positions(self, points: np.ndarray) -> np.ndarray:
        """The line parameter t of each point's foot on the line."""
        return (points - self.point) @ self.direction

    def distances(self, points: np.ndarray) -> np.ndarray:
        """Each point's distance from the line."""
        offsets = points - self.point
        return np.linalg.norm(offsets - np.outer(offsets @ self.direction, self.direction), axis=1)


def fit_line(trajectory: np.ndarray) -> Line:
    """The orthogonal-distance-regression line of a time-ordered trajectory (N×3): through its centroid along
    its first principal axis, directed the way the trajectory moved (from its first sample to its last)."""
    trajectory = np.asarray(trajectory, np.float64)
    if trajectory.ndim != 2 or trajectory.shape[1] != 3 or len(trajectory) < 2:
        raise GeometryError(f"need at least 2 trajectory points of shape (N, 3), got {trajectory.shape}")
    centre = trajectory.mean(axis=0)
    _, singular, right_t = np.linalg.svd(trajectory - centre, full_matrices=False)
    if singular[0] <= 0:
        raise GeometryError("the trajectory does not move; no push direction")
    direction = right_t[0]
    if (trajectory[-1] - trajectory[0]) @ direction < 0:
        direction = -direction
    return Line(point=centre, direction=direction)


def contact_point(line: Line, cloud: np.ndarray, radius_m: float, band_m: float = 0.005,
                  rounds: int = 10) -> np.ndarray:
    """Where ``line`` enters ``cloud`` (N×3): the crossing of the line with the front-most surface of the
    cloud points within ``radius_m`` of it. That surface is a plane fitted to the points' line positions over
    the two directions across the line, refitted without the points more than ``band_m`` behind it (a face
    the tube also grazes farther on, like an object's top) until none is; exact for a face the push meets
    obliquely, which the front-most point would miss by the tube's radius times the face's slope."""
    distances = line.distances(cloud)
    near = cloud[distances <= radius_m]
    if len(near) == 0:
        gap = float(distances.min()) if len(cloud) else float("inf")
        raise GeometryError(f"the push line misses the object cloud (its nearest point is {gap * 100:.1f} cm away)")
    positions = line.positions(near)
    across = np.linalg.svd(line.direction[None], full_matrices=True)[2][1:]  # two unit vectors ⟂ the line
    design = np.column_stack([np.ones(len(near)), (near - line.point) @ across.T])
    kept = np.ones(len(near), dtype=bool)
    for _ in range(rounds):
        if kept.sum() < 3 or np.linalg.matrix_rank(design[kept, 1:] - design[kept, 1:].mean(axis=0)) < 2:
            return line.point + float(positions[kept].min()) * line.direction  # too few to fit: the first point
        coefficients = np.linalg.lstsq(design[kept], positions[kept], rcond=None)[0]
        front = positions - design @ coefficients <= band_m
        if np.array_equal(front, kept):
            break
        kept = front
    crossing = float(np.clip(coefficients[0], positions[kept].min(), positions[kept].max()))
    return line.point + crossing * line.direction


@dataclass(frozen=True)
class ActionFrame:
    """The action frame in camera coordinates: origin at the contact point, axes as unit column vectors.

    The frame is left-handed (x = z × y), so ``axes`` is orthogonal with determinant −1, not a rotation;
    coordinates in it are the projections on its axes."""

    origin: np.ndarray
    axes: np.ndarray
    """3×3, columns x, y, z."""

    def coordinates(self, points: np.ndarray) -> np.ndarray:
        """Action-frame coordinates of camera-frame ``points`` (N×3)."""
        return (np.asarray(points, np.float64) - self.origin) @ self.axes


def action_frame(contact: np.ndarray, push_direction: np.ndarray, table_normal: np.ndarray) -> ActionFrame:
    """The action frame at ``contact``: z the table's upward normal, y the push direction projected onto the
    table, x = z × y (the paper's left-handed frame: x points to the pusher's left)."""
    z = np.asarray(table_normal, np.float64) / np.linalg.norm(table_normal)
    along = np.asarray(push_direction, np.float64)
    y = along - (along @ z) * z
    if np.linalg.norm(y) < 1e-6 * np.linalg.norm(along):
        raise GeometryError("the push is perpendicular to the table; no push direction along it")
    y /= np.linalg.norm(y)
    return ActionFrame(origin=np.asarray(contact, np.float64), axes=np.column_stack([np.cross(z, y), y, z]))


def cell_masks(points: np.ndarray) -> dict[str, np.ndarray]:
    """The seven overlapping cells of an action-frame cloud (N×3), as boolean masks, split at the midpoint
    between the cloud's minimum and maximum along each axis (see :data:`CELLS`)."""
    middle = (points.min(axis=0) + points.max(axis=0)) / 2
    x, y, z = (points[:, axis] for axis in range(3))
    return {"whole": np.ones(len(points), dtype=bool),
            "left": x >= middle[0], "right": x < middle[0],
            "front": y < middle[1], "back": y >= middle[1],
            "top": z >= middle[2], "bottom": z < middle[2]}


def plane_normal(points: np.ndarray, viewpoint: np.ndarray) -> np.ndarray:
    """Unit normal of the total-least-squares plane through ``points``, turned to face ``viewpoint``."""
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][-1]
    return -normal if normal @ (viewpoint - centre) < 0 else normal


def cell_features(points: np.ndarray, viewpoint: np.ndarray) -> np.ndarray:
    """(7, 5) features of an action-frame cloud: per cell of :data:`CELLS` its centroid and the x, y
    components of its plane's normal (facing ``viewpoint``, the camera's position in the action frame)."""
    points = np.asarray(points, np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2 * MIN_CELL_POINTS:
        raise GeometryError(f"need an object cloud of at least {2 * MIN_CELL_POINTS} points, got {points.shape}")
    rows = []
    for cell, mask in cell_masks(points).items():
        members = points[mask]
        if len(members) < MIN_CELL_POINTS:
            raise GeometryError(f"the {cell} cell holds {len(members)} points (need {MIN_CELL_POINTS})")
        rows.append([*members.mean(axis=0), *plane_normal(members, viewpoint)[:2]])
    return np.array(rows)
