"""Affordance-category discovery (Mar et al. 2015, §II-C and §III-A; spec §6.2): k-means on the effect
vectors for every K in a range, scored by the Davies–Bouldin index, over many random rounds.

One round is MATLAB's ``kmeans(Y, K, 'replicates', n_init)``: k-means++ seeding, batch Lloyd iterations
until no assignment changes, the replicate with the lowest within-cluster sum of squares kept. All
rounds × replicates of one K run at once as a batch (:func:`batched_kmeans`), so a thousand rounds take
seconds rather than the minutes of as many ``sklearn.cluster.KMeans`` calls.
"""

from __future__ import annotations

import numbers
import warnings
from typing import Any, Literal, NamedTuple

import numpy as np
from joblib import Parallel, delayed
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.utils.validation import check_is_fitted, check_random_state, validate_data

from afford_data.progress import tracked
from learners.cluster_validity import VARIANTS, Variant, davies_bouldin_batch


class KMeansRuns(NamedTuple):
    """Converged k-means runs: ``centers`` (R, K, d), ``labels`` (R, n), ``inertia`` (R,), ``n_iter`` (R,)."""

    centers: np.ndarray
    labels: np.ndarray
    inertia: np.ndarray
    n_iter: np.ndarray


def batched_kmeans(X: np.ndarray, n_clusters: int, n_runs: int, *, random_state: Any = None,
                   max_iter: int = 100, chunk_size: int = 256) -> KMeansRuns:
    """``n_runs`` independent k-means runs on ``X`` (n, d), vectorised over runs.

    Seeding is k-means++ (first centre uniform, each next one drawn with probability ∝ D², the squared
    distance to the nearest chosen centre). Lloyd iterations stop per run when no label changes (or after
    ``max_iter``). A cluster left empty is re-seeded with the point farthest from its own centre (MATLAB's
    ``'singleton'`` action). Runs are processed ``chunk_size`` at a time to bound memory.
    """
    X = np.asarray(X, dtype=np.float64)
    n = len(X)
    if not 1 <= n_clusters <= n:
        raise ValueError(f"n_clusters must be in 1 … {n} (the number of samples), got {n_clusters}")
    rng = check_random_state(random_state)
    squared = ((X[:, None, :] - X[None, :, :]) ** 2).sum(axis=2)  # k-means++ picks centres among the points
    parts = [_kmeans_chunk(X, squared, n_clusters, min(chunk_size, n_runs - start), rng, max_iter)
             for start in range(0, n_runs, chunk_size)]
    return KMeansRuns(*(np.concatenate(field) for field in zip(*parts, strict=True)))


def _kmeans_chunk(X: np.ndarray, squared: np.ndarray, k: int, runs: int, rng: np.random.RandomState,
                  max_iter: int) -> KMeansRuns:
    n, d = X.shape
    centers = _kmeans_plus_plus(X, squared, k, runs, rng)
    labels = np.empty((runs, n), dtype=np.int64)
    n_iter = np.zeros(runs, dtype=np.int64)
    # Scores ‖c‖² − 2 c·x rank the centres for each point as squared distances do: one GEMM per iteration.
    augmented_t = np.vstack([X.T, np.ones((1, n))])
    active = np.arange(runs)  # runs still iterating; cur_* hold their state compactly
    cur_centers, cur_labels = centers, np.full((runs, n), -1)
    for iteration in range(1, max_iter + 1):
        weights = np.concatenate([-2.0 * cur_centers, (cur_centers**2).sum(-1, keepdims=True)], axis=2)
        new = (weights.reshape(-1, d + 1) @ augmented_t).reshape(len(active), k, n).argmin(axis=1)
        changed = (new != cur_labels).any(axis=1)
        cur_centers, emptied = _means(X, new, k, cur_centers)
        going = changed | emptied
        if iteration == max_iter:
            going[:] = False
        done = ~going
        centers[active[done]], labels[active[done]], n_iter[active[done]] = cur_centers[done], new[done], iteration
        if not going.any():
            break
        active, cur_centers, cur_labels = active[going], cur_centers[going], new[going]
    inertia = ((X[None] - np.take_along_axis(centers, labels[..., None], axis=1)) ** 2).sum(axis=(1, 2))
    return KMeansRuns(centers, labels, inertia, n_iter)


def _kmeans_plus_plus(X: np.ndarray, squared: np.ndarray, k: int, runs: int, rng: np.random.RandomState
                      ) -> np.ndarray:
    """Initial centres of ``runs`` runs; ``squared`` (n, n) holds the squared distances between points."""
    n = len(X)
    chosen = np.empty((runs, k), dtype=np.int64)
    chosen[:, 0] = rng.randint(n, size=runs)
    nearest = squared[chosen[:, 0]]  # (runs, n) squared distance to the nearest chosen centre
    for j in range(1, k):
        cumulative = np.cumsum(nearest, axis=1)
        draw = rng.random_sample(runs) * cumulative[:, -1]
        pick = np.minimum((cumulative <= draw[:, None]).sum(axis=1), n - 1)
        # All points coincide with chosen centres (total 0): fall back to a uniform draw.
        pick = np.where(cumulative[:, -1] > 0, pick, rng.randint(n, size=runs))
        chosen[:, j] = pick
        nearest = np.minimum(nearest, squared[pick])
    return X[chosen]


def _means(X: np.ndarray, labels: np.ndarray, k: int, previous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cluster means of each run, with empty clusters re-seeded; and which runs had an empty cluster."""
    members = (labels[:, None, :] == np.arange(k)[None, :, None]).astype(np.float64)  # (runs, k, n)
    counts = members.sum(axis=2)
    centers = (members.reshape(-1, len(X)) @ X).reshape(len(labels), k, -1) / np.maximum(counts, 1)[..., None]
    for run, cluster in zip(*np.nonzero(counts == 0), strict=True):
        own = np.take_along_axis(previous[run], labels[run][:, None], axis=0)
        centers[run, cluster] = X[np.argmax(((X - own) ** 2).sum(axis=1))]
    return centers, (counts == 0).any(axis=1)


def _rounds(X: np.ndarray, k: int, n_rounds: int, n_init: int, max_iter: int, seed: int
            ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The best-of-``n_init`` clustering of each round for one K: centres (R, k, d), labels (R, n) as int8,
    and the DB index of each under every variant."""
    runs = batched_kmeans(X, k, n_rounds * n_init, random_state=seed, max_iter=max_iter)
    pick = np.arange(n_rounds) * n_init + runs.inertia.reshape(n_rounds, n_init).argmin(axis=1)
    centers, labels = runs.centers[pick], runs.labels[pick]
    scores = {variant: davies_bouldin_batch(X, labels, centers, variant=variant) for variant in VARIANTS}
    return centers, labels.astype(np.int8), scores


class CategoryDiscovery(ClusterMixin, BaseEstimator):
    """Number and prototypes of affordance categories: k-means for K in ``k_range``, Davies–Bouldin scored.

    Each of ``n_rounds`` rounds clusters the effect vectors for every K (best of ``n_init`` k-means++
    replicates) and scores each clustering with both DB variants (``learners.cluster_validity``); the
    round's winner is the K of lowest DB under ``index``. The paper (§III-A) reports the K that wins
    most often (``selection="mode"``, ties to the smaller K); the authors' code keeps the clustering of
    the global DB minimum over all rounds (``selection="global_min"``). The chosen clustering is the
    lowest-DB round of the chosen K.

    Parameters
    ----------
    k_range : (K_min, K_max), inclusive (paper: 2 … half the number of tool-poses, 11 in simulation).
    n_rounds : rounds (paper 1000; code 100).
    n_init : k-means replicates per round (code: 10).
    max_iter : Lloyd iterations per replicate (MATLAB default 100).
    index : "somtoolbox" (the authors' ``db_index``) or "sklearn" (``davies_bouldin_score``).
    selection : "mode" or "global_min", as above.
    n_jobs : threads over the K values (joblib; None = 1). Results do not depend on it.
    random_state : seeds every k-means++ draw (one derived seed per K).

    Attributes
    ----------
    n_clusters_ : K_best.
    cluster_centers_ : (K_best, d) the prototypes; labels_ : (n,) cluster of each training vector.
    k_values_ : (n_k,) the K tried; db_scores_ : {variant: (n_rounds, n_k)} DB of every round and K.
    winners_ : {variant: (n_rounds,)} each round's winning K; winner_counts_ : {variant: (n_k,)} histogram.
    best_round_ : the round whose clustering was kept.
    at_k_max_ : whether K_best is K_max, the top of the range: it then means "at least K_max" (a
        ``UserWarning`` says so; reports write :func:`k_best_label`).
    """

    def __init__(self, k_range: tuple[int, int] = (2, 11), n_rounds: int = 1000, n_init: int = 10,
                 max_iter: int = 100, index: Variant = "somtoolbox",
                 selection: Literal["mode", "global_min"] = "mode", n_jobs: int | None = None,
                 random_state: Any = None) -> None:
        self.k_range = k_range
        self.n_rounds = n_rounds
        self.n_init = n_init
        self.max_iter = max_iter
        self.index = index
        self.selection = selection
        self.n_jobs = n_jobs
        self.random_state = random_state

    def fit(self, X: Any, y: Any = None) -> CategoryDiscovery:
        """Discover the categories of the effect vectors ``X`` (n, d); ``y`` is ignored."""
        X = validate_data(self, X, dtype=np.float64, ensure_min_samples=3)
        k_values = self._check_params(len(X))
        # One seed per K, drawn up front, so the result does not depend on n_jobs.
        seeds = check_random_state(self.random_state).randint(np.iinfo(np.int32).max, size=len(k_values))
        rounds = Parallel(n_jobs=self.n_jobs, prefer="threads", return_as="generator")(  # numpy releases the GIL
            delayed(_rounds)(X, int(k), self.n_rounds, self.n_init, self.max_iter, int(seed))
            for k, seed in zip(k_values, seeds, strict=True))
        per_k = list(tracked(rounds, f"category discovery ({self.n_rounds} rounds)", unit="K value",
                             total=len(k_values)))
        scores = {variant: np.stack([r[2][variant] for r in per_k], axis=1) for variant in VARIANTS}
        self.k_values_ = k_values
        self.db_scores_ = scores
        # A NaN index (no finite ratio) never wins; argmin ties go to the smaller K.
        self.winners_ = {v: k_values[np.where(np.isnan(s), np.inf, s).argmin(axis=1)] for v, s in scores.items()}
        self.winner_counts_ = {v: np.array([(w == k).sum() for k in k_values]) for v, w in self.winners_.items()}
        score = np.where(np.isnan(scores[self.index]), np.inf, scores[self.index])
        if self.selection == "mode":
            column = int(np.argmax(self.winner_counts_[self.index]))
            round_ = int(np.argmin(score[:, column]))
        else:
            round_, column = (int(i) for i in np.unravel_index(np.argmin(score), score.shape))
        centers, labels, _ = per_k[column]
        self.n_clusters_ = int(k_values[column])
        self.best_round_ = round_
        self.cluster_centers_, self.labels_ = centers[round_], labels[round_].astype(np.int64)
        self.at_k_max_ = self.n_clusters_ == int(k_values[-1])
        if self.at_k_max_:
            warnings.warn(f"K_best = {self.n_clusters_} is the top of k_range {tuple(self.k_range)}: the data may "
                          f"hold more categories (K_best {k_best_label(self.n_clusters_, int(k_values[-1]))})",
                          UserWarning, stacklevel=2)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """The nearest prototype (Euclidean) of each vector in ``X``."""
        check_is_fitted(self, "cluster_centers_")
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return nearest_prototype(X, self.cluster_centers_)

    def _check_params(self, n_samples: int) -> np.ndarray:
        try:
            k_min, k_max = (int(k) for k in self.k_range)
        except (TypeError, ValueError):
            raise ValueError(f"k_range must be a pair of integers, got {self.k_range!r}") from None
        if not 2 <= k_min <= k_max < n_samples:
            raise ValueError(f"k_range must satisfy 2 ≤ K_min ≤ K_max < n_samples = {n_samples}, "
                             f"got {self.k_range!r}")
        for name in ("n_rounds", "n_init", "max_iter"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Integral) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.index not in VARIANTS:
            raise ValueError(f"index must be one of {VARIANTS}, got {self.index!r}")
        if self.selection not in ("mode", "global_min"):
            raise ValueError(f"selection must be 'mode' or 'global_min', got {self.selection!r}")
        return np.arange(k_min, k_max + 1)


def k_best_label(k_best: int, k_max: int) -> str:
    """K_best as a report writes it: "≥ K_max" when it is the top of the range searched, else the number."""
    return f"≥ {k_max}" if k_best >= k_max else str(k_best)


def nearest_prototype(X: np.ndarray, prototypes: np.ndarray) -> np.ndarray:
    """Index of the nearest row of ``prototypes`` (Euclidean; ties to the lower index) for each row of ``X``."""
    distances = ((np.asarray(X)[:, None, :] - np.asarray(prototypes)[None]) ** 2).sum(axis=2)
    return distances.argmin(axis=1)
