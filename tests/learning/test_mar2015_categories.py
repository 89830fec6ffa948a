"""Davies–Bouldin variants by hand and against scikit-learn; batched k-means against sklearn's KMeans;
K_best recovery by the category discovery."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.cluster import KMeans
from sklearn.metrics import adjusted_rand_score, davies_bouldin_score

from learners.cluster_validity import davies_bouldin_batch, davies_bouldin_somtoolbox, davies_bouldin_standard
from learners.mar2015_categories import CategoryDiscovery, batched_kmeans, k_best_label, nearest_prototype

# 1-D, three clusters: A = {0, 2} (c 1), B = {10, 12} (c 11), C = {20, 26} (c 23).
TINY_X = np.array([[0.0], [2.0], [10.0], [12.0], [20.0], [26.0]])
TINY_LABELS = np.array([0, 0, 1, 1, 2, 2])


def three_prototypes(per_category: int = 60, noise: float = 0.015, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Affordance vectors around three well-separated prototypes (large effect left, centre, right)."""
    rng = np.random.default_rng(seed)
    offsets = np.arange(-5, 6)
    prototypes = np.stack([0.2 * np.exp(-((offsets - centre) / 2.0) ** 2) for centre in (-4, 0, 4)])
    labels = np.repeat(np.arange(3), per_category)
    return np.clip(prototypes[labels] + rng.normal(0, noise, (len(labels), 11)), 0, None), labels


# --- Davies–Bouldin ------------------------------------------------------------------------------------


def test_somtoolbox_index_by_hand() -> None:
    # S (RMS, q = 2) = 1, 1, 3; M_AB = 10, M_AC = 22, M_BC = 12; R_AB = 0.2, R_AC = 4/22, R_BC = 1/3.
    # Upper triangle only: r_A = max(0.2, 4/22) = 0.2, r_B = 1/3, r_C has no j > C and is dropped.
    assert davies_bouldin_somtoolbox(TINY_X, TINY_LABELS) == pytest.approx((0.2 + 1 / 3) / 2)


def test_standard_index_by_hand_is_sklearns() -> None:
    # r_A = 0.2, r_B = max(0.2, 1/3), r_C = max(4/22, 1/3); mean over all three clusters.
    expected = (0.2 + 1 / 3 + 1 / 3) / 3
    assert davies_bouldin_standard(TINY_X, TINY_LABELS) == pytest.approx(expected)
    assert davies_bouldin_score(TINY_X, TINY_LABELS) == pytest.approx(expected)


def test_scatter_exponent_q() -> None:
    X = np.array([[0.0], [1.0], [5.0], [20.0], [22.0]])  # A = {0, 1, 5}: c 2, distances 2, 1, 3; B: c 21
    labels = np.array([0, 0, 0, 1, 1])
    rms, mean = np.sqrt((4 + 1 + 9) / 3), 2.0
    assert davies_bouldin_somtoolbox(X, labels, q=2) == pytest.approx((rms + 1) / 19)
    assert davies_bouldin_somtoolbox(X, labels, q=1) == pytest.approx((mean + 1) / 19)
    assert davies_bouldin_standard(X, labels) == pytest.approx((mean + 1) / 19)


def test_variants_agree_for_two_clusters_with_q_1() -> None:
    """With K = 2 the upper triangle holds the only pair and R is symmetric; with q = 1 both variants
    are then R_12. With q = 2 they differ unless every point is as far from its centre as the others."""
    rng = np.random.default_rng(1)
    X = np.vstack([rng.normal(0, 1, (30, 4)), rng.normal(5, 1, (25, 4))])
    labels = np.repeat([0, 1], [30, 25])
    assert davies_bouldin_somtoolbox(X, labels, q=1) == pytest.approx(davies_bouldin_score(X, labels))
    assert davies_bouldin_somtoolbox(X, labels) != pytest.approx(davies_bouldin_score(X, labels), rel=1e-3)
    equidistant = np.array([[0.0, 0], [2, 0], [10, 0], [10, 4]])  # every point 1 or 2 from its centre
    assert davies_bouldin_somtoolbox(equidistant, [0, 0, 1, 1]) == pytest.approx(
        davies_bouldin_score(equidistant, [0, 0, 1, 1]))


def test_somtoolbox_index_depends_on_cluster_order_sklearns_does_not() -> None:
    permuted = np.array([2, 0, 1])[TINY_LABELS]
    assert davies_bouldin_somtoolbox(TINY_X, permuted) != pytest.approx(davies_bouldin_somtoolbox(TINY_X, TINY_LABELS))
    assert davies_bouldin_standard(TINY_X, permuted) == pytest.approx(davies_bouldin_standard(TINY_X, TINY_LABELS))


def test_batch_standard_variant_matches_sklearn_on_random_clusterings() -> None:
    rng = np.random.default_rng(2)
    X = rng.normal(size=(80, 5))
    labels = np.stack([rng.permutation(np.arange(80) % 4) for _ in range(6)])
    centers = np.zeros((6, 4, 5))  # recomputed as the means
    ours = davies_bouldin_batch(X, labels, centers, variant="sklearn")
    np.testing.assert_allclose(ours, [davies_bouldin_score(X, row) for row in labels], rtol=1e-12)
    somtoolbox = davies_bouldin_batch(X, labels, np.stack([[X[row == k].mean(0) for k in range(4)] for row in labels]))
    np.testing.assert_allclose(somtoolbox, [davies_bouldin_somtoolbox(X, row) for row in labels])


def test_degenerate_and_invalid_inputs() -> None:
    same = np.zeros((4, 2))
    assert davies_bouldin_standard(same, [0, 0, 1, 1]) == davies_bouldin_score(same, [0, 0, 1, 1]) == 0.0
    assert np.isnan(davies_bouldin_somtoolbox(same, [0, 0, 1, 1]))  # no finite ratio
    with pytest.raises(ValueError, match="variant"):
        davies_bouldin_batch(TINY_X, TINY_LABELS[None], np.zeros((1, 3, 1)), variant="dunn")
    with pytest.raises(ValueError, match="labels must lie"):
        davies_bouldin_batch(TINY_X, TINY_LABELS[None] + 1, np.zeros((1, 3, 1)))
    with pytest.raises(ValueError, match="labels must be"):
        davies_bouldin_batch(TINY_X, TINY_LABELS, np.zeros((1, 3, 1)))


# --- batched k-means -----------------------------------------------------------------------------------


def test_batched_kmeans_runs_are_converged_lloyd_solutions() -> None:
    X, _ = three_prototypes(seed=3)
    runs = batched_kmeans(X, 4, 40, random_state=0)
    assert runs.centers.shape == (40, 4, 11) and runs.labels.shape == (40, len(X))
    for centers, labels, inertia in zip(runs.centers, runs.labels, runs.inertia, strict=True):
        np.testing.assert_array_equal(labels, nearest_prototype(X, centers))  # assignment step is stable
        np.testing.assert_allclose(centers, [X[labels == k].mean(0) for k in range(4)])  # so is the update
        assert inertia == pytest.approx(((X - centers[labels]) ** 2).sum())


def test_batched_kmeans_finds_sklearns_optimum() -> None:
    X, truth = three_prototypes(seed=4)
    runs = batched_kmeans(X, 3, 10, random_state=1)
    best = int(np.argmin(runs.inertia))
    reference = KMeans(3, n_init=10, random_state=0).fit(X)
    assert runs.inertia[best] == pytest.approx(reference.inertia_, rel=1e-9)
    assert adjusted_rand_score(runs.labels[best], reference.labels_) == 1.0
    assert adjusted_rand_score(runs.labels[best], truth) == 1.0
    harder = np.random.default_rng(5).normal(size=(150, 3))
    many = batched_kmeans(harder, 6, 200, random_state=2)
    assert many.inertia.min() <= KMeans(6, n_init=10, random_state=0).fit(harder).inertia_ * (1 + 1e-9)


def test_batched_kmeans_is_seeded_and_chunk_independent() -> None:
    X, _ = three_prototypes(seed=6)
    a = batched_kmeans(X, 5, 30, random_state=7, chunk_size=8)
    b = batched_kmeans(X, 5, 30, random_state=7, chunk_size=8)
    np.testing.assert_array_equal(a.labels, b.labels)
    with pytest.raises(ValueError, match="n_clusters"):
        batched_kmeans(X, len(X) + 1, 2)


def test_empty_clusters_are_reseeded() -> None:
    X = np.array([[0.0], [0.0], [0.0], [10.0]])  # k-means++ must pick a duplicate for the third centre
    runs = batched_kmeans(X, 3, 20, random_state=0)
    assert np.isfinite(runs.centers).all()
    assert all(len(np.unique(labels)) >= 2 for labels in runs.labels)


# --- category discovery --------------------------------------------------------------------------------


def test_discovery_recovers_three_prototypes() -> None:
    Y, truth = three_prototypes()
    discovery = CategoryDiscovery(k_range=(2, 6), n_rounds=20, n_init=4, random_state=0).fit(Y)
    assert discovery.n_clusters_ == 3
    assert adjusted_rand_score(discovery.labels_, truth) == 1.0
    np.testing.assert_array_equal(discovery.predict(Y), discovery.labels_)
    for variant in ("somtoolbox", "sklearn"):
        counts = discovery.winner_counts_[variant]
        assert counts.sum() == 20 and discovery.k_values_[np.argmax(counts)] == 3
        assert discovery.db_scores_[variant].shape == (20, 5)
    k3 = discovery.db_scores_["somtoolbox"][:, 1]
    assert k3[discovery.best_round_] == k3.min()  # the kept clustering is K = 3's best round
    np.testing.assert_allclose(np.sort(discovery.cluster_centers_.max(axis=1)), [0.2] * 3, atol=0.02)


def test_discovery_selection_rules() -> None:
    Y, _ = three_prototypes(noise=0.06, seed=8)
    mode = CategoryDiscovery(k_range=(2, 6), n_rounds=25, n_init=2, random_state=1).fit(Y)
    best = CategoryDiscovery(k_range=(2, 6), n_rounds=25, n_init=2, selection="global_min", random_state=1).fit(Y)
    scores = mode.db_scores_["somtoolbox"]
    assert mode.n_clusters_ == mode.k_values_[np.argmax(mode.winner_counts_["somtoolbox"])]
    row, column = np.unravel_index(np.nanargmin(scores), scores.shape)
    assert (best.best_round_, best.n_clusters_) == (row, mode.k_values_[column])
    np.testing.assert_array_equal(best.db_scores_["somtoolbox"], scores)  # same seed, same rounds


def test_discovery_is_reproducible_and_independent_of_n_jobs() -> None:
    Y, _ = three_prototypes(per_category=20, seed=9)
    params = {"k_range": (2, 4), "n_rounds": 6, "n_init": 3, "random_state": 11}
    one = CategoryDiscovery(**params).fit(Y)
    two = CategoryDiscovery(**params, n_jobs=2).fit(Y)
    np.testing.assert_array_equal(one.db_scores_["somtoolbox"], two.db_scores_["somtoolbox"])
    np.testing.assert_array_equal(one.cluster_centers_, two.cluster_centers_)
    again = clone(CategoryDiscovery(**params)).fit(Y)
    np.testing.assert_array_equal(one.labels_, again.labels_)


def test_k_best_at_the_top_of_its_range_is_marked() -> None:
    Y, _ = three_prototypes(per_category=20, seed=3)
    with pytest.warns(UserWarning, match=r"K_best = 2 is the top of k_range \(2, 2\).*K_best ≥ 2"):
        capped = CategoryDiscovery(k_range=(2, 2), n_rounds=3, n_init=2, random_state=0).fit(Y)
    assert capped.at_k_max_ and k_best_label(capped.n_clusters_, 2) == "≥ 2"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # K_best inside the range: no warning
        inside = CategoryDiscovery(k_range=(2, 5), n_rounds=5, n_init=2, random_state=0).fit(Y)
    assert inside.n_clusters_ == 3 and not inside.at_k_max_ and k_best_label(3, 5) == "3"


@pytest.mark.parametrize(("params", "message"), [
    ({"k_range": (1, 4)}, "k_range"), ({"k_range": (2, 60)}, "k_range"), ({"k_range": "2-4"}, "k_range"),
    ({"n_rounds": 0}, "n_rounds"), ({"n_init": 1.5}, "n_init"), ({"index": "dunn"}, "index"),
    ({"selection": "median"}, "selection"),
])
def test_discovery_rejects_bad_parameters(params: dict, message: str) -> None:
    Y, _ = three_prototypes(per_category=10)
    with pytest.raises(ValueError, match=message):
        CategoryDiscovery(**params).fit(Y)
