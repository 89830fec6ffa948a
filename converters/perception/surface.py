"""Global curvature of an object's range data: a least-squares quadric and its Hessian's eigenvalues.

Section 4.1.1 of ridge2009 fits ``Z = ½aX² + bXY + ½cY² + dX + eY + f`` to the segmented object points;
the eigenvalues of ``[[a, b], [b, c]]`` are two curvature features (1/m when X, Y, Z are in metres).
A height function describes only the surface seen from above: when the range camera looks obliquely it
also sees steep side faces, which are not a function of X, Y and would bend a box's fit like a cylinder's,
so the fit keeps the points whose surface normal (Open3D) is within ``max_tilt_deg`` of the vertical.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d


def quadric_coefficients(points: np.ndarray) -> np.ndarray:
    """Least-squares (a, b, c, d, e, f) of the quadric surface through ``points`` (N×3, X, Y, Z)."""
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 6:
        raise ValueError(f"need at least 6 points of shape (N, 3) to fit a quadric, got {points.shape}")
    x, y, z = points.T
    design = np.column_stack([0.5 * x * x, x * y, 0.5 * y * y, x, y, np.ones_like(x)])
    coefficients, *_ = np.linalg.lstsq(design, z, rcond=None)
    return coefficients


def curvature_features(points: np.ndarray) -> tuple[float, float]:
    """The two eigenvalues (ascending) of the fitted quadric's Hessian ``[[a, b], [b, c]]``.

    X and Y are centred first: that conditions the fit and leaves a, b, c unchanged.
    """
    centred = points - np.array([*points[:, :2].mean(axis=0), 0.0])
    a, b, c = quadric_coefficients(centred)[:3]
    low, high = np.linalg.eigvalsh(np.array([[a, b], [b, c]]))
    return float(low), float(high)


def top_surface(points: np.ndarray, *, max_tilt_deg: float = 60.0, radius_m: float = 0.012,
                neighbours: int = 30) -> np.ndarray:
    """The points (N×3, z up) whose local surface normal tilts at most ``max_tilt_deg`` from z."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=neighbours))
    normals = np.asarray(cloud.normals)
    return points[np.abs(normals[:, 2]) >= np.cos(np.radians(max_tilt_deg))]
