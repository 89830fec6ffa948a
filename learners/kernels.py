"""The two kernels of Hermans et al. 2011 (spec §5, paper eqs. 1–2 and §V-A), as fitted transformers.

Both are a weighted sum of per-channel distances whose weights are the inverse mean pairwise distance of
the **training** rows (``fit``), reused unchanged for test rows; the kernel is ``exp(−distance)``:

- :class:`MultichannelChi2Kernel` on concatenated histogram channels (texton, colour, SIFT):
  D_c(x, y) = ½ Σ_{k∈c} (x_k − y_k)² / (x_k + y_k) (0/0 → 0), weight w_c = 1 / A_c, A_c the mean D_c over
  distinct training pairs (the zero self-distances excluded). The paper's eq. 1 has no ½; it cancels in
  D_c / A_c, so kernel and distance are the same either way.
- :class:`EuclideanHammingKernel` on attribute vectors a = (binary part, continuous part): the Euclidean
  distance of the continuous attributes over its training mean A_E plus the Hamming distance (number of
  differing binary attributes) over its training mean A_H.

``transform(X)`` returns the kernel between the rows of ``X`` and the training rows (``output="kernel"``,
what ``SVC(kernel="precomputed")`` takes: the training Gram at fit, test × train at predict) or the
weighted distance (``output="distance"``, for ``KNeighbors*(metric="precomputed")``).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from itertools import pairwise
from typing import Any, Literal

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.metrics.pairwise import additive_chi2_kernel
from sklearn.utils.validation import check_is_fitted, validate_data

Output = Literal["kernel", "distance"]


def chi2_distances(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """½ Σ_k (x_k − y_k)² / (x_k + y_k) for every row pair of non-negative ``X`` (n, d) and ``Y`` (m, d)
    (terms with x_k + y_k = 0 count 0): scikit-learn's Cython ``additive_chi2_kernel`` is −2 × this."""
    return np.maximum(-0.5 * additive_chi2_kernel(X, Y), 0.0)  # clip −0.0 and rounding below zero


def chi2_channel_distances(X: np.ndarray, channel_sizes: Sequence[int], Y: np.ndarray | None = None
                           ) -> list[np.ndarray]:
    """:func:`chi2_distances` of each channel (columns laid side by side in ``channel_sizes``) between the rows
    of ``X`` and ``Y`` (default ``X``): what :class:`MultichannelChi2Kernel` weights."""
    X = np.asarray(X, dtype=np.float64)
    return _chi2_channels(X, X if Y is None else np.asarray(Y, dtype=np.float64), np.cumsum([0, *channel_sizes]))


def _chi2_channels(X: np.ndarray, Y: np.ndarray, bounds: np.ndarray) -> list[np.ndarray]:
    return [chi2_distances(X[:, lo:hi], Y[:, lo:hi]) for lo, hi in pairwise(bounds)]


def mean_pairwise(D: np.ndarray) -> float:
    """Mean of a square distance matrix over distinct pairs (its diagonal excluded); 0 for one row."""
    n = D.shape[0]
    return float((D.sum() - np.trace(D)) / (n * (n - 1))) if n > 1 else 0.0


def _weight(mean_distance: float) -> float:
    """1 / A, or 0 when the training rows do not differ in a channel (it then carries no information)."""
    return 1.0 / mean_distance if mean_distance > 0 else 0.0


class _TrainingWeightedKernel(TransformerMixin, BaseEstimator):
    """Shared fit/transform: per-channel distances to the training rows, weighted by 1 / (training mean)."""

    output: Output

    def _channel_distances(self, X: np.ndarray, Y: np.ndarray) -> list[np.ndarray]:
        raise NotImplementedError

    def _validate(self, X: Any, reset: bool) -> np.ndarray:
        raise NotImplementedError

    def fit(self, X: Any, y: Any = None) -> _TrainingWeightedKernel:
        """Keep the training rows and learn each channel's weight from their mean pairwise distance."""
        self.fit_transform(X)
        return self

    def fit_transform(self, X: Any, y: Any = None) -> np.ndarray:
        """``fit``, then the training rows' kernel (or distance) matrix, from the same channel distances."""
        X = self._start(X)
        return self._fit_channels(X, self._channel_distances(X, X))

    def fit_channels(self, X: Any, channels: list[np.ndarray]) -> np.ndarray:
        """``fit_transform`` given the training rows' per-channel distance matrices (e.g. sliced from
        :func:`chi2_channel_distances` of all rows, which every fold of a split shares)."""
        X = self._start(X)
        if [np.shape(D) for D in channels] != [(len(X), len(X))] * len(self._channel_distances(X[:1], X[:1])):
            raise ValueError(f"channels must be one ({len(X)}, {len(X)}) matrix per channel")
        return self._fit_channels(X, channels)

    def combine(self, channels: list[np.ndarray]) -> np.ndarray:
        """The kernel (or distance, per ``output``) from per-channel distances, with the fitted weights."""
        check_is_fitted(self, "weights_")
        return self._output(self._weighted(channels, *np.shape(channels[0])))

    def _start(self, X: Any) -> np.ndarray:
        if self.output not in ("kernel", "distance"):
            raise ValueError(f"output must be 'kernel' or 'distance', got {self.output!r}")
        X = self._validate(X, reset=True)
        self.X_fit_ = X
        return X

    def _fit_channels(self, X: np.ndarray, channels: list[np.ndarray]) -> np.ndarray:
        self.mean_distances_ = np.array([mean_pairwise(D) for D in channels])
        self.weights_ = np.array([_weight(a) for a in self.mean_distances_])
        return self._output(self._weighted(channels, len(X), len(X)))

    def _weighted(self, channels: list[np.ndarray], n: int, m: int) -> np.ndarray:
        total = np.zeros((n, m))
        for weight, D in zip(self.weights_, channels, strict=True):
            total += weight * D
        return total

    def _output(self, distance: np.ndarray) -> np.ndarray:
        return np.exp(-distance) if self.output == "kernel" else distance

    def distance(self, X: Any, Y: Any = None) -> np.ndarray:
        """Σ_c w_c D_c between the rows of ``X`` and those of ``Y`` (default: the training rows)."""
        check_is_fitted(self, "weights_")
        X = self._validate(X, reset=False)
        Y = self.X_fit_ if Y is None else self._validate(Y, reset=False)
        return self._weighted(self._channel_distances(X, Y), len(X), len(Y))

    def kernel(self, X: Any, Y: Any = None) -> np.ndarray:
        """exp(−distance) between the rows of ``X`` and those of ``Y`` (default: the training rows)."""
        return np.exp(-self.distance(X, Y))

    def transform(self, X: Any) -> np.ndarray:
        """Kernel (or distance, per ``output``) between the rows of ``X`` and the training rows."""
        return self._output(self.distance(X))


class MultichannelChi2Kernel(_TrainingWeightedKernel):
    """exp(−Σ_c D_c / A_c) on histogram channels laid side by side in ``X`` (see the module docstring).

    Parameters
    ----------
    channel_sizes : the number of columns of each channel, in order (Hermans: texton 256, colour 432,
        SIFT 512); ``X`` has their sum of columns. None: one channel, all columns.
    output : "kernel" (exp(−distance), for SVMs) or "distance" (for kNN).

    Attributes
    ----------
    X_fit_ : the training rows; mean_distances_ : (n_channels,) A_c; weights_ : 1 / A_c (0 when A_c = 0).
    """

    def __init__(self, channel_sizes: Sequence[int] | None = None, output: Output = "kernel") -> None:
        self.channel_sizes = channel_sizes
        self.output = output

    def _validate(self, X: Any, reset: bool) -> np.ndarray:
        X = validate_data(self, X, dtype=np.float64, reset=reset)
        if reset:
            sizes = [X.shape[1]] if self.channel_sizes is None else list(self.channel_sizes)
            if not sizes or any(not isinstance(s, numbers.Integral) or s < 1 for s in sizes) \
                    or sum(sizes) != X.shape[1]:
                raise ValueError(f"channel_sizes {self.channel_sizes!r} must be positive integers summing to the "
                                 f"{X.shape[1]} columns of X")
            self.channel_bounds_ = np.cumsum([0, *sizes])
        if (X < 0).any():
            raise ValueError("the χ² kernel needs non-negative features (histograms)")
        return X

    def _channel_distances(self, X: np.ndarray, Y: np.ndarray) -> list[np.ndarray]:
        return _chi2_channels(X, Y, self.channel_bounds_)


class EuclideanHammingKernel(_TrainingWeightedKernel):
    """exp(−‖a_c − a'_c‖ / A_E − Hamming(a_b, a'_b) / A_H) on attribute vectors (paper §V-A).

    Parameters
    ----------
    n_continuous : how many of the last columns are real-valued (Hermans: height, width, weight); the
        columns before them are binary (0/1; test rows may hold predicted 0/1 values).
    output : "kernel" or "distance".

    Attributes
    ----------
    X_fit_ : the training rows; mean_distances_ : (A_H, A_E); weights_ : their inverses (0 when one is 0).
    """

    def __init__(self, n_continuous: int = 3, output: Output = "kernel") -> None:
        self.n_continuous = n_continuous
        self.output = output

    def _validate(self, X: Any, reset: bool) -> np.ndarray:
        X = validate_data(self, X, dtype=np.float64, reset=reset)
        if reset and not (isinstance(self.n_continuous, numbers.Integral) and 0 <= self.n_continuous <= X.shape[1]):
            raise ValueError(f"n_continuous must be an integer from 0 to {X.shape[1]}, got {self.n_continuous!r}")
        return X

    def _channel_distances(self, X: np.ndarray, Y: np.ndarray) -> list[np.ndarray]:
        split, empty = X.shape[1] - self.n_continuous, np.zeros((len(X), len(Y)))
        binary = cdist(X[:, :split] > 0.5, Y[:, :split] > 0.5, "hamming") * split if split else empty
        continuous = cdist(X[:, split:], Y[:, split:]) if self.n_continuous else empty
        return [binary, continuous]
