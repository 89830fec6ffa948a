"""Object segmentation from a registered range + intensity capture (ridge2009 section 4.1.1).

RANSAC fits the table plane (Open3D) and removes it; Euclidean clustering (Open3D's DBSCAN) of what stands
above the plane picks the object; a graph cut (OpenCV's grabCut) on the intensity image, with the height
above the table as a second channel, refines the object's outline.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np
import open3d as o3d

from converters.perception.geometry import depth_points, rigid

_REFINEMENTS = 20


class SegmentationError(ValueError):
    """No object could be separated from the table."""


@dataclass(frozen=True)
class SegmentationParams:
    """Tuning of the segmentation; recorded in the table's provenance."""

    plane_distance_m: float = 0.006
    plane_iterations: int = 400
    min_height_m: float = 0.006
    noise_sigmas: float = 4.0
    cluster_voxel_m: float = 0.004
    cluster_eps_m: float = 0.012
    cluster_min_points: int = 6
    min_object_points: int = 60
    grabcut_iterations: int = 4
    band_px: int = 12
    seed: int = 0

    def as_dict(self) -> dict[str, float | int]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)


@dataclass(frozen=True)
class Plane:
    """A plane ``normal · p + offset = 0`` in the camera's optical frame; the normal faces the camera."""

    normal: np.ndarray
    offset: float
    noise_m: float

    def heights(self, points: np.ndarray) -> np.ndarray:
        """Signed distances of ``points`` (N×3) above the plane."""
        return points @ self.normal + self.offset


@dataclass(frozen=True)
class Segmentation:
    """The segmented object: its intensity mask, its range points and the table plane they stand on."""

    mask: np.ndarray
    """Boolean (H, W) object mask in the intensity image."""
    points: np.ndarray
    """Object range points (N×3) in the optical frame."""
    plane: Plane
    height_m: float
    """Height of the object's top above the table (95th percentile of its points)."""

    def plane_frame(self) -> np.ndarray:
        """``T_optical_plane``: origin under the object's centroid, z along the plane normal."""
        normal = self.plane.normal
        centroid = self.points.mean(axis=0)
        origin = centroid - self.plane.heights(centroid[None])[0] * normal
        x_axis = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
        x_axis /= np.linalg.norm(x_axis)
        return rigid(np.column_stack([x_axis, np.cross(normal, x_axis), normal]), origin)

    def centre(self) -> np.ndarray:
        """The object's centre in the optical frame: the centre of the minimum-area rectangle around its
        points' footprint on the table, at half the object's height."""
        frame = self.plane_frame()
        local = (self.points - frame[:3, 3]) @ frame[:3, :3]
        (cx, cy), _, _ = cv2.minAreaRect(local[:, :2].astype(np.float32))
        return frame[:3, :3] @ np.array([cx, cy, 0.5 * self.height_m]) + frame[:3, 3]


def fit_table_plane(points: np.ndarray, params: SegmentationParams) -> Plane:
    """RANSAC plane of the dominant surface (Open3D), refined by least squares on its inliers.

    Open3D's RANSAC runs its iterations in parallel, so its inlier set may differ from run to run; the
    refinement (refit, re-select the inliers, until the set no longer changes) converges to the same plane
    from any of them, which keeps the features reproducible.
    """
    if len(points) < 3:
        raise SegmentationError(f"only {len(points)} range points; cannot fit the table plane")
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    o3d.utility.random.seed(params.seed)
    _, inliers = cloud.segment_plane(distance_threshold=params.plane_distance_m, ransac_n=3,
                                     num_iterations=params.plane_iterations)
    support = np.zeros(len(points), dtype=bool)
    support[np.asarray(inliers, dtype=np.int64)] = True
    for _ in range(_REFINEMENTS):
        normal, offset = _least_squares_plane(points[support])
        refined = np.abs(points @ normal + offset) < params.plane_distance_m
        if np.array_equal(refined, support) or refined.sum() < 3:
            break
        support = refined
    residuals = points[support] @ normal + offset
    noise = 1.4826 * float(np.median(np.abs(residuals - np.median(residuals))))
    return Plane(normal=normal, offset=offset, noise_m=noise)


def _least_squares_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Total-least-squares plane through ``points``, its normal facing the optical frame's origin."""
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][2]
    offset = -float(normal @ centre)
    if offset < 0:
        normal, offset = -normal, -offset
    return normal, offset


def segment_object(intensity: np.ndarray, depth: np.ndarray, camera_matrix: np.ndarray,
                   params: SegmentationParams | None = None) -> Segmentation:
    """Segment the object standing on the table from a registered intensity image and depth (metres)."""
    params = params or SegmentationParams()
    if intensity.shape != depth.shape:
        raise SegmentationError(f"intensity {intensity.shape} and depth {depth.shape} are not registered")
    points, pixels = depth_points(depth, camera_matrix)
    plane = fit_table_plane(points, params)
    heights = plane.heights(points)
    threshold = max(params.min_height_m, params.noise_sigmas * plane.noise_m)
    cluster = _object_cluster(points, pixels, heights > threshold, depth.shape, params)
    coarse = np.zeros(depth.shape, dtype=bool)
    coarse.flat[pixels[cluster]] = True
    height_image = np.zeros(depth.shape, dtype=np.float64)
    height_image.flat[pixels] = heights
    mask = _graph_cut(intensity, height_image, np.isfinite(depth), coarse, threshold, params)
    on_object = mask.flat[pixels] & (heights > threshold)
    if np.count_nonzero(on_object) < params.min_object_points:
        raise SegmentationError(f"the segmented object has only {np.count_nonzero(on_object)} range points "
                                f"(need {params.min_object_points})")
    object_heights = heights[on_object]
    return Segmentation(mask=mask, points=points[on_object], plane=plane,
                        height_m=float(np.percentile(object_heights, 95)))


def _object_cluster(points: np.ndarray, pixels: np.ndarray, above: np.ndarray, shape: tuple[int, int],
                    params: SegmentationParams) -> np.ndarray:
    """Indices (into ``points``) of the object's cluster: the largest one clear of the image border."""
    candidates = np.flatnonzero(above)
    if len(candidates) < params.min_object_points:
        raise SegmentationError(f"only {len(candidates)} range points stand above the table plane")
    labels = _voxel_dbscan(points[candidates], params)
    clusters = []
    for label in range(int(labels.max(initial=-1)) + 1):
        members = candidates[labels == label]
        rows, cols = np.divmod(pixels[members], shape[1])
        clear = rows.min() > 0 and cols.min() > 0 and rows.max() < shape[0] - 1 and cols.max() < shape[1] - 1
        if len(members) >= params.min_object_points:
            clusters.append((bool(clear), len(members), members))
    if not clusters:
        raise SegmentationError("no cluster of range points above the table is large enough to be the object")
    return max(clusters, key=lambda cluster: cluster[:2])[2]


def _voxel_dbscan(points: np.ndarray, params: SegmentationParams) -> np.ndarray:
    """Open3D's DBSCAN labels of ``points``, clustered through the centres of their occupied voxels (a
    range image holds many points per voxel; clustering the centres gives the same clusters, faster)."""
    keys = np.floor(points / params.cluster_voxel_m).astype(np.int64)
    _, voxel_of, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    voxel_of = voxel_of.ravel()
    centres = np.stack([np.bincount(voxel_of, weights=points[:, axis]) for axis in range(3)], axis=1)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centres / counts[:, None]))
    labels = np.asarray(cloud.cluster_dbscan(eps=params.cluster_eps_m, min_points=params.cluster_min_points))
    return labels[voxel_of]


def _graph_cut(intensity: np.ndarray, height_image: np.ndarray, valid: np.ndarray, coarse: np.ndarray,
               threshold: float, params: SegmentationParams) -> np.ndarray:
    """grabCut on (intensity, height, intensity), seeded by the range cluster."""
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    closed = cv2.morphologyEx(coarse.astype(np.uint8), cv2.MORPH_CLOSE, kernel)
    band = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * params.band_px + 1, 2 * params.band_px + 1))
    near = cv2.dilate(closed, band)
    sure = cv2.erode(closed, kernel) & (height_image > 2 * threshold)
    trimap = np.full(coarse.shape, cv2.GC_BGD, dtype=np.uint8)
    trimap[near > 0] = cv2.GC_PR_BGD
    trimap[closed > 0] = cv2.GC_PR_FGD
    trimap[sure > 0] = cv2.GC_FGD
    top = max(float(np.percentile(height_image[coarse], 95)), 2 * threshold)
    # The square root lifts the low parts of an object's faces clear of the table in the graph cut's colour model.
    height_channel = (np.sqrt(np.clip(height_image / top, 0, 1)) * 255.0).astype(np.uint8)
    # Pixels without a range return get the height of their surroundings, not the table's.
    height_channel = cv2.inpaint(height_channel, (~valid).astype(np.uint8), 3, cv2.INPAINT_TELEA)
    grey = np.ascontiguousarray(intensity, dtype=np.uint8)
    return graph_cut(cv2.merge([grey, height_channel, grey]), trimap, params.grabcut_iterations, params.seed)


def graph_cut(image: np.ndarray, trimap: np.ndarray, iterations: int, seed: int, margin: int = 16) -> np.ndarray:
    """OpenCV's grabCut from a trimap (``GC_*`` labels), run on the box around the undecided pixels plus
    ``margin`` (the colour models then describe the object's surroundings, and it is faster); the largest
    component of the foreground, as a full-size boolean mask."""
    rows, cols = np.nonzero(trimap != cv2.GC_BGD)
    if len(rows) == 0:
        raise SegmentationError("the graph cut has no undecided pixels to label")
    top, left = max(rows.min() - margin, 0), max(cols.min() - margin, 0)
    bottom, right = min(rows.max() + margin + 1, trimap.shape[0]), min(cols.max() + margin + 1, trimap.shape[1])
    labels = np.ascontiguousarray(trimap[top:bottom, left:right])
    background, foreground = np.zeros((1, 65)), np.zeros((1, 65))
    cv2.setRNGSeed(seed % 2**31)  # grabCut's k-means draws from OpenCV's global generator (an int32 seed)
    cv2.grabCut(np.ascontiguousarray(image[top:bottom, left:right]), labels, None, background, foreground,
                iterations, cv2.GC_INIT_WITH_MASK)
    mask = np.zeros(trimap.shape, dtype=np.uint8)
    mask[top:bottom, left:right] = (labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)
    return largest_component(mask)


def largest_component(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected component of a binary mask, as a boolean mask."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if count < 2:
        raise SegmentationError("the graph cut left no object pixels")
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == best
