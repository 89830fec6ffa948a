"""Trivial baselines beside every learner's results (issue 13 §3), so a reader sees how hard the task is.

Each baseline is a scikit-learn estimator fitted on a fold's training part only and scored on its test
part, on the same split, features and targets as the method's metric:

- classification (a category or class per sample): ``majority`` (the most frequent training label),
  ``1-NN`` (the label of the nearest training sample, Euclidean, on the method's own feature
  normalisation fitted on the training part), ``stump`` (one threshold on one feature, both chosen on the
  training part: ``DecisionTreeClassifier(max_depth=1)``, Gini-optimal; a feature constant in training
  offers no threshold and is never chosen);
- regression (an effect vector per sample, scored by rMSE): ``mean`` (the mean training effect vector for
  every sample), ``1-NN`` (the nearest training sample's recorded effects), ``stump`` (the mean training
  effects on each side of one threshold on one feature: ``DecisionTreeRegressor(max_depth=1)``, chosen for
  the least squared error over all effects).

The stumps see the raw features (a threshold does not depend on scale, and it is reported in the
feature's units); they handle NaN features natively (sklearn ≥ 1.3), and ties between equally good
features are broken by a fixed ``random_state``, so results are deterministic.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.dummy import DummyClassifier, DummyRegressor
from sklearn.neighbors import KNeighborsClassifier, KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor

STUMP = "stump"
DESCRIPTIONS = {
    "classification": {
        "majority": "the most frequent label of the training part, for every test sample",
        "1-NN": "the label of the nearest training sample (Euclidean, on the method's normalisation of the "
                "training part)",
        STUMP: "one threshold on one feature, both chosen on the training part (DecisionTreeClassifier("
               "max_depth=1), Gini criterion)",
    },
    "regression": {
        "mean": "the mean effect vector of the training part, for every test sample",
        "1-NN": "the recorded effects of the nearest training sample (Euclidean, on the method's normalisation "
                "of the training part)",
        STUMP: "the mean training effects on each side of one threshold on one feature, both chosen on the "
               "training part (DecisionTreeRegressor(max_depth=1), squared error)",
    },
}


def classifiers(normalisation: BaseEstimator | None = None) -> dict[str, BaseEstimator]:
    """Unfitted baseline classifiers by name; ``normalisation`` (cloned) precedes the 1-NN."""
    return {
        "majority": DummyClassifier(strategy="most_frequent"),
        "1-NN": _after(normalisation, KNeighborsClassifier(n_neighbors=1)),
        STUMP: DecisionTreeClassifier(max_depth=1, random_state=0),
    }


def regressors(normalisation: BaseEstimator | None = None) -> dict[str, BaseEstimator]:
    """Unfitted baseline regressors (multi-output) by name; ``normalisation`` (cloned) precedes the 1-NN."""
    return {
        "mean": DummyRegressor(strategy="mean"),
        "1-NN": _after(normalisation, KNeighborsRegressor(n_neighbors=1)),
        STUMP: DecisionTreeRegressor(max_depth=1, random_state=0),
    }


def _after(normalisation: BaseEstimator | None, estimator: BaseEstimator) -> BaseEstimator:
    return estimator if normalisation is None else make_pipeline(clone(normalisation), estimator)


def fit_predict(estimators: Mapping[str, BaseEstimator], X_train: np.ndarray, y_train: np.ndarray,
                X_test: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, BaseEstimator]]:
    """Fit a clone of each estimator on the training part; its predictions on ``X_test`` and the fitted clones."""
    fitted = {name: clone(estimator).fit(X_train, y_train) for name, estimator in estimators.items()}
    return {name: estimator.predict(X_test) for name, estimator in fitted.items()}, fitted


def stump_rule(stump: BaseEstimator, feature_names: Sequence[str]) -> dict[str, Any] | None:
    """The feature and threshold a fitted stump split on (samples ≤ threshold go left), None if it did not split
    (a training part of one label, or of constant features)."""
    tree = stump.tree_
    if tree.node_count < 3:
        return None
    return {"feature": str(feature_names[int(tree.feature[0])]), "threshold": float(tree.threshold[0])}


def summarise(per_fold: Mapping[str, Sequence[float]]) -> dict[str, dict[str, Any]]:
    """{name: {"mean", "std" (population), "folds"}} of each baseline's fold scores."""
    return {name: {"mean": float(np.mean(values)), "std": float(np.std(values)), "folds": [float(v) for v in values]}
            for name, values in per_fold.items()}


def stump_features(folds: Sequence[Mapping[str, Any]], metric: str) -> str:
    """How often each feature was the stump's choice for ``metric`` over ``folds``: "curvature_1 (8/8)"."""
    chosen = [fold["stumps"][metric]["feature"] if fold["stumps"].get(metric) else "no split" for fold in folds
              if metric in fold.get("stumps", {})]
    counts = Counter(chosen).most_common()
    return ", ".join(f"{feature} ({count}/{len(chosen)})" for feature, count in counts)


def markdown_table(metrics: Mapping[str, Mapping[str, Any]], baselines: Mapping[str, Mapping[str, Any]],
                   cell: Callable[[str, float | None], str], folds: Sequence[Mapping[str, Any]] = ()) -> list[str]:
    """Lines of results.md: each metric with baselines, paper vs method vs every baseline (mean ± std), and
    the feature each stump chose per fold (``folds`` carry ``"stumps": {metric: rule}``)."""
    names = list(dict.fromkeys(name for per_metric in baselines.values() for name in per_metric))
    lines = ["| metric | paper | method | " + " | ".join(names) + " |", "|---|---|---|" + "---|" * len(names)]
    for metric, per_metric in baselines.items():
        method = metrics[metric]
        row = [f"`{metric}`", cell(metric, method["paper"]), f"{cell(metric, method['mean'])} ± "
               f"{cell(metric, method['std'])}"]
        row += [f"{cell(metric, per_metric[n]['mean'])} ± {cell(metric, per_metric[n]['std'])}" if n in per_metric
                else "—" for n in names]
        lines.append("| " + " | ".join(row) + " |")
    stumps = [(metric, stump_features(folds, metric)) for metric in baselines]
    stumps = [(metric, text) for metric, text in stumps if text]
    if stumps:
        lines += ["", "The stump's feature per fold: "
                  + "; ".join(f"`{metric}`: {text}" for metric, text in stumps) + "."]
    return lines
