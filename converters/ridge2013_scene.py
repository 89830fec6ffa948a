"""ridge2013's scene segmentation (section II-A, after PCL's dominant-plane segmentation): a pass-through
filter on range, a RANSAC table plane (Open3D, through :func:`converters.perception.segmentation.fit_table_plane`)
whose inliers are removed, and Euclidean clustering (Open3D's DBSCAN) of what stands above it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import open3d as o3d

from converters.perception.geometry import depth_points
from converters.perception.segmentation import Plane, SegmentationError, SegmentationParams, fit_table_plane


@dataclass(frozen=True)
class SceneParams:
    """Tuning of the segmentation; recorded in the table's provenance."""

    near_m: float = 0.3
    far_m: float = 2.0
    """The pass-through filter: points whose optical-axis range lies outside [near, far] are dropped."""
    plane_distance_m: float = 0.008
    plane_iterations: int = 400
    min_height_m: float = 0.008
    noise_sigmas: float = 4.0
    cluster_eps_m: float = 0.015
    cluster_min_points: int = 10
    min_object_points: int = 50
    seed: int = 0

    def as_dict(self) -> dict[str, float | int]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)

    def plane_params(self) -> SegmentationParams:
        """The parameters of the shared plane fit."""
        return SegmentationParams(plane_distance_m=self.plane_distance_m, plane_iterations=self.plane_iterations,
                                  seed=self.seed)


@dataclass(frozen=True)
class ObjectCloud:
    """The object's points, the pixels they came from and the table plane they stand on."""

    points: np.ndarray
    """(N, 3) in the camera's optical frame."""
    pixels: np.ndarray
    """(N,) flat indices of the depth pixels of ``points``."""
    shape: tuple[int, int]
    plane: Plane

    def mask(self) -> np.ndarray:
        """Boolean (H, W) mask of the object's pixels."""
        mask = np.zeros(self.shape, dtype=bool)
        mask.flat[self.pixels] = True
        return mask


def object_cloud(depth_m: np.ndarray, camera_matrix: np.ndarray, params: SceneParams) -> ObjectCloud:
    """The object standing on the table in a depth image (metres, NaN = no return): the largest Euclidean
    cluster of the points above the RANSAC table plane, preferring clusters clear of the image border."""
    points, pixels = depth_points(depth_m, camera_matrix)
    kept = (points[:, 2] >= params.near_m) & (points[:, 2] <= params.far_m)
    points, pixels = points[kept], pixels[kept]
    plane = fit_table_plane(points, params.plane_params())
    heights = plane.heights(points)
    above = np.flatnonzero(heights > max(params.min_height_m, params.noise_sigmas * plane.noise_m))
    if len(above) < params.min_object_points:
        raise SegmentationError(f"only {len(above)} range points stand above the table plane")
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[above]))
    labels = np.asarray(cloud.cluster_dbscan(eps=params.cluster_eps_m, min_points=params.cluster_min_points))
    height, width = depth_m.shape
    best: tuple[bool, int, np.ndarray] | None = None
    for label in range(int(labels.max(initial=-1)) + 1):
        members = above[labels == label]
        if len(members) < params.min_object_points:
            continue
        rows, cols = np.divmod(pixels[members], width)
        clear = bool(rows.min() > 0 and cols.min() > 0 and rows.max() < height - 1 and cols.max() < width - 1)
        if best is None or (clear, len(members)) > best[:2]:
            best = (clear, len(members), members)
    if best is None:
        raise SegmentationError("no cluster of range points above the table is large enough to be the object")
    members = np.sort(best[2])
    return ObjectCloud(points=points[members], pixels=pixels[members], shape=depth_m.shape, plane=plane)
