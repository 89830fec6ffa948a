"""The multichannel χ² and Euclidean + Hamming kernels (learners.kernels) against their per-pair formulas."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.pipeline import make_pipeline
from sklearn.svm import SVC
from sklearn.utils.estimator_checks import (
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
)

from learners.kernels import EuclideanHammingKernel, MultichannelChi2Kernel, chi2_channel_distances

SIZES = (6, 4, 5)


def histograms(n: int, seed: int = 0, sizes: tuple[int, ...] = SIZES) -> np.ndarray:
    """``n`` rows of L1-normalised histograms per channel, with empty bins (0/0 terms) in both rows of some pairs."""
    rng = np.random.default_rng(seed)
    channels = []
    for size in sizes:
        H = rng.dirichlet(np.full(size, 0.5), size=n)
        H[:, 0] = 0.0  # empty in every row
        H[rng.uniform(size=H.shape) < 0.2] = 0.0
        H[H.sum(axis=1) == 0, 1] = 1.0
        channels.append(H / H.sum(axis=1, keepdims=True))
    return np.hstack(channels)


def pair_chi2(x: np.ndarray, y: np.ndarray) -> float:
    """½ Σ (x − y)² / (x + y) over the bins where x + y > 0, one pair at a time."""
    return 0.5 * sum((a - b) ** 2 / (a + b) for a, b in zip(x, y, strict=True) if a + b > 0)


def per_pair_distance(train: np.ndarray, X: np.ndarray, sizes: tuple[int, ...] = SIZES) -> np.ndarray:
    """Σ_c D_c / A_c with A_c the mean D_c over the distinct pairs of ``train``: the paper's eqs. 1 and 2."""
    bounds = np.cumsum([0, *sizes])
    out = np.zeros((len(X), len(train)))
    for lo, hi in pairwise(bounds):
        pairs = [pair_chi2(train[i, lo:hi], train[j, lo:hi]) for i in range(len(train)) for j in range(len(train))
                 if i != j]
        mean = np.mean(pairs)
        out += np.array([[pair_chi2(x[lo:hi], t[lo:hi]) for t in train] for x in X]) / mean
    return out


def test_chi2_kernel_matches_the_per_pair_formula() -> None:
    train, test = histograms(9), histograms(4, seed=1)
    kernel = MultichannelChi2Kernel(SIZES).fit(train)
    expected = per_pair_distance(train, test)
    assert np.allclose(kernel.distance(test), expected, rtol=1e-12, atol=1e-12)
    assert np.allclose(kernel.transform(test), np.exp(-expected), rtol=1e-12, atol=1e-12)
    assert np.allclose(kernel.transform(train), np.exp(-per_pair_distance(train, train)), rtol=1e-12, atol=1e-12)
    gram = MultichannelChi2Kernel(SIZES).fit_transform(train)
    assert np.allclose(gram, kernel.transform(train), rtol=0, atol=1e-15) and np.allclose(np.diag(gram), 1.0)
    distance = MultichannelChi2Kernel(SIZES, output="distance").fit(train)
    assert np.allclose(distance.transform(test), expected, rtol=1e-12, atol=1e-12)


def test_chi2_kernel_is_positive_semidefinite_on_histograms() -> None:
    X = histograms(60, seed=2)
    gram = MultichannelChi2Kernel(SIZES).fit_transform(X)
    assert np.allclose(gram, gram.T) and np.linalg.eigvalsh(gram).min() > -1e-10
    whole = MultichannelChi2Kernel().fit_transform(X)  # one channel over all columns
    assert np.linalg.eigvalsh(whole).min() > -1e-10


def test_channel_weights_come_from_the_training_rows_only() -> None:
    train, test = histograms(12, seed=3), 3 * histograms(5, seed=4)  # test rows far from the training ones
    kernel = MultichannelChi2Kernel(SIZES).fit(train)
    before = kernel.weights_.copy()
    kernel.transform(test)
    assert np.array_equal(kernel.weights_, before)
    bounds = np.cumsum([0, *SIZES])
    for c, (lo, hi) in enumerate(pairwise(bounds)):
        pairs = [pair_chi2(train[i, lo:hi], train[j, lo:hi]) for i in range(12) for j in range(12) if i != j]
        assert kernel.weights_[c] == pytest.approx(1 / np.mean(pairs), rel=1e-12)
    pooled = MultichannelChi2Kernel(SIZES).fit(np.vstack([train, test]))
    assert not np.allclose(pooled.weights_, before)  # the test rows would have changed them


def test_a_channel_constant_in_training_gets_no_weight() -> None:
    X = histograms(5, seed=5)
    X[:, :SIZES[0]] = X[0, :SIZES[0]]
    kernel = MultichannelChi2Kernel(SIZES).fit(X)
    assert kernel.weights_[0] == 0 and kernel.mean_distances_[0] == 0 and (kernel.weights_[1:] > 0).all()


def test_chi2_kernel_refuses_bad_input() -> None:
    with pytest.raises(ValueError, match="summing to the 15 columns"):
        MultichannelChi2Kernel((6, 4)).fit(histograms(3))
    with pytest.raises(ValueError, match="non-negative"):
        MultichannelChi2Kernel(SIZES).fit(-histograms(3))
    with pytest.raises(ValueError, match="output must be"):
        MultichannelChi2Kernel(SIZES, output="gram").fit(histograms(3))
    with pytest.raises(NotFittedError):
        MultichannelChi2Kernel(SIZES).transform(histograms(3))
    with pytest.raises(ValueError, match="features"):
        MultichannelChi2Kernel(SIZES).fit(histograms(3)).transform(histograms(3)[:, :10])


def test_euclidean_hamming_kernel_matches_its_formula() -> None:
    rng = np.random.default_rng(6)
    train = np.hstack([rng.integers(0, 2, (10, 5)), rng.normal(0, 10, (10, 3))])
    test = np.hstack([rng.integers(0, 2, (4, 5)), rng.normal(0, 10, (4, 3))])
    kernel = EuclideanHammingKernel(n_continuous=3).fit(train)

    def hamming(a: np.ndarray, b: np.ndarray) -> float:
        return float(sum(x != y for x, y in zip(a[:5], b[:5], strict=True)))

    def euclid(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.sqrt(sum((x - y) ** 2 for x, y in zip(a[5:], b[5:], strict=True))))

    A_H = np.mean([hamming(a, b) for i, a in enumerate(train) for j, b in enumerate(train) if i != j])
    A_E = np.mean([euclid(a, b) for i, a in enumerate(train) for j, b in enumerate(train) if i != j])
    expected = np.array([[euclid(x, t) / A_E + hamming(x, t) / A_H for t in train] for x in test])
    assert np.allclose(kernel.mean_distances_, [A_H, A_E], rtol=1e-12)
    assert np.allclose(kernel.transform(test), np.exp(-expected), rtol=1e-12)
    assert np.allclose(EuclideanHammingKernel(3, output="distance").fit(train).transform(test), expected, rtol=1e-12)
    only_binary = EuclideanHammingKernel(n_continuous=0).fit(train[:, :5])
    assert np.allclose(only_binary.distance(test[:, :5]), [[hamming(x, t) / A_H for t in train] for x in test])
    with pytest.raises(ValueError, match="n_continuous must be an integer from 0 to 8"):
        EuclideanHammingKernel(n_continuous=9).fit(train)


def test_kernel_feeds_a_precomputed_svm_in_a_pipeline() -> None:
    rng = np.random.default_rng(7)
    alpha = np.array([5.0, 5.0, 5.0, 0.5, 0.5, 0.5])
    X = np.vstack([rng.dirichlet(alpha, size=20), rng.dirichlet(alpha[::-1], size=20)])
    y = np.repeat([0, 1], 20)
    model = make_pipeline(MultichannelChi2Kernel((6,)), SVC(kernel="precomputed")).fit(X[::2], y[::2])
    assert model.score(X[1::2], y[1::2]) >= 0.9  # the test rows' kernel against the training rows
    assert np.array_equal(clone(model).fit(X[::2], y[::2]).predict(X), model.predict(X))


@pytest.mark.parametrize("estimator", [MultichannelChi2Kernel(SIZES), EuclideanHammingKernel()])
@pytest.mark.parametrize("check", [
    check_parameters_default_constructible, check_no_attributes_set_in_init, check_get_params_invariance,
    check_set_params,
])
def test_sklearn_parameter_checks(estimator, check) -> None:
    # Only the parameter checks apply: the generic checks feed negative features, which χ² refuses.
    check(type(estimator).__name__, estimator)


def test_fitting_on_sliced_channel_distances_is_fitting_on_the_rows() -> None:
    X = histograms(15, seed=9)
    train, test = np.arange(10), np.arange(10, 15)
    channels = chi2_channel_distances(X, SIZES)
    sliced = MultichannelChi2Kernel(SIZES)
    gram = sliced.fit_channels(X[train], [D[np.ix_(train, train)] for D in channels])
    direct = MultichannelChi2Kernel(SIZES).fit(X[train])
    assert np.allclose(gram, direct.transform(X[train]), rtol=1e-12) and np.allclose(sliced.weights_, direct.weights_)
    assert np.allclose(sliced.combine([D[np.ix_(test, train)] for D in channels]), direct.transform(X[test]))
    with pytest.raises(ValueError, match=r"one \(10, 10\) matrix per channel"):
        sliced.fit_channels(X[train], channels)
