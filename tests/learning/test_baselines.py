"""The trivial baselines: fitted on the training part only, the stump's choice of feature and threshold,
the regressors' predictions, and the summaries and table the reports show."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.preprocessing import MinMaxScaler

from learners import baselines

NAMES = ["noise_a", "informative", "noise_b"]


def one_informative_feature(n: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Three features; only the second tells the classes apart (a gap around 0.5); 2/3 of the samples are 1."""
    rng = np.random.default_rng(seed)
    y = (np.arange(n) % 3 != 0).astype(int)
    X = rng.normal(size=(n, 3))
    X[:, 1] = np.where(y == 1, rng.uniform(0.6, 1.0, n), rng.uniform(0.0, 0.4, n))
    return X, y


def test_stump_finds_the_informative_feature_and_majority_scores_its_class_fraction() -> None:
    X, y = one_informative_feature()
    train, test = np.arange(0, 60, 2), np.arange(1, 60, 2)
    predicted, fitted = baselines.fit_predict(baselines.classifiers(MinMaxScaler()), X[train], y[train], X[test])
    accuracy = {name: float(np.mean(guess == y[test])) for name, guess in predicted.items()}
    assert accuracy["stump"] == 1.0
    assert accuracy["majority"] == pytest.approx(np.mean(y[test] == 1))  # the training majority is class 1
    rule = baselines.stump_rule(fitted["stump"], NAMES)
    assert rule is not None and rule["feature"] == "informative"
    # The threshold is chosen on the training part: halfway across its gap, between the two classes' values.
    lower, upper = X[train][y[train] == 0, 1].max(), X[train][y[train] == 1, 1].min()
    assert rule["threshold"] == pytest.approx((lower + upper) / 2)


def test_a_feature_constant_in_training_is_never_chosen() -> None:
    X, y = one_informative_feature(seed=1)
    train, test = np.arange(40), np.arange(40, 60)
    X = X.copy()
    X[train, 1] = 0.5  # the informative feature carries nothing in training (it still does in the test part)
    X[train, 2] = np.where(y[train] == 1, 1.0, -1.0) + 0.01 * X[train, 2]  # a weaker one takes its place
    _, fitted = baselines.fit_predict(baselines.classifiers(), X[train], y[train], X[test])
    assert baselines.stump_rule(fitted["stump"], NAMES)["feature"] == "noise_b"
    constant = np.ones_like(X[train])
    _, fitted = baselines.fit_predict(baselines.classifiers(), constant, y[train], X[test])
    assert baselines.stump_rule(fitted["stump"], NAMES) is None  # no split to report


def test_majority_and_normalisation_come_from_the_training_part() -> None:
    X, y = one_informative_feature()
    train, test = np.flatnonzero(y == 0)[:15], np.flatnonzero(y == 1)[:10]
    train = np.concatenate([train, np.flatnonzero(y == 1)[10:14]])
    X = X.copy()
    X[test, 0] += 100.0  # far outside the training range: the fitted scaler must not have seen it
    predicted, fitted = baselines.fit_predict(baselines.classifiers(MinMaxScaler()), X[train], y[train], X[test])
    np.testing.assert_array_equal(predicted["majority"], 0)  # class 0 is the training majority, not the test's
    scaler = fitted["1-NN"][0]
    np.testing.assert_allclose(scaler.data_min_, X[train].min(axis=0))
    np.testing.assert_allclose(scaler.data_max_, X[train].max(axis=0))


def test_regressors_predict_training_effects() -> None:
    rng = np.random.default_rng(2)
    X = rng.normal(size=(30, 3))
    Y = np.where(X[:, [1]] > 0, 0.3, 0.05) * np.ones((1, 11)) + 0.001 * rng.normal(size=(30, 11))
    train, test = np.arange(20), np.arange(20, 30)
    predicted, fitted = baselines.fit_predict(baselines.regressors(MinMaxScaler()), X[train], Y[train], X[test])
    np.testing.assert_allclose(predicted["mean"], np.broadcast_to(Y[train].mean(axis=0), (10, 11)))
    scaled = fitted["1-NN"][0].transform
    distances = ((scaled(X[test])[:, None] - scaled(X[train])[None]) ** 2).sum(axis=2)
    np.testing.assert_array_equal(predicted["1-NN"], Y[train][distances.argmin(axis=1)])  # the nearest's effects
    assert baselines.stump_rule(fitted["stump"], NAMES)["feature"] == "informative"
    assert np.sqrt(np.mean((predicted["stump"] - Y[test]) ** 2)) < 0.01


def test_baselines_are_clonable_estimators() -> None:
    for estimators in (baselines.classifiers(MinMaxScaler()), baselines.regressors()):
        assert set(estimators) == set(baselines.DESCRIPTIONS["classification" if "majority" in estimators
                                                              else "regression"])
        for estimator in estimators.values():
            assert repr(clone(estimator)) == repr(estimator)


def test_summaries_and_report_table() -> None:
    summary = baselines.summarise({"stump": [1.0, 0.5], "majority": [0.0, 0.0]})
    assert summary["stump"] == {"mean": 0.75, "std": 0.25, "folds": [1.0, 0.5]}
    metrics = {"acc": {"mean": 0.9, "std": 0.1, "paper": 0.8, "folds": [0.8, 1.0]}}
    folds = [{"stumps": {"acc": {"feature": "curvature", "threshold": 1.0}}},
             {"stumps": {"acc": {"feature": "curvature", "threshold": 2.0}}}, {"stumps": {"acc": None}}]
    lines = baselines.markdown_table(metrics, {"acc": summary}, lambda _, v: f"{v:.2f}", folds)
    assert lines[0] == "| metric | paper | method | stump | majority |"
    assert lines[2] == "| `acc` | 0.80 | 0.90 ± 0.10 | 0.75 ± 0.25 | 0.00 ± 0.00 |"
    assert "`acc`: curvature (2/3), no split (1/3)" in lines[-1]
