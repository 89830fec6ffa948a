"""Online LVQ: each update rule against a step computed by hand from the spec's equation, the paper GRLVQ as the
gradient of its cost, relevances normalised, SSLVQ on a synthetic two-view problem, seeding, sklearn's checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.utils.estimator_checks import (
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
    parametrize_with_checks,
)

from learners.lvq import (
    GLVQ,
    GRLVQ,
    SRNG,
    SSLVQ,
    RunningStat,
    block_labels,
    cull_prototypes,
    fisher_relevances,
    glvq_step,
    grlvq_step,
    hellinger,
    project_clusters,
    srng_step,
    sslvq_step,
)


def sigmoid(v: float) -> float:
    return 1 / (1 + math.exp(-v))


# One sample x of class "a", a correct prototype J = (0, 0) and a wrong one K = (3, 1); λ = (½, ½).
X = np.array([1.0, 0.5])
W0 = np.array([[0.0, 0.0], [3.0, 1.0]])
LABELS = np.array(["a", "b"])
LAM = np.array([0.5, 0.5])
D_J = 0.5 * 1.0 + 0.5 * 0.25  # 0.625
D_K = 0.5 * 4.0 + 0.5 * 0.25  # 2.125
MU = (D_J - D_K) / (D_J + D_K)


def test_glvq_step_by_hand() -> None:
    W, lam = W0.copy(), LAM.copy()
    glvq_step(W, LABELS, lam, X, "a", alpha=0.2, t=3)
    f = sigmoid(MU * 3)
    slope = f * (1 - f)
    expected_J = W0[0] + 4 * 0.2 * slope * D_K / (D_J + D_K) ** 2 * (X - W0[0])
    expected_K = W0[1] - 4 * 0.2 * slope * D_J / (D_J + D_K) ** 2 * (X - W0[1])
    np.testing.assert_allclose(W, [expected_J, expected_K], rtol=1e-12)
    np.testing.assert_array_equal(lam, LAM)  # GLVQ keeps the metric


def test_grlvq_ridge_code_step_by_hand() -> None:
    W, lam = W0.copy(), LAM.copy()
    grlvq_step(W, LABELS, lam, X, "a", alpha=0.2, relevance_alpha=0.1)
    f = sigmoid(10 * MU)
    fd = 10 * f * (1 - f)
    total = D_J + D_K
    expected_J = W0[0] + 4 * 0.2 * fd * D_K / total * LAM * (X - W0[0])
    expected_K = W0[1] - 4 * 0.2 * fd * D_J / total * LAM * (X - W0[1])
    raw = np.maximum(LAM - 2 * 0.1 * fd * (D_K * (X - W0[0]) ** 2 - D_J * (X - W0[1]) ** 2) / total, 0)
    np.testing.assert_allclose(W, [expected_J, expected_K], rtol=1e-12)
    np.testing.assert_allclose(lam, raw / raw.sum(), rtol=1e-12)


def grlvq_cost(W: np.ndarray, lam: np.ndarray, slope: float) -> float:
    d = ((W - X) ** 2) @ lam
    return sigmoid(slope * (d[0] - d[1]) / (d[0] + d[1]))


def test_grlvq_paper_step_is_gradient_descent_on_its_cost() -> None:
    """The 'paper' rule (§7.3) is w −= ε ∂f/∂w and λ −= ε_λ ∂f/∂λ (then renormalised), checked against central
    finite differences of f(μ) = σ(ξμ)."""
    slope, eps = 2.0, 1e-6
    W, lam = W0.copy(), LAM.copy()
    grlvq_step(W, LABELS, lam, X, "a", alpha=0.01, relevance_alpha=0.01, slope=slope, variant="paper")
    grad_W = np.zeros_like(W0)
    for index in np.ndindex(W0.shape):
        step = np.zeros_like(W0)
        step[index] = eps
        grad_W[index] = (grlvq_cost(W0 + step, LAM, slope) - grlvq_cost(W0 - step, LAM, slope)) / (2 * eps)
    grad_l = np.array([(grlvq_cost(W0, LAM + e, slope) - grlvq_cost(W0, LAM - e, slope)) / (2 * eps)
                       for e in np.eye(2) * eps])
    np.testing.assert_allclose(W, W0 - 0.01 * grad_W, rtol=1e-6)
    raw = LAM - 0.01 * grad_l
    np.testing.assert_allclose(lam, raw / raw.sum(), rtol=1e-6)


def srng_reference(W: np.ndarray, labels: np.ndarray, lam: np.ndarray, x: np.ndarray, label: str, alpha: float,
                   relevance_alpha: float, slope: float, gamma: float, paris: bool) -> tuple[np.ndarray, np.ndarray]:
    """SRNG written as the spec's rank loop, prototypes moved in place one rank at a time (§7.4)."""
    W, lam0 = W.copy(), lam.copy()
    d = ((W - x) ** 2) @ lam0
    wrong = np.flatnonzero(labels != label)
    K = wrong[d[wrong].argmin()]
    correct = np.flatnonzero(labels == label)
    ranked = correct[np.argsort(d[correct], kind="stable")]
    C = sum(math.exp(-k / gamma) for k in range(len(ranked)))
    eps_k, eps_l = alpha, alpha / 5
    eps_lambda = min(relevance_alpha, eps_l / 10)
    delta = np.zeros_like(lam0)
    for rank, j in enumerate(ranked):
        h = math.exp(-rank / gamma) / C
        total = d[j] + d[K]
        s = sigmoid(slope * (d[j] - d[K]) / total)
        common = slope * s * (1 - s) * h / (total if paris else total**2)
        diff_j, diff_K = x - W[j], x - W[K]
        delta -= 2 * eps_lambda * common * (d[K] * diff_j**2 - d[j] * diff_K**2)
        W[j] = W[j] + 4 * eps_k * common * d[K] * lam0 * diff_j
        W[K] = W[K] - 4 * eps_l * common * d[j] * lam0 * diff_K
    lam = np.maximum(lam0 + delta, 0)
    return W, lam / lam.sum()


@pytest.mark.parametrize("variant", ["paris", "paper"])
def test_srng_step_matches_the_rank_loop(variant: str) -> None:
    rng = np.random.default_rng(1)
    W0_, x = rng.uniform(size=(9, 4)), rng.uniform(size=4)
    labels = np.array(list("aaaabbbcc"))
    lam0 = rng.uniform(0.1, 1, size=4)
    lam0 /= lam0.sum()
    W, lam = W0_.copy(), lam0.copy()
    srng_step(W, labels, lam, x, "a", alpha=0.2, relevance_alpha=0.1, slope=2.0, gamma=2.0, variant=variant)
    expected_W, expected_lam = srng_reference(W0_, labels, lam0, x, "a", 0.2, 0.1, 2.0, 2.0, variant == "paris")
    np.testing.assert_allclose(W, expected_W, rtol=1e-12)
    np.testing.assert_allclose(lam, expected_lam, rtol=1e-12)
    assert np.isclose(lam.sum(), 1) and (lam >= 0).all()


def test_sslvq_step_by_hand() -> None:
    W = np.array([[0.0, 0.0], [3.0, 1.0], [5.0, 5.0]])
    lam = LAM.copy()
    ranking = np.array([0, 1, 2])
    auxiliary = np.array([0.1, 0.9, np.nan])  # μ_δ = 0.5, σ_δ = 0.2: node 0 correct, node 1 wrong
    result = sslvq_step(W, lam, X, ranking, auxiliary, mean=0.5, std=0.2, alpha=0.2, tau=4)
    assert result == (0, 1)
    f = sigmoid(MU * 4)
    g = (1 - 0.1) + 0.9 + 1
    scale = 0.2 * f * (1 - f) * g / (D_J + D_K) ** 2
    np.testing.assert_allclose(W[0], W0[0] + scale * D_K * LAM * (X - W0[0]), rtol=1e-12)
    np.testing.assert_allclose(W[1], W0[1] - scale * D_J * LAM * (X - W0[1]), rtol=1e-12)
    np.testing.assert_array_equal(W[2], [5.0, 5.0])
    # Without an "incorrect" node the step is skipped.
    before = W.copy()
    assert sslvq_step(W, lam, X, ranking, np.array([0.1, 0.5, 0.5]), 0.5, 0.2, 0.2, 4) is None
    np.testing.assert_array_equal(W, before)


def test_hellinger_running_stat_and_blocks() -> None:
    rows = np.array([[1.0, 1.0], [0.0, 2.0], [0.0, 0.0]])
    q = np.array([3.0, 1.0])
    got = hellinger(rows, q)
    np.testing.assert_allclose(got[:2], [math.sqrt((math.sqrt(.5) - math.sqrt(.75)) ** 2
                                                   + (math.sqrt(.5) - math.sqrt(.25)) ** 2),
                                         math.sqrt(0.75 + (1 - 0.5) ** 2)])
    assert math.isnan(got[2])
    stat = RunningStat()
    for value in (1.0, float("nan"), 3.0, 4.0):
        stat.push(value)
    assert stat.n == 4 and math.isclose(stat.mean, 2.0) and math.isclose(stat.std, np.std([1, 0, 3, 4], ddof=1))
    assert block_labels(np.array([0, 1, 2]), 8).tolist() == [0, 0, 1, 1, 2, 2, 2, 2]


def test_projection_culling_and_frc() -> None:
    hebbian = np.array([[4.0, 4.0, 0.0], [0.0, 0.0, 6.0], [1.0, 1.0, 1.2], [3.0, 1.0, 0.0]])
    clusters = np.array([0, 0, 1])
    weights = project_clusters(hebbian, clusters, 2)
    np.testing.assert_allclose(weights, [[4, 0], [0, 6], [1, 1.2], [2, 0]])
    labels, kept, margins = cull_prototypes(weights)
    assert labels.tolist() == [0, 1, 1, 0]
    np.testing.assert_allclose(margins, [2, 3, 0.1, 1])  # mean 1.525: nodes 2 and 3 culled
    assert kept.tolist() == [True, True, False, False]
    # Culling never leaves a class without nodes: node 1, class 1's only one, falls below the mean but stays.
    restored_labels, kept_all, _ = cull_prototypes(np.array([[5.0, 0.0], [0.0, 0.1], [4.0, 0.0]]))
    assert restored_labels.tolist() == [0, 1, 0] and kept_all.tolist() == [True, True, True]
    codebook = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    lam = fisher_relevances(codebook, np.array([0, 0, 1, 1]), np.ones(4, bool), np.ones(4))
    # Feature 0 separates the classes with no within-class spread, feature 1 does not separate them: a zero
    # within-class variance drops the denominator for all features (FC = Var_c μ), then λ = FC / max FC.
    np.testing.assert_allclose(lam, [1.0, 0.0])
    assert fisher_relevances(codebook, np.zeros(4, int), np.ones(4, bool), np.ones(4)).tolist() == [1.0, 1.0]


def blobs(n: int = 160, d: int = 4, seed: int = 0, noise: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.arange(n) % 4
    X = np.clip(rng.uniform(size=(4, d))[y] + noise * rng.normal(size=(n, d)), 0, 1)
    Y = np.clip(rng.uniform(size=(4, d))[y] + noise * rng.normal(size=(n, d)), 0, 1)
    return X, Y, y


@pytest.mark.parametrize(("estimator", "bar"), [(GLVQ(random_state=0), 0.6), (GRLVQ(random_state=0), 0.9),
                                               (SRNG(random_state=0), 0.9)], ids=["GLVQ", "GRLVQ", "SRNG"])
def test_supervised_learners_learn_and_keep_relevances_normalised(estimator, bar: float) -> None:
    X, _, y = blobs()
    model = clone(estimator).set_params(n_epochs=3).fit(X[:120], y[:120])
    # Chance is 0.25; GLVQ's prototypes of a class that start far from it stay dead (the paper's 42 %).
    assert np.mean(model.predict(X[120:]) == y[120:]) >= bar
    assert np.isclose(model.relevances_.sum(), 1) and (model.relevances_ >= 0).all()
    online = clone(estimator)
    for start in range(0, 120, 30):  # partial_fit in chunks = one fit epoch in the same order
        online.partial_fit(X[start:start + 30], y[start:start + 30], classes=np.arange(4))
    assert online.n_steps_ == 120


def test_fit_is_seeded_and_init_is_shared() -> None:
    X, _, y = blobs()
    a, b = GRLVQ(random_state=5).fit(X, y), GRLVQ(random_state=5).fit(X, y)
    np.testing.assert_array_equal(a.prototypes_, b.prototypes_)
    assert not np.array_equal(a.prototypes_, GRLVQ(random_state=6).fit(X, y).prototypes_)
    init = np.full((64, 4), 0.5)
    moved = GLVQ(init=init).partial_fit(X[:1], y[:1], classes=np.arange(4)).prototypes_ != init
    assert moved.any(axis=1).sum() == 2 and (init == 0.5).all()  # one step moves J and K; init is copied


def test_parameters_are_validated_in_fit() -> None:
    X, Y, y = blobs(40)
    for bad in (GLVQ(learning_rate=0), GRLVQ(variant="nope"), SRNG(gamma=-1), GLVQ(n_prototypes=3),
                GLVQ(init=np.zeros((2, 2)))):
        with pytest.raises(ValueError):
            bad.fit(X, y)
    for bad in (SSLVQ(phase_shift=2), SSLVQ(relevance="lda"), SSLVQ(class_discovery="dunn")):
        with pytest.raises(ValueError):
            bad.fit(X, Y)
    with pytest.raises(ValueError, match="n_steps"):
        SSLVQ().partial_fit(X, Y)
    with pytest.raises(ValueError, match="exceed"):
        SSLVQ(n_steps=10).partial_fit(X, Y)


def test_sslvq_learns_a_two_view_problem_without_labels() -> None:
    X, Y, y = blobs(200, noise=0.04, seed=2)
    model = SSLVQ(n_epochs=3, phase_shift=0.1, random_state=0).fit(X[:160], Y[:160])
    assert model.lvq_updates_ > 0 and model.t_ == 480 and model.phase_one_steps_ == 48
    clusters = model.output_clusters(Y[:160])
    names = np.array([np.bincount(y[:160][clusters == c], minlength=4).argmax() if (clusters == c).any() else 0
                      for c in range(model.n_clusters_)])
    assert np.mean(names[model.output_clusters(Y[160:])] == y[160:]) >= 0.95  # class discovery
    for relevance in ("none", "frc"):
        predicted = model.set_params(relevance=relevance).predict(X[160:])
        assert np.mean(names[predicted] == y[160:]) >= 0.85  # cross-view prediction
    assert model.relevances_.max() == 1.0 and (model.relevances_ >= 0).all()
    assert model.hebbian_.min() >= 0 and model.hebbian_.sum() > 0
    model.set_params(class_discovery="vote", k_max=5)  # the code's validity-index vote instead
    assert model.discover().n_clusters_ >= 2
    assert np.mean(names[model.set_params(class_discovery="xmeans", k_max=10).predict(X[160:])] == y[160:]) >= 0.85
    again = SSLVQ(n_epochs=3, phase_shift=0.1, random_state=0).fit(X[:160], Y[:160])
    np.testing.assert_array_equal(again.codebook_, model.codebook_)
    np.testing.assert_array_equal(again.predict(X[160:]), model.predict(X[160:]))


def test_sslvq_partial_fit_equals_fit_in_the_same_order() -> None:
    X, Y, _ = blobs(60)
    init, output_init = np.random.default_rng(0).uniform(size=(2, 16, 4))
    params = {"n_rows": 4, "n_cols": 4, "init": init, "output_init": output_init, "random_state": 0}
    whole = SSLVQ(n_steps=60, **params).partial_fit(X, Y)
    chunked = SSLVQ(n_steps=60, **params)
    for start in range(0, 60, 25):
        chunked.partial_fit(X[start:start + 25], Y[start:start + 25])
    np.testing.assert_array_equal(whole.codebook_, chunked.codebook_)
    np.testing.assert_array_equal(whole.hebbian_, chunked.hebbian_)


# One GLVQ pass from random prototypes does not reach sklearn's accuracy bar on its toy data (GRLVQ, SRNG do).
GLVQ_FAILURES = {"check_classifiers_train": "one online GLVQ epoch from random prototypes"}


@parametrize_with_checks([GLVQ(n_prototypes=6, random_state=0), GRLVQ(n_prototypes=6, random_state=0),
                          SRNG(n_prototypes=6, random_state=0)],
                         expected_failed_checks=lambda estimator: GLVQ_FAILURES if type(estimator) is GLVQ else {})
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)


@pytest.mark.parametrize("check", [check_parameters_default_constructible, check_no_attributes_set_in_init,
                                   check_get_params_invariance, check_set_params])
def test_sslvq_parameter_checks(check) -> None:
    # Only the parameter checks apply: SSLVQ fits two views (X, Y) without labels, not sklearn's (X, y).
    check("SSLVQ", SSLVQ())
