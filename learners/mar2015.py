"""Mar, Tikhanoff, Metta & Natale 2015: grasp-dependent tool affordances from contour features.

The method (paper §II-C/D, spec §6): the 11 pull effects of a trial (approach offsets −5 … +5 cm) form
its affordance vector; k-means with Davies–Bouldin model selection over many rounds discovers K_best
affordance categories and their prototype effect vectors (``learners.mar2015_categories``); one-vs-rest
RBF SVMs with a recursive C/γ grid search (``learners.grid_search``) map the 75 normalised contour
features of the tool-pose to its category; the predicted category's prototype predicts the effect of every
action, and the robot picks the approach offset whose predicted effect is largest.

``learn`` runs the paper's evaluation (§III-B, Table I) over the ``prediction`` (3/4 of each tool-pose's
trials train) and ``leave-one-tool-pose-out`` splits, beside trivial baselines (``learners.baselines``),
and writes ``results.json``, ``results.md`` and ``figures/``.
"""

from __future__ import annotations

import json
import math
import numbers
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin, clone
from sklearn.utils.validation import check_is_fitted, check_random_state, validate_data

from afford_data.progress import tracked
from afford_data.splits import Split, leave_one_group_out, per_group_fraction
from learners import baselines
from learners.grid_search import RecursiveGridSearchSVC, edge_summary
from learners.inputs import load_table_and_splits
from learners.mar2015_categories import CategoryDiscovery, batched_kmeans, k_best_label, nearest_prototype

PROTOCOL = "mar2015"
GROUP_COLUMN = "tool_pose"
PREDICTION_SPLIT, LOO_SPLIT = "prediction", "leave-one-tool-pose-out"
OFFSETS_CM = tuple(range(-5, 6))
# Table I (simulation) and Table II (simulation) of the paper, §III-A for K_best.
PAPER: dict[str, float | None] = {
    "prediction_accuracy": 0.819, "prediction_rmse": 0.064, "loo_accuracy": 0.569, "loo_rmse": 0.077,
    "loo_accuracy_no_leak": None, "loo_rmse_no_leak": None, "k_best": 3, "k_best_sklearn_db": None,
    "action_goal_accuracy": 0.8651, "action_effect_error": 0.064,
}
METRIC_TITLES = {
    "prediction_accuracy": "Prediction (known tool-poses): category accuracy",
    "prediction_rmse": "Prediction (known tool-poses): effect rMSE [m]",
    "loo_accuracy": "Leave-one-tool-pose-out: category accuracy",
    "loo_rmse": "Leave-one-tool-pose-out: effect rMSE [m]",
    "loo_accuracy_no_leak": "Leave-one-tool-pose-out, categories from the training tool-poses only: category accuracy",
    "loo_rmse_no_leak": "Leave-one-tool-pose-out, categories from the training tool-poses only: effect rMSE [m]",
    "k_best": "K_best (SOM-Toolbox DB index, most frequent winner)",
    "k_best_sklearn_db": "K_best (scikit-learn DB index, most frequent winner)",
    "action_goal_accuracy": "Action selection: cube displaced > 5 cm (offline)",
    "action_effect_error": "Action selection: mean absolute effect error at the chosen offset [m] (offline)",
}
EFFECT_CAP_M, EFFECT_CAP_VALUE_M = 0.4, 0.3  # spec §6.1: displacements above 0.4 m are replaced by 0.3 m
GOAL_DISPLACEMENT_M = 0.05  # paper §III-C: "displaced" = moved more than 5 cm
FULL = {"n_rounds": 1000, "n_init": 10, "max_rounds": 12, "n_points": 9}
QUICK = {"n_rounds": 50, "n_init": 5, "max_rounds": 2, "n_points": 5}


class FeatureNormaliser(TransformerMixin, BaseEstimator):
    """The authors' feature normalisation (spec §6.1), with statistics from the training data only.

    A value above median + ``outlier_std`` · std of its feature is replaced by the median; the result is
    z-scored (``afford_data.splits.NormalisationStats``, population std, constant features scale 1); NaN
    (a feature the extractor could not compute) maps to 0, the training mean.
    """

    def __init__(self, outlier_std: float = 10.0) -> None:
        self.outlier_std = outlier_std

    def fit(self, X: Any, y: Any = None) -> FeatureNormaliser:
        """Fit the outlier thresholds and the z-score on training features ``X`` (n, d)."""
        from afford_data.splits import NormalisationStats

        if not isinstance(self.outlier_std, numbers.Real) or not self.outlier_std > 0:
            raise ValueError(f"outlier_std must be a positive number, got {self.outlier_std!r}")
        X = validate_data(self, X, dtype=np.float64, ensure_all_finite="allow-nan")
        with np.errstate(invalid="ignore"):
            self.median_ = np.nan_to_num(np.nanmedian(X, axis=0))
            self.threshold_ = self.median_ + self.outlier_std * np.nan_to_num(np.nanstd(X, axis=0))
        self.stats_ = NormalisationStats.fit(self._clip(X), method="zscore")
        return self

    def transform(self, X: Any) -> np.ndarray:
        """``X`` with outliers replaced by the training median, z-scored, NaN → 0."""
        check_is_fitted(self, "stats_")
        X = validate_data(self, X, dtype=np.float64, ensure_all_finite="allow-nan", reset=False)
        return np.nan_to_num(self.stats_.transform(self._clip(X)), nan=0.0)

    def _clip(self, X: np.ndarray) -> np.ndarray:
        return np.where(self.threshold_ < X, self.median_, X)


class ToolAffordanceModel(BaseEstimator):
    """Tool-pose features → affordance category → prototype effect vector → best action.

    ``fit(X, Y)`` takes the contour features ``X`` (n, 75; NaN allowed) and the affordance vectors ``Y``
    (n, 11). The prototypes are ``prototypes`` when given (e.g. discovered on all data, as the authors'
    leave-one-out does) or the best of ``n_init`` k-means++ runs with ``n_categories`` clusters on ``Y``.
    Each training vector is labelled with its nearest prototype; ``classifier`` (default
    ``RecursiveGridSearchSVC()``, cloned, its ``random_state`` set from ours) learns features → label on
    the normalised features (``FeatureNormaliser(outlier_std)``).

    Attributes
    ----------
    prototypes_ : (K, 11) prototype effect vectors; categories_ : (n,) training labels.
    normaliser_ : the fitted FeatureNormaliser; classifier_ : the fitted classifier.
    """

    def __init__(self, n_categories: int = 3, prototypes: Any = None, n_init: int = 10, outlier_std: float = 10.0,
                 classifier: Any = None, random_state: Any = None) -> None:
        self.n_categories = n_categories
        self.prototypes = prototypes
        self.n_init = n_init
        self.outlier_std = outlier_std
        self.classifier = classifier
        self.random_state = random_state

    def fit(self, X: Any, Y: Any) -> ToolAffordanceModel:
        """Learn the prototypes (unless given) and the feature → category classifier."""
        X = validate_data(self, X, dtype=np.float64, ensure_all_finite="allow-nan")
        Y = np.asarray(Y, dtype=np.float64)
        if Y.ndim != 2 or len(Y) != len(X) or not np.isfinite(Y).all():
            raise ValueError(f"Y must be a finite (n_samples={len(X)}, n_effects) array, got shape {Y.shape}")
        for name in ("n_categories", "n_init"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Integral) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        rng = check_random_state(self.random_state)
        if self.prototypes is None:
            runs = batched_kmeans(Y, self.n_categories, self.n_init, random_state=rng)
            self.prototypes_ = runs.centers[np.argmin(runs.inertia)]
        else:
            self.prototypes_ = np.asarray(self.prototypes, dtype=np.float64)
            if self.prototypes_.ndim != 2 or self.prototypes_.shape[1] != Y.shape[1]:
                raise ValueError(f"prototypes must be (K, {Y.shape[1]}), got shape {self.prototypes_.shape}")
        self.categories_ = nearest_prototype(Y, self.prototypes_)
        self.normaliser_ = FeatureNormaliser(self.outlier_std).fit(X)
        classifier = clone(self.classifier if self.classifier is not None else RecursiveGridSearchSVC())
        if "random_state" in classifier.get_params():
            classifier.set_params(random_state=rng.randint(np.iinfo(np.int32).max))
        self.classifier_ = classifier.fit(self.normaliser_.transform(X), self.categories_)
        return self

    def predict_category(self, X: Any) -> np.ndarray:
        """The predicted affordance category (index into ``prototypes_``) of each feature vector."""
        check_is_fitted(self, "classifier_")
        X = validate_data(self, X, dtype=np.float64, ensure_all_finite="allow-nan", reset=False)
        return self.classifier_.predict(self.normaliser_.transform(X)).astype(np.int64)

    def predict(self, X: Any) -> np.ndarray:
        """The predicted effect of every action: the prototype of the predicted category, (n, 11)."""
        return self.prototypes_[self.predict_category(X)]

    def select_action(self, X: Any) -> np.ndarray:
        """Index of the action (approach offset) with the largest predicted effect (ties: the first)."""
        return np.argmax(self.predict(X), axis=1)

    def category_of_effect(self, Y: Any) -> np.ndarray:
        """The category of recorded affordance vectors: their nearest prototype."""
        check_is_fitted(self, "prototypes_")
        return nearest_prototype(np.asarray(Y, dtype=np.float64), self.prototypes_)


def cap_effects(Y: np.ndarray, cap: float = EFFECT_CAP_M, value: float = EFFECT_CAP_VALUE_M) -> np.ndarray:
    """Displacements above ``cap`` (tracking failures in the original set-up) replaced by ``value``."""
    return np.where(cap < Y, value, Y)


def rmse(Y_true: np.ndarray, Y_pred: np.ndarray) -> float:
    """√(mean over trials and actions of (true − predicted)²)."""
    return float(np.sqrt(np.mean((np.asarray(Y_true) - np.asarray(Y_pred)) ** 2)))


def learn(out: Path, *, dataset: Path | None = None, table: Path | None = None, quick: bool = False,
          seed: int = 0, categories: int | None = None) -> dict[str, Any]:
    """The paper's Table I (and an offline reading of Table II) on a mar2015 table.

    With ``dataset`` (a published ``datasets/mar2015/<version>/`` directory) its ``features.parquet`` (or
    ``table`` if given) is evaluated on ``splits/prediction.json`` and ``splits/leave-one-tool-pose-out.json``,
    refused when the table changed; with only ``table`` both splits are generated from ``tool_pose``.
    Category discovery runs on all affordance vectors (1000 rounds, K = 2 … ⌈tool-poses/2⌉); the prediction
    test clusters each training part into K_best categories, the leave-one-out test keeps the prototypes
    discovered on all data (as the authors' code does) and is repeated with prototypes from the training
    tool-poses only (``loo_*_no_leak``); trivial baselines run on every fold (``results["baselines"]``).
    ``categories`` fixes the number of categories instead (the authors' code also runs with K = 3 alone): the
    prototypes are then the best of the k-means replicates with that K on all data, and discovery still runs
    for ``k_best`` and its histogram. ``quick`` runs 50 rounds and at most two 5 × 5 grid rounds. Writes
    ``results.json`` (same inputs and seed → same bytes), ``results.md`` and ``figures/*.png`` under ``out``;
    returns the results.
    """
    from afford_data.provenance import collect, write_atomic
    from learners import mar2015_report

    feature_table, splits = _load(dataset, table)
    X, Y = feature_table.view("tool"), cap_effects(feature_table.view("effect"))
    groups = feature_table.column(GROUP_COLUMN).astype(str)
    budget = QUICK if quick else FULL
    seeds = np.random.SeedSequence(seed).spawn(1 + sum(len(split.folds) for split, _ in splits.values()))
    stream = iter(int(s.generate_state(1)[0]) for s in seeds[1:])
    fold_seeds = {key: [next(stream) for _ in split.folds] for key, (split, _) in splits.items()}

    discovery, reference = _categories(Y, groups, budget, seeds[0], categories)
    k_best, k_max, k_used = discovery.n_clusters_, discovery.k_range[1], len(reference)

    def model(seed_: int, prototypes: np.ndarray | None = None) -> ToolAffordanceModel:
        classifier = RecursiveGridSearchSVC(max_rounds=budget["max_rounds"], n_points=budget["n_points"])
        return ToolAffordanceModel(n_categories=k_used, prototypes=prototypes, n_init=budget["n_init"],
                                   classifier=classifier, random_state=seed_)

    scores: dict[str, list[float]] = {name: [] for name in PAPER if not name.startswith("k_best")}
    baseline_scores: dict[str, dict[str, list[float]]] = {name: {} for name in scores}
    # (run, split, metric suffix, prototypes): the authors' leave-one-out keeps the prototypes found on all
    # the data (the held-out tool-pose's effects shape them); the no-leak one clusters the training part, as
    # the prediction split does, with the same K and fold seeds.
    runs = (("prediction", "prediction", "", None), ("leave_one_out", "leave_one_out", "", reference),
            ("leave_one_out_no_leak", "leave_one_out", "_no_leak", None))
    confusion = {key: np.zeros((k_used, k_used), dtype=np.int64) for key, *_ in runs}
    folds: dict[str, list[dict[str, Any]]] = {key: [] for key, *_ in runs}
    for key, split_key, suffix, prototypes in runs:
        prefix = "prediction" if split_key == "prediction" else "loo"

        def metric_name(name: str, prefix: str = prefix, suffix: str = suffix) -> str:
            return name if name.startswith("action") else f"{prefix}_{name}{suffix}"

        for fold, fold_seed in tracked(zip(splits[split_key][0].folds, fold_seeds[split_key], strict=True),
                                       f"learn mar2015 {key}", unit="fold"):
            train, test = feature_table.rows(fold.train), feature_table.rows(fold.test)
            fitted = model(fold_seed, prototypes).fit(X[train], Y[train])
            with_actions = split_key == "prediction"
            record, truth, guess = _score_fold(fitted, X[test], Y[test], with_actions=with_actions)
            aligned = _alignment(fitted.prototypes_, reference)
            np.add.at(confusion[key], (aligned[truth], aligned[guess]), 1)
            for name, value in record.items():
                scores[metric_name(name)].append(value)
            fold_baselines, stumps = _baselines(fitted, X, Y, train, test, truth, feature_table.views["tool"],
                                                with_actions=with_actions)
            for name, per_baseline in fold_baselines.items():
                for baseline, value in per_baseline.items():
                    baseline_scores[metric_name(name)].setdefault(baseline, []).append(value)
            folds[key].append({"name": fold.name, "n_train": len(train), "n_test": len(test), **record,
                               "held_out": sorted(set(groups[test])) if split_key == "leave_one_out" else None,
                               "svm": {k: float(v) for k, v in fitted.classifier_.best_params_.items()},
                               "svm_edge": fitted.classifier_.edge_params_,
                               "baselines": {metric_name(n): v for n, v in fold_baselines.items()},
                               "stumps": {metric_name(n): v for n, v in stumps.items()}})

    labels = nearest_prototype(Y, reference)
    sklearn_best = int(discovery.k_values_[np.argmax(discovery.winner_counts_["sklearn"])])
    metrics = {name: _metric(values, PAPER[name]) for name, values in scores.items()}
    for name, value, winners in (("k_best", k_best, discovery.winners_["somtoolbox"]),
                                 ("k_best_sklearn_db", sklearn_best, discovery.winners_["sklearn"])):
        metrics[name] = {"mean": float(value), "std": float(np.std(winners)), "paper": PAPER[name],
                         "folds": [int(value)]}
    k_labels = {"k_best": k_best_label(k_best, k_max), "k_best_sklearn_db": k_best_label(sklearn_best, k_max)}
    warning_lines = [f"{name} is {label}: the top of the range K = 2 … {k_max} was the most frequent winner, so "
                     "the data may hold more categories than the range allows"
                     for name, label in k_labels.items() if label.startswith("≥")]
    warning_lines += [f"{key}: {line}" for key, fold_list in folds.items() if (line := edge_summary(fold_list))]
    results = {
        "protocol": PROTOCOL,
        "metrics": {name: metrics[name] for name in PAPER},
        "baselines": {name: baselines.summarise(per_baseline) for name, per_baseline in baseline_scores.items()},
        "warnings": warning_lines,
        "categories": {
            "k_values": discovery.k_values_.tolist(),
            "winner_counts": {v: c.tolist() for v, c in discovery.winner_counts_.items()},
            "k_best": k_best, "k_best_labels": k_labels, "best_round": discovery.best_round_,
            "k": k_used, "k_source": "discovered" if categories is None else "fixed",
            "prototypes_m": reference.round(12).tolist(),
            "sizes": np.bincount(labels, minlength=k_used).tolist(),
            "members": [_members(groups[labels == k]) for k in range(k_used)],
        },
        "folds": folds,
        "confusion": {"labels": list(range(k_used)), **{k: m.tolist() for k, m in confusion.items()}},
        "provenance": collect({
            "table": {"sha256": feature_table.sha256, "rows": len(feature_table),
                      "provenance": feature_table.provenance},
            "splits": {key: {"name": split.name, "generator": split.generator, "source": source,
                             "table_sha256": split.table_sha256} for key, (split, source) in splits.items()},
        }),
        "config": {
            "seed": seed, "quick": quick, **budget, "k_range": [2, k_max], "offsets_cm": list(OFFSETS_CM),
            "db_index": discovery.index, "k_selection": discovery.selection,
            "effect_cap_m": [EFFECT_CAP_M, EFFECT_CAP_VALUE_M], "goal_displacement_m": GOAL_DISPLACEMENT_M,
            "std": "population (ddof=0) over folds; for k_best over the rounds' winners",
            "seeds": "numpy SeedSequence(seed).spawn(1 + n_folds): discovery, then each fold in split order",
            "grid_search": {k: v for k, v in model(0).classifier.get_params().items() if k != "random_state"},
            "loo_no_leak": "leave-one-tool-pose-out with the K of the all-data discovery, but prototypes from the "
                           "best of n_init k-means on the training tool-poses only (and the same fold seeds)",
            "baselines": {
                "accuracy": "classifiers fitted on the training part's tool features and the categories its trials "
                            "were labelled with (the method's training labels); scored against the category of "
                            "the recorded test effects",
                **baselines.DESCRIPTIONS["classification"],
                "rmse and action_*": "regressors of the 11 effects fitted on the training part's tool features "
                                     "and recorded effects; the action is the offset of the largest predicted effect",
                **{f"{name} (effects)": text for name, text in baselines.DESCRIPTIONS["regression"].items()},
            },
        },
    }
    if quick:
        results["note"] = mar2015_report.quick_note(results)
    out = Path(out)
    write_atomic(out / "results.json", (json.dumps(results, indent=2, allow_nan=False) + "\n").encode())
    figures = mar2015_report.figures(out / "figures", discovery, results)
    write_atomic(out / "results.md", mar2015_report.report(results, figures, METRIC_TITLES).encode())
    return results


def fit_final_model(*, dataset: Path | None = None, table: Path | None = None, quick: bool = False,
                    seed: int = 0, categories: int | None = None) -> ToolAffordanceModel:
    """The model the robot acts with online (paper §III-C), fitted on every trial of a mar2015 table.

    The table is loaded and checked as by :func:`learn`; the categories are those :func:`learn` finds with
    the same ``quick``, ``seed`` and ``categories`` (its ``results.json`` → ``categories``), and the SVMs,
    with :func:`learn`'s grid search, are trained on all the trials, seeded from a stream no fold of
    :func:`learn` uses.
    """
    feature_table, _ = _load(dataset, table)
    X, Y = feature_table.view("tool"), cap_effects(feature_table.view("effect"))
    budget = QUICK if quick else FULL
    stream = np.random.SeedSequence(seed).spawn(1)[0]  # learn's discovery seed
    _, prototypes = _categories(Y, feature_table.column(GROUP_COLUMN).astype(str), budget, stream, categories)
    classifier = RecursiveGridSearchSVC(max_rounds=budget["max_rounds"], n_points=budget["n_points"])
    model = ToolAffordanceModel(n_categories=len(prototypes), prototypes=prototypes,
                                n_init=budget["n_init"], classifier=classifier,
                                random_state=int(stream.spawn(1)[0].generate_state(1)[0]))
    return model.fit(X, Y)


def _baselines(fitted: ToolAffordanceModel, X: np.ndarray, Y: np.ndarray, train: np.ndarray, test: np.ndarray,
               truth: np.ndarray, feature_names: list[str], *, with_actions: bool
               ) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, Any] | None]]:
    """One fold's trivial baselines, fitted on the training part only, keyed as :func:`_score_fold`'s record:
    category classifiers for ``accuracy`` (the fold's training labels, 1-NN after the method's feature
    normalisation), effect regressors for ``rmse`` and the action measures; each stump's feature and threshold."""
    normalisation = FeatureNormaliser(fitted.outlier_std)
    categories, classifiers = baselines.fit_predict(baselines.classifiers(normalisation), X[train],
                                                    fitted.categories_, X[test])
    effects, regressors = baselines.fit_predict(baselines.regressors(normalisation), X[train], Y[train], X[test])
    scores: dict[str, dict[str, float]] = {
        "accuracy": {name: float(np.mean(guess == truth)) for name, guess in categories.items()},
        "rmse": {name: rmse(Y[test], predicted) for name, predicted in effects.items()},
    }
    if with_actions:
        for name, predicted in effects.items():
            for measure, value in _action_scores(predicted, Y[test]).items():
                scores.setdefault(measure, {})[name] = value
    stumps = {"accuracy": baselines.stump_rule(classifiers[baselines.STUMP], feature_names),
              "rmse": baselines.stump_rule(regressors[baselines.STUMP], feature_names)}
    return scores, stumps


def _categories(Y: np.ndarray, groups: np.ndarray, budget: dict[str, int], stream: np.random.SeedSequence,
                categories: int | None) -> tuple[CategoryDiscovery, np.ndarray]:
    """The discovery on all affordance vectors and the prototypes the experiment uses: the discovered ones,
    or, with ``categories``, the lowest-inertia k-means of that many clusters (seeded from the same stream)."""
    if categories is not None and (not isinstance(categories, numbers.Integral) or not 2 <= categories < len(Y)):
        raise ValueError(f"categories must be an integer from 2 to {len(Y) - 1}, got {categories!r}")
    random_state = int(stream.generate_state(1)[0])
    discovery = _discover(Y, groups, budget, random_state)
    if categories is None:
        return discovery, discovery.cluster_centers_
    runs = batched_kmeans(Y, int(categories), budget["n_init"], random_state=random_state)
    return discovery, runs.centers[np.argmin(runs.inertia)]


def _discover(Y: np.ndarray, groups: np.ndarray, budget: dict[str, int], random_state: int) -> CategoryDiscovery:
    """Category discovery on all affordance vectors, K = 2 … ⌈tool-poses / 2⌉ (at most n − 1)."""
    k_max = min(max(2, math.ceil(len(set(groups)) / 2)), len(Y) - 1)
    discovery = CategoryDiscovery(k_range=(2, k_max), n_rounds=budget["n_rounds"], n_init=budget["n_init"],
                                  random_state=random_state)
    with warnings.catch_warnings():  # K_best at the top of the range: learn's report says "≥ K_max" instead
        warnings.filterwarnings("ignore", message="K_best = .* is the top of k_range", category=UserWarning)
        return discovery.fit(Y)


def _score_fold(model: ToolAffordanceModel, X: np.ndarray, Y: np.ndarray, *, with_actions: bool
                ) -> tuple[dict[str, float], np.ndarray, np.ndarray]:
    """Accuracy and rMSE on held-out trials (and, ``with_actions``, the offline Table II measures: act on
    the prediction, read the recorded effect of that action); the true and predicted categories."""
    truth, guess = model.category_of_effect(Y), model.predict_category(X)
    predicted = model.prototypes_[guess]
    record = {"accuracy": float(np.mean(truth == guess)), "rmse": rmse(Y, predicted)}
    if with_actions:
        record |= _action_scores(predicted, Y)
    return record, truth, guess


def _action_scores(predicted: np.ndarray, Y: np.ndarray) -> dict[str, float]:
    """Act on predicted effects (the offset of the largest, ties: the first) and read the recorded effect of that
    action: how often it displaced the cube, and the absolute error of its predicted effect."""
    action, rows = np.argmax(predicted, axis=1), np.arange(len(Y))
    achieved = Y[rows, action]
    return {"action_goal_accuracy": float(np.mean(achieved > GOAL_DISPLACEMENT_M)),
            "action_effect_error": float(np.mean(np.abs(predicted[rows, action] - achieved)))}


def _members(groups: np.ndarray) -> dict[str, int]:
    """How many trials of each tool-pose a category holds, the most first (ties by name)."""
    names, counts = np.unique(groups, return_counts=True)
    return {str(names[i]): int(counts[i]) for i in sorted(range(len(names)), key=lambda i: (-counts[i], names[i]))}


def _alignment(prototypes: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """For each prototype, the reference prototype it matches (minimum total distance, one to one)."""
    from scipy.optimize import linear_sum_assignment

    rows, columns = linear_sum_assignment(np.linalg.norm(prototypes[:, None] - reference[None], axis=2))
    return columns[np.argsort(rows)]


def _metric(values: list[float], paper: float | None) -> dict[str, Any]:
    return {"mean": float(np.mean(values)), "std": float(np.std(values)), "paper": paper, "folds": values}


def check_table(feature_table: Any) -> None:
    """Refuse (one line) a table this experiment cannot run on: not a mar2015 table, not its schema, rows
    not uniquely identified, missing effects, fewer than two tool-poses. ``publish`` runs the same check,
    so every published mar2015 dataset is learnable."""
    from afford_data.errors import InputError, ValidationFailed
    from afford_data.schemas import MAR2015
    from afford_data.tables import validate_table

    where = feature_table.path or "table"
    if feature_table.protocol != PROTOCOL:
        raise InputError(f"{where}: a {feature_table.protocol} table, not {PROTOCOL}")
    validate_table(feature_table, MAR2015)
    missing = int(np.isnan(feature_table.view("effect")).sum())
    if missing:
        raise ValidationFailed(f"{where}: {missing} missing values in the effect view; "
                               f"{PROTOCOL} needs every trial's 11 effects")
    if len(set(feature_table.column(GROUP_COLUMN))) < 2:
        raise ValidationFailed(f"{where}: {PROTOCOL} needs at least two tool-poses")


def published_splits(feature_table: Any) -> list[Split]:
    """The splits ``afford publish`` writes beside a mar2015 table (paper §III-B): ``prediction`` (3/4 of each
    tool-pose's trials train, seed 0) and ``leave-one-tool-pose-out``."""
    return [per_group_fraction(feature_table, GROUP_COLUMN, 0.75, seed=0, name=PREDICTION_SPLIT),
            leave_one_group_out(feature_table, GROUP_COLUMN, name=LOO_SPLIT)]


def _load(dataset: Path | None, table: Path | None) -> tuple[Any, dict[str, tuple[Any, str]]]:
    """The feature table and its two splits (keyed "prediction", "leave_one_out") with their source."""
    return load_table_and_splits(
        "mar2015", dataset, table, check_table=check_table,
        split_names={"prediction": PREDICTION_SPLIT, "leave_one_out": LOO_SPLIT},
        published_splits=published_splits,
        generated={"prediction": "generated (seed 0, as published)", "leave_one_out": "generated"})
