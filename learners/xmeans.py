"""X-means (Pelleg & Moore 2000): k-means that estimates k by the Bayesian information criterion.

Implemented from spec §7.5 (pyclustering's X-means is broken on NumPy ≥ 1.24 and
sums its penalty per cluster). Ridge & Ude 2013 cluster the 64 output-view prototypes with it (spec §4.3).
Their code instead votes over validity indices of k-means for K = 1 … 10: ``validity_vote``.
"""

from __future__ import annotations

import math
import numbers
from collections import Counter
from typing import Any

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.cluster import KMeans
from sklearn.metrics import calinski_harabasz_score, silhouette_score
from sklearn.utils.validation import check_is_fitted, check_random_state, check_scalar, validate_data
from threadpoolctl import threadpool_limits

from learners.cluster_validity import davies_bouldin_standard


def bic(X: np.ndarray, labels: np.ndarray, centers: np.ndarray) -> float:
    """BIC = l̂(D) − (p/2) log R of K spherical Gaussians sharing one variance (spec §7.5):
    σ̂² = Σ‖x − μ‖²/(R − K); l̂ = Σ_n [−R_n/2 log 2π − R_n M/2 log σ̂² − (R_n − K)/2 + R_n log R_n − R_n log R];
    p = (K − 1) + M·K + 1. As in the paper's text (and most code), σ̂² is used as a per-dimension variance
    although it is computed from summed squared distances. −inf when R ≤ K (no variance estimate)."""
    R, M = X.shape
    K = len(centers)
    if R <= K:
        return -math.inf
    variance = float(((X - centers[labels]) ** 2).sum()) / (R - K)
    variance = max(variance, np.finfo(np.float64).tiny)  # coincident points: a vanishing, finite variance
    sizes = np.bincount(labels, minlength=K).astype(np.float64)
    sizes = sizes[sizes > 0]
    likelihood = float(np.sum(-sizes / 2 * math.log(2 * math.pi) - sizes * M / 2 * math.log(variance)
                              - (sizes - K) / 2 + sizes * np.log(sizes) - sizes * math.log(R)))
    return likelihood - ((K - 1) + M * K + 1) / 2 * math.log(R)


def lloyd(X: np.ndarray, init: np.ndarray, max_iter: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """k-means (Lloyd) to convergence from the centres ``init``; (labels, centers). An empty cluster keeps
    its centre. Written out because X-means runs it some twenty times per call on ~64 points, where
    ``sklearn.cluster.KMeans``'s per-call overhead (validation, thread-pool limits: ~10 ms) is 100× the work."""
    centers = np.array(init, dtype=np.float64)
    labels = np.full(len(X), -1)
    for _ in range(max_iter):
        new = cdist(X, centers, "sqeuclidean").argmin(axis=1)
        if np.array_equal(new, labels):
            break
        labels = new
        for k in range(len(centers)):
            members = labels == k
            if members.any():
                centers[k] = X[members].mean(axis=0)
    return labels, centers


class XMeans(ClusterMixin, BaseEstimator):
    """X-means: alternate k-means (Improve-Params) and BIC-tested splits of each centre (Improve-Structure).

    Each centre splits into two children displaced ± a random direction scaled to the RMS radius of its
    region; a local 2-means runs on the parent's points, and the split stays when the children's BIC beats
    the parent's on those points. Global k-means follows; the search stops at ``k_max`` or when nothing
    splits, and the visited model with the best global BIC is returned.

    Parameters
    ----------
    k_min : the starting K (1 or 2). k_max : the largest K (8–10 for 64 prototypes).
    split_trials : random child pairs tried per region, the best local BIC kept [assume: Pelleg & Moore try
        one; a single direction can land 2-means in a poor optimum and reject a clear split].
    random_state : seeds the k-means++ start and the split directions.

    Attributes: cluster_centers_, labels_, n_clusters_, bic_ (of the chosen model), history_ [(K, BIC)].
    """

    def __init__(self, k_min: int = 1, k_max: int = 10, split_trials: int = 5, random_state: Any = None) -> None:
        self.k_min = k_min
        self.k_max = k_max
        self.split_trials = split_trials
        self.random_state = random_state

    def fit(self, X: Any, y: None = None) -> XMeans:
        """Cluster the rows of ``X``."""
        X = validate_data(self, X, dtype=np.float64, ensure_min_samples=1)
        check_scalar(self.k_min, "k_min", numbers.Integral, min_val=1)
        check_scalar(self.k_max, "k_max", numbers.Integral, min_val=self.k_min)
        check_scalar(self.split_trials, "split_trials", numbers.Integral, min_val=1)
        rng = check_random_state(self.random_state)
        k_min = min(self.k_min, len(np.unique(X, axis=0)))
        if k_min == 1:
            labels, centers = np.zeros(len(X), dtype=np.intp), X.mean(axis=0, keepdims=True)
        else:
            first = KMeans(k_min, n_init=1, random_state=rng.randint(np.iinfo(np.int32).max)).fit(X)
            labels, centers = first.labels_, first.cluster_centers_
        best = (bic(X, labels, centers), labels, centers)
        self.history_ = [(len(centers), best[0])]
        while len(centers) < self.k_max:
            children = self._improve_structure(X, labels, centers, rng)
            if len(children) == len(centers):
                break
            labels, centers = lloyd(X, children)
            score = bic(X, labels, centers)
            self.history_.append((len(centers), score))
            if score > best[0]:
                best = (score, labels, centers)
        self.bic_, self.labels_, self.cluster_centers_ = best
        self.n_clusters_ = len(self.cluster_centers_)
        return self

    def _improve_structure(self, X: np.ndarray, labels: np.ndarray, centers: np.ndarray,
                           rng: np.random.RandomState) -> np.ndarray:
        """The centres after each region's BIC test: a split region gives its two children. Splits are taken
        in order of BIC gain while the total stays within ``k_max``."""
        splits = []
        for k, center in enumerate(centers):
            points = X[labels == k]
            if len(np.unique(points, axis=0)) < 2:
                continue
            radius = math.sqrt(((points - center) ** 2).sum(axis=1).mean())
            parent = bic(points, np.zeros(len(points), np.intp), center[None])
            gain, child_labels, child_centers = -math.inf, None, None
            for _ in range(self.split_trials):
                direction = rng.normal(size=center.shape)
                offset = direction / np.linalg.norm(direction) * radius
                trial_labels, trial_centers = lloyd(points, np.stack([center + offset, center - offset]))
                trial_gain = bic(points, trial_labels, trial_centers) - parent
                if trial_gain > gain:
                    gain, child_labels, child_centers = trial_gain, trial_labels, trial_centers
            if gain > 0 and len(np.unique(child_labels)) == 2:
                splits.append((gain, k, child_centers))
        room = self.k_max - len(centers)
        chosen = {k: pair for _, k, pair in sorted(splits, key=lambda s: -s[0])[:room]}
        return np.concatenate([chosen.get(k, center[None]) for k, center in enumerate(centers)])

    def predict(self, X: Any) -> np.ndarray:
        """The nearest chosen centre of each row."""
        check_is_fitted(self, "cluster_centers_")
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return cdist(X, self.cluster_centers_, "sqeuclidean").argmin(axis=1)


def _dunn(X: np.ndarray, labels: np.ndarray) -> float:
    """Smallest distance between points of different clusters over the largest cluster diameter."""
    distances = cdist(X, X)
    same = labels[:, None] == labels[None]
    diameter = distances[same].max()
    return float(distances[~same].min() / diameter) if diameter > 0 else math.inf


def validity_vote(X: Any, k_max: int = 10, random_state: Any = None, n_init: int = 10) -> np.ndarray:
    """The cluster labels of the K that most validity indices pick among k-means for K = 2 … ``k_max``
    (Ridge's code, spec §4.3 step 1): Davies–Bouldin (min; the textbook index,
    ``learners.cluster_validity``), Calinski–Harabasz, Dunn, Krzanowski–Lai and the
    silhouette (max). Krzanowski–Lai needs K − 1 and K + 1, so it votes over K = 2 … k_max − 1; ties of the
    mode go to the smallest K."""
    X = np.asarray(X, dtype=np.float64)
    rng = check_random_state(random_state)
    ks = range(1, min(k_max, len(X) - 1) + 1)
    with threadpool_limits(1):  # tens of points: OpenMP threads only add start-up and contention
        runs = {k: KMeans(k, n_init=n_init, random_state=rng.randint(np.iinfo(np.int32).max)).fit(X) for k in ks}
    candidates = [k for k in ks if k >= 2 and len(np.unique(runs[k].labels_)) == k]
    if not candidates:
        return np.zeros(len(X), dtype=np.intp)
    M = X.shape[1]
    dispersion = {k: runs[k].inertia_ for k in ks}
    diff = {k: (k - 1) ** (2 / M) * dispersion[k - 1] - k ** (2 / M) * dispersion[k] for k in ks if k >= 2}
    scores = {
        "davies_bouldin": {k: -davies_bouldin_standard(X, runs[k].labels_) for k in candidates},
        "calinski_harabasz": {k: calinski_harabasz_score(X, runs[k].labels_) for k in candidates},
        "dunn": {k: _dunn(X, runs[k].labels_) for k in candidates},
        "krzanowski_lai": {k: abs(diff[k] / diff[k + 1]) if diff.get(k + 1) else -math.inf
                           for k in candidates if k + 1 in diff},
        "silhouette": {k: silhouette_score(X, runs[k].labels_) for k in candidates},
    }
    votes = Counter(max(per_k, key=lambda k: (per_k[k], -k)) for per_k in scores.values() if per_k)
    top = max(votes.values())
    chosen = min(k for k, count in votes.items() if count == top)
    return runs[chosen].labels_

