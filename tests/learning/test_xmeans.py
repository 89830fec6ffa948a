"""X-means: the BIC of spec §7.5 by hand, the number of well-separated blobs found, seeding, the validity vote."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from learners.xmeans import XMeans, bic, lloyd, validity_vote


def blobs(k: int, seed: int, n: int = 64, d: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-10, 10, size=(k, d))
    return np.concatenate([c + 0.3 * rng.normal(size=(n // k, d)) for c in centres])


def test_bic_by_hand() -> None:
    X = np.array([[0.0, 0.0], [0.0, 2.0], [5.0, 0.0], [5.0, 1.0], [6.0, 0.0]])
    labels = np.array([0, 0, 1, 1, 1])
    centers = np.array([[0.0, 1.0], [16 / 3, 1 / 3]])
    R, M, K = 5, 2, 2
    variance = (1 + 1 + (1 / 9 + 1 / 9) + (1 / 9 + 4 / 9) + (4 / 9 + 1 / 9)) / (R - K)
    likelihood = sum(-n / 2 * math.log(2 * math.pi) - n * M / 2 * math.log(variance) - (n - K) / 2
                     + n * math.log(n) - n * math.log(R) for n in (2, 3))
    assert math.isclose(bic(X, labels, centers), likelihood - ((K - 1) + M * K + 1) / 2 * math.log(R))
    assert bic(X[:2], labels[:2], centers) == -math.inf  # R ≤ K: no variance estimate


def test_lloyd_converges_from_given_centres() -> None:
    X = blobs(3, 0)
    labels, centers = lloyd(X, X[[0, 25, 50]])
    assert len(np.unique(labels)) == 3
    np.testing.assert_allclose(centers, [X[labels == k].mean(axis=0) for k in range(3)])


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_finds_the_number_of_well_separated_blobs(k: int) -> None:
    found = [XMeans(k_max=10, random_state=seed).fit(blobs(k, seed)).n_clusters_ for seed in range(5)]
    assert found == [k] * 5


def test_seeded_and_predicts_its_clusters() -> None:
    X = blobs(4, 1)
    a, b = XMeans(random_state=3).fit(X), XMeans(random_state=3).fit(X)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    np.testing.assert_array_equal(a.predict(X), a.labels_)
    assert a.history_[0][0] == 1 and a.bic_ == max(score for _, score in a.history_)
    assert XMeans(k_max=2, random_state=0).fit(X).n_clusters_ <= 2
    with pytest.raises(ValueError):
        XMeans(k_min=3, k_max=2).fit(X)


def test_validity_vote_picks_the_blobs() -> None:
    labels = validity_vote(blobs(3, 2), k_max=6, random_state=0, n_init=2)
    assert len(np.unique(labels)) == 3


@parametrize_with_checks([XMeans(k_max=4, random_state=0)])
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)
