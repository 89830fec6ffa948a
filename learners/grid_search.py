"""One-vs-rest RBF SVMs whose C and γ come from Mar et al.'s recursive grid search (spec §6.2).

Each round lays a 9 × 9 grid of log₂C × log₂γ around the current best point, spanning ± the previous
step, and halves the step; every grid point is scored by stratified k-fold cross-validated accuracy of
``OneVsRestClassifier(SVC(kernel="rbf"))`` (prediction = argmax of the decision values; computed here
on a precomputed kernel per γ, with one binary SVC per class as ``OneVsRestClassifier`` does). A point at least
as good as the best so far replaces it (C-major order, so ties go to the later point). The search stops
when a round improves the best score by at most ``tol``; the classifier is then refit on all the data.

A chosen point on the edge of the last round's grid (:func:`edge_parameters`) means the search stopped
where a better or equally good value may lie beyond: on a trivially separable task every point scores 1.0
and the last (largest C and γ) wins. Reports flag it.
"""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from joblib import Parallel, delayed
from sklearn import config_context
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.dummy import DummyClassifier
from sklearn.metrics.pairwise import euclidean_distances
from sklearn.model_selection import StratifiedKFold
from sklearn.multiclass import OneVsRestClassifier
from sklearn.svm import SVC
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, check_random_state, validate_data

from afford_data.progress import tracked


class RecursiveGridSearchSVC(ClassifierMixin, BaseEstimator):
    """One-vs-rest RBF SVC with C and γ chosen by the recursive grid search described above.

    Parameters
    ----------
    log2_C, log2_gamma : the starting centre (spec: 1 and −1).
    step : the starting step (spec: 20; round 1 spans log₂C ∈ −19 … 21 in steps of 5).
    n_points : grid points per axis, odd (spec: 9, i.e. steps of a quarter of the span).
    tol : stop when a round improves the best cross-validated accuracy by at most this (spec: 0.005).
    cv : folds of the stratified cross-validation (spec: 3; fewer when a class has fewer samples, ≥ 2).
    max_rounds : a bound on the number of rounds (the spec has none; rounds halve the step).
    n_jobs : joblib threads over the γ values of a round (None = 1); results do not depend on it.
    random_state : shuffles the cross-validation folds (the same folds serve every grid point).

    Attributes
    ----------
    classes_ : the class labels.
    best_params_ : {"C", "gamma"} of the chosen point (empty when ``y`` has a single class).
    best_score_ : its mean cross-validated accuracy.
    search_rounds_ : per round {"log2_C": (p,), "log2_gamma": (p,), "scores": (p, p)} (C rows, γ columns).
    edge_params_ : the parameters ("C", "gamma") whose chosen value lies on the edge of the last round's grid.
    estimator_ : the refit ``OneVsRestClassifier(SVC)`` (a constant classifier for a single class).
    """

    def __init__(self, log2_C: float = 1.0, log2_gamma: float = -1.0, step: float = 20.0, n_points: int = 9,
                 tol: float = 0.005, cv: int = 3, max_rounds: int = 12, n_jobs: int | None = None,
                 random_state: Any = None) -> None:
        self.log2_C = log2_C
        self.log2_gamma = log2_gamma
        self.step = step
        self.n_points = n_points
        self.tol = tol
        self.cv = cv
        self.max_rounds = max_rounds
        self.n_jobs = n_jobs
        self.random_state = random_state

    def fit(self, X: Any, y: Any) -> RecursiveGridSearchSVC:
        """Search C and γ on ``X`` (n, d), ``y`` (n,), then refit on all of it."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        self._check_params()
        self.classes_, counts = np.unique(y, return_counts=True)
        self.search_rounds_: list[dict[str, np.ndarray]] = []
        if len(self.classes_) == 1:
            self.best_params_, self.best_score_, self.edge_params_ = {}, 1.0, []
            self.estimator_ = DummyClassifier(strategy="most_frequent").fit(X, y)
            return self
        n_splits = int(max(2, min(self.cv, counts.min())))
        seed = check_random_state(self.random_state).randint(np.iinfo(np.int32).max)
        with warnings.catch_warnings():  # a class smaller than n_splits is left out of some folds
            warnings.filterwarnings("ignore", message="The least populated class", category=UserWarning)
            folds = list(StratifiedKFold(n_splits, shuffle=True, random_state=seed).split(X, y))
        squared = euclidean_distances(X, squared=True)
        centre, step, best = (float(self.log2_C), float(self.log2_gamma)), float(self.step), 0.0
        for _ in tracked(range(self.max_rounds), "grid search", unit="round"):  # early stop: fewer
            span, step = step, step / 2
            offsets = np.linspace(-span, span, self.n_points)
            log2_C, log2_gamma = centre[0] + offsets, centre[1] + offsets
            columns = Parallel(n_jobs=self.n_jobs, prefer="threads")(  # libsvm releases the GIL
                delayed(_gamma_column)(squared, y, folds, log2_C, g) for g in log2_gamma)
            scores = np.stack(columns, axis=1)
            self.search_rounds_.append({"log2_C": log2_C, "log2_gamma": log2_gamma, "scores": scores})
            previous = best
            for i, j in np.ndindex(scores.shape):
                if scores[i, j] >= best:
                    best, centre = float(scores[i, j]), (float(log2_C[i]), float(log2_gamma[j]))
            if best - previous <= self.tol:
                break
        self.best_params_ = {"C": 2.0 ** centre[0], "gamma": 2.0 ** centre[1]}
        self.best_score_ = best
        last = self.search_rounds_[-1]
        self.edge_params_ = edge_parameters(centre, (last["log2_C"], last["log2_gamma"]))
        self.estimator_ = OneVsRestClassifier(SVC(kernel="rbf", **self.best_params_)).fit(X, y)
        return self

    def decision_function(self, X: Any) -> np.ndarray:
        """Decision values of the refit one-vs-rest SVMs."""
        check_is_fitted(self, "estimator_")
        return self.estimator_.decision_function(validate_data(self, X, dtype=np.float64, reset=False))

    def predict(self, X: Any) -> np.ndarray:
        """The class of the largest one-vs-rest decision value."""
        check_is_fitted(self, "estimator_")
        return self.estimator_.predict(validate_data(self, X, dtype=np.float64, reset=False))

    def _check_params(self) -> None:
        for name in ("log2_C", "log2_gamma", "step", "tol"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or not np.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        if self.step <= 0 or self.tol < 0:
            raise ValueError(f"step must be > 0 and tol ≥ 0, got {self.step!r} and {self.tol!r}")
        for name, low in (("n_points", 1), ("cv", 2), ("max_rounds", 1)):
            value = getattr(self, name)
            if not isinstance(value, numbers.Integral) or value < low:
                raise ValueError(f"{name} must be an integer ≥ {low}, got {value!r}")
        if self.n_points % 2 == 0:
            raise ValueError(f"n_points must be odd (the centre is a grid point), got {self.n_points}")


def edge_parameters(log2_best: Sequence[float], log2_grids: Sequence[Sequence[float]],
                    names: Sequence[str] = ("C", "gamma")) -> list[str]:
    """The ``names`` whose chosen log₂ value is the smallest or largest of its grid axis."""
    return [name for name, value, grid in zip(names, log2_best, log2_grids, strict=True)
            if np.isclose(value, min(grid)) or np.isclose(value, max(grid))]


def edge_summary(folds: Sequence[Mapping[str, Any]]) -> str | None:
    """A warning line when any fold's ``"svm_edge"`` names a parameter: how many folds ended on the grid's edge."""
    at_edge = [fold for fold in folds if fold.get("svm_edge")]
    if not at_edge:
        return None
    names = sorted({name for fold in at_edge for name in fold["svm_edge"]})
    return (f"the SVM's grid-search optimum lies on the edge of its grid ({', '.join(names)}) in {len(at_edge)} of "
            f"{len(folds)} folds: the best value may lie beyond the grid (on a trivially separable task every "
            "point ties and the last one wins)")


def _gamma_column(squared: np.ndarray, y: np.ndarray, folds: list[tuple[np.ndarray, np.ndarray]],
                  log2_C: np.ndarray, log2_gamma: float) -> np.ndarray:
    """Mean cross-validated accuracy of every C at one γ, on a kernel computed once for all folds."""
    kernel = np.exp(-(2.0**log2_gamma) * squared)
    scores = np.zeros(len(log2_C))
    with config_context(assume_finite=True, skip_parameter_validation=True):  # validated in fit
        for train, test in folds:
            gram, cross = kernel[np.ix_(train, train)], kernel[np.ix_(test, train)]
            for i, c in enumerate(log2_C):
                scores[i] += np.mean(ovr_fit_predict(gram, y[train], cross, 2.0**c) == y[test])
    return scores / len(folds)


def ovr_fit_predict(gram: np.ndarray, y: np.ndarray, cross: np.ndarray, C: float) -> np.ndarray:
    """One-vs-rest SVMs on a precomputed kernel, predicting the rows of ``cross`` (test × train) exactly as
    ``OneVsRestClassifier(SVC(kernel="precomputed", C=C))``: one SVC per class and the argmax of their
    decision values, a single SVC for two classes, the class itself for one."""
    classes = np.unique(y)
    if len(classes) == 1:
        return np.full(len(cross), classes[0])
    if len(classes) == 2:
        decision = SVC(kernel="precomputed", C=C).fit(gram, y == classes[1]).decision_function(cross)
        return classes[(decision > 0).astype(int)]
    decisions = [SVC(kernel="precomputed", C=C).fit(gram, y == c).decision_function(cross) for c in classes]
    return classes[np.argmax(decisions, axis=0)]
