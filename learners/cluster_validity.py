"""Davies–Bouldin cluster validity, in the two variants the papers' code and scikit-learn use.

* ``somtoolbox`` (SOM Toolbox ``db_index``, used by Mar et al. 2015; spec §6.2): scatter
  S_i = (mean_{x∈i} ‖x − c_i‖^q)^{1/q} (q = 2: RMS distance), separation M_ij = ‖c_i − c_j‖_p,
  R_ij = (S_i + S_j)/M_ij, and r_i = max over **j > i** only (the toolbox fills the upper triangle), so the
  last cluster has no r and the index depends on the order of the clusters; DB = mean of the finite r_i.
* ``sklearn`` (``sklearn.metrics.davies_bouldin_score``, the textbook index): S_i = mean distance to the
  cluster mean (q = 1), r_i = max over all j ≠ i, DB = mean over every cluster (R_ij = 0 where M_ij = 0).

Both are computed for a batch of clusterings of the same data at once (k-means rounds).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

Variant = Literal["somtoolbox", "sklearn"]
VARIANTS: tuple[Variant, ...] = ("somtoolbox", "sklearn")


def davies_bouldin_batch(X: np.ndarray, labels: np.ndarray, centers: np.ndarray, *,
                         variant: Variant = "somtoolbox", q: float = 2.0, p: float = 2.0) -> np.ndarray:
    """The DB index of each of B clusterings of ``X`` (n, d): ``labels`` (B, n) in 0 … K−1 and
    ``centers`` (B, K, d). ``q`` and ``p`` apply to ``somtoolbox`` only (``sklearn`` is q = 1, p = 2 and
    uses the cluster means, as ``davies_bouldin_score`` does). Returns (B,) floats."""
    X = np.asarray(X, dtype=np.float64)
    labels = np.asarray(labels)
    centers = np.asarray(centers, dtype=np.float64)
    if labels.ndim != 2 or centers.ndim != 3 or labels.shape[1] != len(X) or centers.shape[0] != len(labels) \
            or centers.shape[2] != X.shape[1]:
        raise ValueError(f"labels must be (B, {len(X)}) and centers (B, K, {X.shape[1]}); "
                         f"got {labels.shape} and {centers.shape}")
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    n_batch, k = centers.shape[:2]
    if labels.min() < 0 or labels.max() >= k:
        raise ValueError(f"labels must lie in 0 … {k - 1}")
    flat = (labels + k * np.arange(n_batch)[:, None]).ravel()
    counts = np.bincount(flat, minlength=n_batch * k).reshape(n_batch, k)
    if variant == "sklearn":
        tiled = np.tile(X, (n_batch, 1))
        sums = np.stack([np.bincount(flat, tiled[:, j], n_batch * k) for j in range(X.shape[1])], axis=1)
        centers = sums.reshape(n_batch, k, -1) / np.maximum(counts, 1)[..., None]
        q, p = 1.0, 2.0
    own = np.take_along_axis(centers, labels[..., None], axis=1)  # (B, n, d)
    distance = np.linalg.norm(X[None] - own, axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        scatter = (np.bincount(flat, (distance**q).ravel(), n_batch * k).reshape(n_batch, k) / counts) ** (1 / q)
        separation = np.linalg.norm(centers[:, :, None] - centers[:, None, :], ord=p, axis=3)
        ratio = (scatter[:, :, None] + scatter[:, None, :]) / separation
    if variant == "sklearn":
        ratio = np.where(separation == 0, 0.0, ratio)
        ratio[:, np.arange(k), np.arange(k)] = -np.inf
        # davies_bouldin_score returns 0 when every scatter or every separation is (close to) 0.
        degenerate = np.isclose(scatter, 0).all(axis=1) | np.isclose(separation, 0).all(axis=(1, 2))
        return np.where(degenerate, 0.0, ratio.max(axis=2).mean(axis=1))
    upper = np.triu(np.ones((k, k), dtype=bool), 1)
    worst = np.where(upper, ratio, -np.inf).max(axis=2)[:, :-1]  # r_i over j > i; the last has none
    finite = np.isfinite(worst)
    with np.errstate(invalid="ignore"):
        return np.where(finite, worst, 0.0).sum(axis=1) / finite.sum(axis=1)


def davies_bouldin_somtoolbox(X: np.ndarray, labels: np.ndarray, centers: np.ndarray | None = None, *,
                              q: float = 2.0, p: float = 2.0) -> float:
    """SOM-Toolbox ``db_index`` of one clustering; ``centers`` default to the cluster means of ``labels``
    (0 … K−1, every cluster non-empty)."""
    labels = np.asarray(labels)
    if centers is None:
        X = np.asarray(X, dtype=np.float64)
        centers = np.stack([X[labels == i].mean(axis=0) for i in range(labels.max() + 1)])
    return float(davies_bouldin_batch(X, labels[None], np.asarray(centers)[None], q=q, p=p)[0])


def davies_bouldin_standard(X: np.ndarray, labels: np.ndarray) -> float:
    """The textbook DB index (scikit-learn's ``davies_bouldin_score``) of one clustering."""
    labels = np.asarray(labels)
    X = np.asarray(X, dtype=np.float64)
    centers = np.zeros((labels.max() + 1, X.shape[1]))  # recomputed from the labels
    return float(davies_bouldin_batch(X, labels[None], centers[None], variant="sklearn")[0])
