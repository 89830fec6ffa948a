"""The recursive C/γ grid search: grid geometry, update and stopping rules on synthetic score surfaces,
and the one-vs-rest SVM scoring against scikit-learn's own cross-validation."""

from __future__ import annotations

import warnings
from itertools import pairwise

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.model_selection import StratifiedKFold, cross_val_score
from sklearn.multiclass import OneVsRestClassifier
from sklearn.svm import SVC
from sklearn.utils.estimator_checks import parametrize_with_checks

import learners.grid_search as grid_search
from learners.grid_search import RecursiveGridSearchSVC, edge_parameters, edge_summary, ovr_fit_predict


def blobs(n_per_class: int = 20, n_classes: int = 3, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.repeat(np.arange(n_classes), n_per_class)
    X = rng.normal(size=(len(y), 6)) + 3.0 * np.eye(n_classes, 6)[y]
    return X, y


@pytest.fixture
def surface(monkeypatch: pytest.MonkeyPatch):
    """Replace the SVM scoring by a score surface f(log2 C, log2 γ); record every grid evaluated."""
    calls: list[tuple[np.ndarray, float]] = []

    def install(function):
        def column(squared, y, folds, log2_C, log2_gamma):
            calls.append((np.array(log2_C), float(log2_gamma)))
            return np.array([function(c, log2_gamma) for c in log2_C])
        monkeypatch.setattr(grid_search, "_gamma_column", column)
        return calls
    return install


def test_first_round_grid_is_the_specs(surface) -> None:
    calls = surface(lambda c, g: 0.5)
    search = RecursiveGridSearchSVC(random_state=0).fit(*blobs())
    first = search.search_rounds_[0]
    np.testing.assert_array_equal(first["log2_C"], np.arange(-19, 22, 5))
    np.testing.assert_array_equal(first["log2_gamma"], np.arange(-21, 20, 5))
    assert [g for _, g in calls[:9]] == list(np.arange(-21.0, 20.0, 5.0))
    # Constant accuracy: round 1 gains 0.5, round 2 gains nothing and stops the search.
    assert len(search.search_rounds_) == 2
    # Every point ties, so the last one (largest C, then largest γ) wins both rounds.
    assert search.best_params_ == {"C": 2.0 ** (21 + 10), "gamma": 2.0 ** (19 + 10)}
    assert search.edge_params_ == ["C", "gamma"]  # the corner of round two's grid: flagged
    second = search.search_rounds_[1]
    np.testing.assert_array_equal(second["log2_C"], np.linspace(11, 31, 9))


def test_search_climbs_towards_the_peak_of_a_smooth_surface(surface) -> None:
    peak = (7.3, -8.1)
    surface(lambda c, g: 0.9 - 0.001 * ((c - peak[0]) ** 2 + (g - peak[1]) ** 2))
    search = RecursiveGridSearchSVC(tol=0.0, max_rounds=8, random_state=0).fit(*blobs())
    rounds = search.search_rounds_
    assert len(rounds) >= 4
    steps = [np.diff(r["log2_C"])[0] for r in rounds]
    np.testing.assert_allclose(steps, 5.0 / 2.0 ** np.arange(len(steps)))  # the step halves each round
    log2_c, log2_g = np.log2(search.best_params_["C"]), np.log2(search.best_params_["gamma"])
    assert abs(log2_c - peak[0]) <= steps[-1] and abs(log2_g - peak[1]) <= steps[-1]
    assert search.edge_params_ == []  # an optimum inside the last grid is not flagged
    assert search.best_score_ == pytest.approx(max(r["scores"].max() for r in rounds))
    # With tol = 0 every round but the last improved, so the next is centred on its last best cell.
    for before, after in pairwise(rounds):
        i, j = np.argwhere(before["scores"] == before["scores"].max())[-1]
        assert (after["log2_C"][4], after["log2_gamma"][4]) == pytest.approx(
            (before["log2_C"][i], before["log2_gamma"][j]))


def test_search_picks_the_best_cell_and_stops_on_small_gains(surface) -> None:
    # Round 1's best cell is (log2 C, log2 γ) = (6, −6); round 2 can only gain 0.004 ≤ tol.
    def accuracy(c, g):
        return 0.8 if (c, g) == (6, -6) else (0.804 if abs(c - 6) < 5 and abs(g + 6) < 5 and c != 6 else 0.5)
    surface(accuracy)
    search = RecursiveGridSearchSVC(random_state=0).fit(*blobs())
    assert len(search.search_rounds_) == 2
    assert search.search_rounds_[0]["scores"].max() == 0.8
    assert search.best_score_ == pytest.approx(0.804)
    round_two = search.search_rounds_[1]
    i, j = np.argwhere(round_two["scores"] == round_two["scores"].max())[-1]  # the last tied cell
    assert search.best_params_ == {"C": 2.0 ** round_two["log2_C"][i], "gamma": 2.0 ** round_two["log2_gamma"][j]}


def test_edge_flags_name_the_parameters_on_the_grid_boundary() -> None:
    grid_c, grid_g = np.arange(-19, 22, 5), np.arange(-21, 20, 5)
    assert edge_parameters((21.0, -1.0), (grid_c, grid_g)) == ["C"]
    assert edge_parameters((-19.0, -21.0), (grid_c, grid_g)) == ["C", "gamma"]
    assert edge_parameters((1.0, -1.0), (grid_c, grid_g)) == []
    folds = [{"svm_edge": ["C"]}, {"svm_edge": []}, {"svm_edge": ["C", "gamma"]}]
    assert "(C, gamma) in 2 of 3 folds" in edge_summary(folds)
    assert edge_summary([{"svm_edge": []}]) is None
    search = RecursiveGridSearchSVC().fit(np.zeros((4, 2)), np.zeros(4))  # one class: no grid, no flag
    assert search.edge_params_ == []


def test_ovr_on_a_precomputed_kernel_is_sklearns_one_vs_rest() -> None:
    X, y = blobs(n_per_class=15, n_classes=4, seed=1)
    kernel = np.exp(-0.1 * ((X[:, None] - X[None]) ** 2).sum(-1))
    train, test = np.arange(0, 60, 2), np.arange(1, 60, 2)
    for labels in (y, y % 2, np.where(y == 3, 3, 0)):
        expected = OneVsRestClassifier(SVC(kernel="precomputed", C=3.0)).fit(
            kernel[np.ix_(train, train)], labels[train]).predict(kernel[np.ix_(test, train)])
        ours = ovr_fit_predict(kernel[np.ix_(train, train)], labels[train], kernel[np.ix_(test, train)], 3.0)
        np.testing.assert_array_equal(ours, expected)


def test_grid_scores_are_cross_val_scores_of_the_rbf_classifier() -> None:
    X, y = blobs(n_per_class=12, seed=2)
    search = RecursiveGridSearchSVC(step=4.0, n_points=3, max_rounds=1, random_state=5).fit(X, y)
    seed = np.random.RandomState(5).randint(np.iinfo(np.int32).max)
    folds = StratifiedKFold(3, shuffle=True, random_state=seed)
    first = search.search_rounds_[0]
    for i, c in enumerate(first["log2_C"]):
        for j, g in enumerate(first["log2_gamma"]):
            classifier = OneVsRestClassifier(SVC(kernel="rbf", C=2.0**c, gamma=2.0**g))
            expected = cross_val_score(classifier, X, y, cv=folds).mean()
            assert first["scores"][i, j] == pytest.approx(expected), (c, g)


def test_refit_classifier_uses_the_chosen_point() -> None:
    X, y = blobs(seed=3)
    search = RecursiveGridSearchSVC(max_rounds=1, n_points=5, random_state=0).fit(X, y)
    svc = search.estimator_.estimators_[0]
    assert (svc.C, svc.gamma) == (search.best_params_["C"], search.best_params_["gamma"])
    assert search.score(X, y) > 0.9
    assert search.decision_function(X).shape == (len(y), 3)
    np.testing.assert_array_equal(search.classes_, [0, 1, 2])


def test_single_class_and_small_classes() -> None:
    X, y = blobs(seed=4)
    constant = RecursiveGridSearchSVC().fit(X, np.zeros(len(y)))
    assert constant.best_params_ == {} and (constant.predict(X) == 0).all()
    y_small = y.copy()
    y_small[:19] = 1  # class 0 has a single sample: two folds, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        search = RecursiveGridSearchSVC(max_rounds=1, n_points=3, random_state=0).fit(X, y_small)
    np.testing.assert_array_equal(search.classes_, [0, 1, 2])


@pytest.mark.parametrize(("params", "message"), [
    ({"step": 0.0}, "step"), ({"tol": -1.0}, "tol"), ({"n_points": 4}, "odd"), ({"cv": 1}, "cv"),
    ({"max_rounds": 0}, "max_rounds"), ({"log2_C": float("nan")}, "log2_C"),
])
def test_bad_parameters(params: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        RecursiveGridSearchSVC(**params).fit(*blobs())


def test_clone_keeps_parameters() -> None:
    search = RecursiveGridSearchSVC(step=8.0, n_points=5, random_state=3)
    assert clone(search).get_params() == search.get_params()


@parametrize_with_checks([RecursiveGridSearchSVC(step=2.0, n_points=3, max_rounds=1, random_state=0)])
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)
