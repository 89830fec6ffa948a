"""Ridge, Skočaj & Leonardis 2009: unsupervised affordance classes from effects, predicted from object properties.

The method (``specs/learners.md`` §3, paper §5): range-normalise each view on the training data; train a
10×10 hex SOM on the result (effect) vectors; k-means its codebook vectors into k affordance clusters;
label each training push by a majority vote of the clusters of its 3 nearest codebook vectors; train an
RBF SVM on the object-property vectors with those labels (grid search over C and γ).

``learn`` runs the paper's evaluation (§6.2) over the leave-one-object-out split and writes
``results.json``, ``results.md`` and ``figures/``.
"""

from __future__ import annotations

import json
import numbers
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator
from sklearn.cluster import KMeans
from sklearn.dummy import DummyClassifier
from sklearn.model_selection import StratifiedKFold
from sklearn.preprocessing import MinMaxScaler
from sklearn.svm import SVC
from sklearn.utils.validation import check_array, check_is_fitted, check_random_state, check_scalar, validate_data

from afford_data.progress import tracked
from afford_data.splits import Split, leave_one_group_out
from learners import baselines
from learners.grid_search import edge_parameters, edge_summary
from learners.inputs import load_table_and_splits
from learners.som import HexSOM, LearningRateSchedule, Neighbourhood, SampleOrder

PROTOCOL = "ridge2009"
SPLIT_NAME = "leave-one-object-out"
GROUP_COLUMN = "object"
LABEL_COLUMN = "affordance"
# Table 1 of the paper; recognition w.r.t. the clusters is "N/A" there (the clusters define it).
PAPER = {"recognition": 1.00, "prediction_clusters": 0.9156, "prediction_ground_truth": 0.9156}
METRIC_TITLES = {
    "recognition": "Recognition (result features) vs ground truth",
    "prediction_clusters": "Prediction (object features) vs affordance clusters",
    "prediction_ground_truth": "Prediction (object features) vs ground truth",
}
QUICK = {"kmeans_n_init": 2, "log2_C": (-1, 1, 3), "log2_gamma": (-4, -2, 0)}


class Ridge2009AffordanceLearner(BaseEstimator):
    """SOM + k-means affordance clusters on effects, KNN labels, RBF SVM on object properties.

    The learner takes two views, ``fit(X_object, X_effect, y=None)``: effects are clustered without
    labels, and the optional ground-truth ``y`` only names each cluster afterwards (majority of the
    training samples labelled with it, as in the paper's §6.2). sklearn's generic estimator checks
    assume ``fit(X, y)`` with one feature matrix and a label vector, which is not this method's
    signature, so only the checks about parameters (get/set_params, clone, no work in ``__init__``)
    are run on it; the fitted behaviour has its own tests.

    Parameters
    ----------
    n_rows, n_cols, learning_rate, learning_rate_schedule, neighbourhood, radius_initial, radius_final,
    n_epochs, sample_order : the ``HexSOM`` on the effect view (paper: 10×10 hexa sheet, α₀ = 0.7;
        the rest are SOM Toolbox defaults, see ``HexSOM``).
    n_clusters : k of k-means, chosen a priori (2: roll / slide).
    kmeans_n_init, kmeans_max_iter : k-means restarts (best SSE kept) and iterations (toolbox: 5, 100).
    n_neighbors : codebook vectors voting on a sample's cluster (3); ties go to the tied cluster of the
        nearest of them (the toolbox breaks ties at random; none occur with 3 voters and 2 clusters).
    log2_C, log2_gamma : the SVM grid (Ridge's ``SVMLearner``: {−1…3} × {−4…1}), searched C-major.
    cv : folds of the stratified cross-validation scoring each grid point (fewer when a cluster has
        fewer training samples); the last best point (≥) wins, then the SVM is refit on all samples.
    normalise : range-normalise each view with training statistics (SOM Toolbox ``'range'``).
    random_state : seeds the SOM, k-means and the cross-validation folds.

    Attributes
    ----------
    object_scaler_, effect_scaler_ : the fitted range normalisations (None without ``normalise``).
    som_ : the fitted HexSOM on normalised effects.
    node_clusters_ : (n_units,) k-means cluster of each SOM unit.
    training_clusters_ : (n_samples,) the KNN cluster label of each training sample.
    classifier_ : the refit SVC (a constant classifier when the training samples fall in one cluster).
    best_params_ : {"C", "gamma"} of the chosen grid point (empty for the constant classifier).
    edge_params_ : the parameters ("C", "gamma") whose chosen value is the smallest or largest of its grid.
    cv_scores_ : (len(log2_C), len(log2_gamma)) mean cross-validated accuracy of each grid point.
    classes_ : ground-truth classes seen in ``y`` (only when ``y`` was given).
    cluster_classes_ : (n_clusters,) ground-truth class of each cluster (only when ``y`` was given).
    """

    def __init__(
        self,
        *,
        n_rows: int = 10,
        n_cols: int = 10,
        learning_rate: float = 0.7,
        learning_rate_schedule: LearningRateSchedule = "inv",
        neighbourhood: Neighbourhood = "gaussian",
        radius_initial: float | None = None,
        radius_final: float | None = None,
        n_epochs: int | None = None,
        sample_order: SampleOrder = "random",
        n_clusters: int = 2,
        kmeans_n_init: int = 5,
        kmeans_max_iter: int = 100,
        n_neighbors: int = 3,
        log2_C: Sequence[float] = (-1, 0, 1, 2, 3),
        log2_gamma: Sequence[float] = (-4, -3, -2, -1, 0, 1),
        cv: int = 5,
        normalise: bool = True,
        random_state: int | np.random.RandomState | None = None,
    ) -> None:
        self.n_rows = n_rows
        self.n_cols = n_cols
        self.learning_rate = learning_rate
        self.learning_rate_schedule = learning_rate_schedule
        self.neighbourhood = neighbourhood
        self.radius_initial = radius_initial
        self.radius_final = radius_final
        self.n_epochs = n_epochs
        self.sample_order = sample_order
        self.n_clusters = n_clusters
        self.kmeans_n_init = kmeans_n_init
        self.kmeans_max_iter = kmeans_max_iter
        self.n_neighbors = n_neighbors
        self.log2_C = log2_C
        self.log2_gamma = log2_gamma
        self.cv = cv
        self.normalise = normalise
        self.random_state = random_state

    def fit(self, X_object: Any, X_effect: Any, y: Any = None) -> Ridge2009AffordanceLearner:
        """Learn affordance clusters from ``X_effect`` and a classifier of them on ``X_object``.

        ``y`` (optional ground-truth classes) is used only to name the clusters, never in training.
        """
        X_object = validate_data(self, X_object, dtype=np.float64)
        X_effect = check_array(X_effect, dtype=np.float64)
        if X_effect.shape[0] != X_object.shape[0]:
            raise ValueError(f"X_object has {X_object.shape[0]} samples but X_effect {X_effect.shape[0]}")
        self._check_params()
        for stale in ("classes_", "cluster_classes_"):  # names from an earlier fit with y
            self.__dict__.pop(stale, None)
        self.n_effect_features_in_ = X_effect.shape[1]
        rng = check_random_state(self.random_state)
        som_seed, kmeans_seed, cv_seed = rng.randint(np.iinfo(np.int32).max, size=3)

        self.object_scaler_ = MinMaxScaler().fit(X_object) if self.normalise else None
        self.effect_scaler_ = MinMaxScaler().fit(X_effect) if self.normalise else None
        P, R = self._object(X_object), self._effect(X_effect)

        self.som_ = HexSOM(
            self.n_rows, self.n_cols, learning_rate=self.learning_rate,
            learning_rate_schedule=self.learning_rate_schedule, neighbourhood=self.neighbourhood,
            radius_initial=self.radius_initial, radius_final=self.radius_final, n_epochs=self.n_epochs,
            sample_order=self.sample_order, random_state=som_seed,
        ).fit(R)
        kmeans = KMeans(n_clusters=self.n_clusters, n_init=self.kmeans_n_init, max_iter=self.kmeans_max_iter,
                        random_state=kmeans_seed)
        self.node_clusters_ = kmeans.fit_predict(self.som_.codebook_)
        self.training_clusters_ = self._knn_clusters(R)
        self._fit_classifier(P, self.training_clusters_, cv_seed)
        if y is not None:
            self._name_clusters(np.asarray(y))
        return self

    def _check_params(self) -> None:
        check_scalar(self.n_clusters, "n_clusters", numbers.Integral, min_val=1)
        if self.n_clusters > self.n_rows * self.n_cols:
            raise ValueError(f"n_clusters={self.n_clusters} exceeds the {self.n_rows * self.n_cols} SOM units")
        check_scalar(self.n_neighbors, "n_neighbors", numbers.Integral, min_val=1,
                     max_val=self.n_rows * self.n_cols)
        check_scalar(self.kmeans_n_init, "kmeans_n_init", numbers.Integral, min_val=1)
        check_scalar(self.kmeans_max_iter, "kmeans_max_iter", numbers.Integral, min_val=1)
        check_scalar(self.cv, "cv", numbers.Integral, min_val=2)
        if len(self.log2_C) == 0 or len(self.log2_gamma) == 0:
            raise ValueError("log2_C and log2_gamma must each hold at least one value")

    def _object(self, X: np.ndarray) -> np.ndarray:
        return X if self.object_scaler_ is None else self.object_scaler_.transform(X)

    def _effect(self, X: np.ndarray) -> np.ndarray:
        return X if self.effect_scaler_ is None else self.effect_scaler_.transform(X)

    def _knn_clusters(self, R: np.ndarray) -> np.ndarray:
        """Majority cluster of the ``n_neighbors`` nearest codebook vectors of each (normalised) row."""
        distances = cdist(R, self.som_.codebook_, "sqeuclidean")
        nearest = np.argsort(distances, axis=1, kind="stable")[:, : self.n_neighbors]
        votes = self.node_clusters_[nearest]
        counts = (votes[:, :, None] == np.arange(self.n_clusters)).sum(axis=1)
        rows = np.arange(len(R))[:, None]
        is_top = counts[rows, votes] == counts.max(axis=1, keepdims=True)
        return votes[rows[:, 0], is_top.argmax(axis=1)]

    def _fit_classifier(self, P: np.ndarray, labels: np.ndarray, cv_seed: int) -> None:
        self.cv_scores_ = np.full((len(self.log2_C), len(self.log2_gamma)), np.nan)
        present, counts = np.unique(labels, return_counts=True)
        if len(present) < 2:
            self.best_params_, self.edge_params_ = {}, []
            self.classifier_ = DummyClassifier(strategy="most_frequent").fit(P, labels)
            return
        n_splits = int(max(2, min(self.cv, counts.min())))
        folds = list(StratifiedKFold(n_splits, shuffle=True, random_state=cv_seed).split(P, labels))
        best = -np.inf
        for i, log2_c in enumerate(self.log2_C):
            for j, log2_g in enumerate(self.log2_gamma):
                params = {"C": 2.0**log2_c, "gamma": 2.0**log2_g}
                self.cv_scores_[i, j] = np.mean([_held_out_accuracy(P, labels, train, test, params)
                                                 for train, test in folds])
                if self.cv_scores_[i, j] >= best:
                    best, self.best_params_ = self.cv_scores_[i, j], params
        self.edge_params_ = edge_parameters(np.log2([self.best_params_["C"], self.best_params_["gamma"]]),
                                            (self.log2_C, self.log2_gamma))
        self.classifier_ = SVC(kernel="rbf", **self.best_params_).fit(P, labels)

    def _name_clusters(self, y: np.ndarray) -> None:
        """Each cluster takes the ground-truth class most of its training samples have (ties: the first
        class in sorted order; a cluster no training sample fell in takes the overall majority class)."""
        if y.shape != self.training_clusters_.shape:
            raise ValueError(f"y must have shape {self.training_clusters_.shape}, got {y.shape}")
        self.classes_, codes = np.unique(y, return_inverse=True)
        overall = np.bincount(codes, minlength=len(self.classes_)).argmax()
        mapping = np.full(self.n_clusters, overall)
        for cluster in range(self.n_clusters):
            members = codes[self.training_clusters_ == cluster]
            if len(members):
                mapping[cluster] = np.bincount(members, minlength=len(self.classes_)).argmax()
        self.cluster_classes_ = self.classes_[mapping]

    def predict(self, X_object: Any) -> np.ndarray:
        """Affordance cluster predicted from object-property features (paper Fig. 6)."""
        check_is_fitted(self, "classifier_")
        X_object = validate_data(self, X_object, dtype=np.float64, reset=False)
        return self.classifier_.predict(self._object(X_object))

    def predict_effect(self, X_effect: Any) -> np.ndarray:
        """Affordance cluster recognised from result features: KNN vote over the SOM codebook."""
        check_is_fitted(self, "classifier_")
        X_effect = check_array(X_effect, dtype=np.float64)
        if X_effect.shape[1] != self.n_effect_features_in_:
            raise ValueError(f"X_effect has {X_effect.shape[1]} features, but the learner was fitted with "
                             f"{self.n_effect_features_in_}")
        return self._knn_clusters(self._effect(X_effect))

    def ground_truth(self, clusters: Any) -> np.ndarray:
        """The ground-truth class named for each cluster id in ``clusters`` (needs ``fit`` with ``y``)."""
        check_is_fitted(self, "classifier_")
        if not hasattr(self, "cluster_classes_"):
            raise ValueError("clusters have no ground-truth names: fit with y to name them")
        return self.cluster_classes_[np.asarray(clusters, dtype=np.intp)]


def _held_out_accuracy(P: np.ndarray, labels: np.ndarray, train: np.ndarray, test: np.ndarray,
                       params: dict[str, float]) -> float:
    """Accuracy on ``test`` of an RBF SVC trained on ``train`` (a constant guess when ``train`` holds one
    class, which happens only when a cluster has fewer training samples than there are CV folds)."""
    if len(np.unique(labels[train])) < 2:
        return float(np.mean(labels[test] == labels[train][0]))
    svc = SVC(kernel="rbf", **params).fit(P[train], labels[train])
    return float(np.mean(svc.predict(P[test]) == labels[test]))


# --- the experiment -------------------------------------------------------------------------------------


def learn(out: Path, *, dataset: Path | None = None, table: Path | None = None, quick: bool = False,
          seed: int = 0) -> dict[str, Any]:
    """Leave-one-object-out evaluation of the paper's three measures (§6.2) on a ridge2009 table.

    With ``dataset`` (a published ``datasets/ridge2009/<version>/`` directory) its ``features.parquet``
    (or ``table`` if given) is evaluated on ``splits/leave-one-object-out.json``, which is refused when the
    table changed; with only ``table`` the split is generated from its ``object`` column. ``quick`` uses a
    coarser SVM grid and fewer k-means restarts. Writes ``results.json`` (same inputs and seed → same
    bytes), ``results.md`` and ``figures/*.png`` under ``out``; returns the results.
    """
    from afford_data.provenance import collect, write_atomic

    feature_table, split, split_source = _load(dataset, table)
    P, R = feature_table.view("object"), feature_table.view("effect")
    y, objects = feature_table.column(LABEL_COLUMN).astype(str), feature_table.column(GROUP_COLUMN).astype(str)
    overrides: dict[str, Any] = dict(QUICK) if quick else {}
    classes = sorted(set(y))
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(len(split.folds) + 1)]

    folds, scores = [], {name: [] for name in PAPER}
    baseline_scores: dict[str, dict[str, list[float]]] = {name: {} for name in PAPER}
    confusion = {"recognition": np.zeros((len(classes),) * 2, int), "prediction": np.zeros((len(classes),) * 2, int)}
    for fold, fold_seed in tracked(zip(split.folds, seeds[:-1], strict=True), "learn ridge2009", unit="fold"):
        train, test = feature_table.rows(fold.train), feature_table.rows(fold.test)
        model = Ridge2009AffordanceLearner(random_state=fold_seed, **overrides).fit(P[train], R[train], y[train])
        predicted, recognised = model.predict(P[test]), model.predict_effect(R[test])
        predicted_class, recognised_class = model.ground_truth(predicted), model.ground_truth(recognised)
        values = {
            "recognition": float(np.mean(recognised_class == y[test])),
            "prediction_clusters": float(np.mean(predicted == recognised)),
            "prediction_ground_truth": float(np.mean(predicted_class == y[test])),
        }
        for name, value in values.items():
            scores[name].append(value)
        fold_baselines, stumps = _baselines(feature_table, P, R, y, train, test, model, recognised)
        for name, per_baseline in fold_baselines.items():
            for baseline, value in per_baseline.items():
                baseline_scores[name].setdefault(baseline, []).append(value)
        for key, guess in (("recognition", recognised_class), ("prediction", predicted_class)):
            np.add.at(confusion[key], ([classes.index(c) for c in y[test]], [classes.index(c) for c in guess]), 1)
        folds.append({
            "name": fold.name, "held_out": sorted(set(objects[test])), "n_train": len(train), "n_test": len(test),
            **values, "svm": {k: float(v) for k, v in model.best_params_.items()}, "svm_edge": model.edge_params_,
            "baselines": fold_baselines, "stumps": stumps,
            "cluster_classes": [str(c) for c in model.cluster_classes_],
        })

    template = Ridge2009AffordanceLearner(**overrides).get_params()
    del template["random_state"]
    results = {
        "protocol": PROTOCOL,
        "metrics": {
            name: {"mean": float(np.mean(values)), "std": float(np.std(values)), "paper": PAPER[name],
                   "folds": values}
            for name, values in scores.items()
        },
        "baselines": {name: baselines.summarise(per_baseline) for name, per_baseline in baseline_scores.items()},
        "warnings": [line for line in [edge_summary(folds)] if line],
        "folds": folds,
        "confusion": {"labels": classes, **{key: matrix.tolist() for key, matrix in confusion.items()}},
        "provenance": collect({
            "table": {"sha256": feature_table.sha256, "rows": len(feature_table),
                      "provenance": feature_table.provenance},
            "split": {"name": split.name, "generator": split.generator, "source": split_source,
                      "table_sha256": split.table_sha256},
        }),
        "config": {
            "seed": seed, "quick": quick, "std": "population (ddof=0) over folds",
            "fold_seeds": "numpy SeedSequence(seed).spawn(n_folds + 1): one per fold, the last for the figure model",
            "learner": {key: list(value) if isinstance(value, tuple) else value for key, value in template.items()},
            "baselines": {
                "recognition": "fitted on the training part's result features and ground truth",
                "prediction_clusters": "fitted on the training part's object features and the method's training "
                                       "clusters, scored against the clusters the method recognises from the test "
                                       "part's results",
                "prediction_ground_truth": "fitted on the training part's object features and ground truth",
                **baselines.DESCRIPTIONS["classification"],
            },
        },
    }
    if quick:
        results["note"] = _quick_note(results)
    out = Path(out)
    write_atomic(out / "results.json", (json.dumps(results, indent=2, allow_nan=False) + "\n").encode())
    overall = Ridge2009AffordanceLearner(random_state=seeds[-1], **overrides).fit(P, R, y)
    figures = _figures(out / "figures", overall, R, y, results)
    write_atomic(out / "results.md", _report(results, figures).encode())
    return results


def _baselines(feature_table: Any, P: np.ndarray, R: np.ndarray, y: np.ndarray, train: np.ndarray,
               test: np.ndarray, model: Ridge2009AffordanceLearner, recognised: np.ndarray
               ) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, Any] | None]]:
    """Each trivial baseline's accuracy on one fold, per metric, fitted on the training part only (1-NN after
    the method's range normalisation), and the feature and threshold of each metric's stump."""
    tasks = {
        "recognition": ("effect", R, y[train], y[test]),
        "prediction_clusters": ("object", P, model.training_clusters_, recognised),
        "prediction_ground_truth": ("object", P, y[train], y[test]),
    }
    scores, stumps = {}, {}
    for name, (view, X, labels, truth) in tasks.items():
        predicted, fitted = baselines.fit_predict(baselines.classifiers(MinMaxScaler()), X[train], labels, X[test])
        scores[name] = {baseline: float(np.mean(guess == truth)) for baseline, guess in predicted.items()}
        stumps[name] = baselines.stump_rule(fitted[baselines.STUMP], feature_table.views[view])
    return scores, stumps


def check_table(feature_table: Any) -> None:
    """Refuse (one line) a table this experiment cannot run on: not a ridge2009 table, not its schema,
    rows not uniquely identified, missing feature values, fewer than two objects. ``publish`` runs the
    same check, so every published ridge2009 dataset is learnable."""
    from afford_data.errors import InputError, ValidationFailed
    from afford_data.schemas import RIDGE2009
    from afford_data.tables import validate_table

    where = feature_table.path or "table"
    if feature_table.protocol != PROTOCOL:
        raise InputError(f"{where}: a {feature_table.protocol} table, not {PROTOCOL}")
    validate_table(feature_table, RIDGE2009)
    for view in ("object", "effect"):
        missing = int(np.isnan(feature_table.view(view)).sum())
        if missing:
            raise ValidationFailed(f"{where}: {missing} missing values in the {view} view; "
                                   f"{PROTOCOL} needs complete feature rows")
    if len(set(feature_table.column(GROUP_COLUMN))) < 2:
        raise ValidationFailed(f"{where}: {PROTOCOL} needs pushes of at least two objects (leave-one-object-out)")


def published_splits(feature_table: Any) -> list[Split]:
    """The splits ``afford publish`` writes beside a ridge2009 table: leave-one-object-out (paper §4)."""
    return [leave_one_group_out(feature_table, GROUP_COLUMN, name=SPLIT_NAME)]


def _load(dataset: Path | None, table: Path | None) -> tuple[Any, Any, str]:
    """The feature table, its leave-one-object-out split and where the split came from."""
    feature_table, splits = load_table_and_splits(
        "ridge2009", dataset, table, check_table=check_table, split_names={"main": SPLIT_NAME},
        published_splits=published_splits)
    return feature_table, *splits["main"]


def _figures(directory: Path, model: Ridge2009AffordanceLearner, R: np.ndarray, y: np.ndarray,
             results: dict[str, Any]) -> dict[str, str]:
    """The SOM cluster map, the pooled confusion matrices and the accuracy per held-out object."""
    from matplotlib.figure import Figure
    from matplotlib.patches import RegularPolygon

    directory.mkdir(parents=True, exist_ok=True)
    files = {"cluster_map": "som_clusters.png", "confusion": "confusion.png", "per_object": "accuracy_per_object.png"}
    colours = [f"C{i % 10}" for i in range(model.n_clusters)]

    fig = Figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot()
    som = model.som_
    hits = np.bincount(som.bmu(model._effect(R)), minlength=som.n_units)
    for (x, yy), cluster, count in zip(som.lattice_coordinates_, model.node_clusters_, hits, strict=True):
        ax.add_patch(RegularPolygon((x, yy), numVertices=6, radius=1 / np.sqrt(3), facecolor=colours[cluster],
                                    edgecolor="white", alpha=0.85))
        if count:
            ax.text(x, yy, str(count), ha="center", va="center", fontsize=7)
    for cluster, name in enumerate(model.cluster_classes_):
        ax.plot([], [], "h", color=colours[cluster], markersize=10, label=f"cluster {cluster} → {name}")
    ax.set(xlim=(-0.8, model.n_cols + 0.3), ylim=(model.n_rows * np.sqrt(0.75), -0.8), aspect="equal",
           xticks=[], yticks=[], title=f"SOM {model.n_rows}×{model.n_cols} clusters (k-means on the codebook)\n"
                                        f"fitted on all {len(R)} samples; numbers: samples per unit")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=min(model.n_clusters, 4), frameon=False)
    fig.savefig(directory / files["cluster_map"], dpi=120, bbox_inches="tight")

    confusion = results["confusion"]
    labels = confusion["labels"]
    fig = Figure(figsize=(8, 3.8))
    for i, key in enumerate(("recognition", "prediction")):
        ax = fig.add_subplot(1, 2, i + 1)
        matrix = np.asarray(confusion[key])
        ax.imshow(matrix, cmap="Blues")
        for (row, col), count in np.ndenumerate(matrix):
            ax.text(col, row, str(count), ha="center", va="center",
                    color="white" if count > matrix.max() / 2 else "black")
        ax.set(xticks=range(len(labels)), yticks=range(len(labels)), xticklabels=labels, yticklabels=labels,
               xlabel="named cluster", ylabel="ground truth" if i == 0 else "",
               title=f"{key} ({'result' if key == 'recognition' else 'object'} features)")
    fig.suptitle("Held-out pushes, pooled over the leave-one-object-out folds")
    fig.savefig(directory / files["confusion"], dpi=120, bbox_inches="tight")

    folds = results["folds"]
    fig = Figure(figsize=(max(6.4, 0.9 * len(folds)), 3.8))
    ax = fig.add_subplot()
    width = 0.8 / len(PAPER)
    for i, name in enumerate(PAPER):
        ax.bar(np.arange(len(folds)) + (i - 1) * width, [f[name] for f in folds], width, label=name)
    ax.set(xticks=range(len(folds)), xticklabels=[", ".join(f["held_out"]) for f in folds], ylim=(0, 1.2),
           yticks=np.linspace(0, 1, 6), ylabel="accuracy", title="Accuracy per held-out object")
    ax.tick_params(axis="x", labelrotation=30)
    ax.legend(loc="upper center", ncol=len(PAPER), fontsize=8, frameon=False)
    fig.savefig(directory / files["per_object"], dpi=120, bbox_inches="tight")
    return {key: f"figures/{name}" for key, name in files.items()}


def _quick_note(results: dict[str, Any]) -> str:
    """What a ``--quick`` run measured, so that its numbers are not read as a failed reproduction."""
    per_object = sorted({fold["n_test"] for fold in results["folds"]})
    sizes = "–".join(map(str, per_object[:: max(1, len(per_object) - 1)]))
    return (f"Quick run (`--quick`): {results['provenance']['table']['rows']} pushes, {sizes} per object, so each "
            f"fold tests {sizes} push(es) of the held-out object; a {len(QUICK['log2_C'])} × "
            f"{len(QUICK['log2_gamma'])} SVM grid and {QUICK['kmeans_n_init']} k-means restarts. A smoke test of "
            "the pipeline, not a reproduction of Table 1 (160 pushes, 20 per object, the full grid).")


def _report(results: dict[str, Any], figures: dict[str, str]) -> str:
    """results.md: the paper's Table 1 beside ours, the folds, the figures and what produced them; a
    ``--quick`` run says so first."""
    metrics = results["metrics"]

    def ours(name: str) -> str:
        return f"{100 * metrics[name]['mean']:.2f} % ± {100 * metrics[name]['std']:.2f}"

    lines = [
        "# ridge2009: unsupervised affordances from object properties",
        "",
        *([f"> **{results['note']}**", ""] if "note" in results else []),
        *(line for warning in results["warnings"] for line in (f"> **Warning:** {warning}.", "")),
        "Leave-one-object-out cross-validation; mean ± std over folds (population std).",
        "",
        "## Table 1, paper and ours",
        "",
        "| | affordance clusters, paper | affordance clusters, ours | ground truth, paper | ground truth, ours |",
        "|---|---|---|---|---|",
        f"| Recognition | N/A | N/A | {100 * PAPER['recognition']:.2f} % | {ours('recognition')} |",
        f"| Prediction | {100 * PAPER['prediction_clusters']:.2f} % | {ours('prediction_clusters')} "
        f"| {100 * PAPER['prediction_ground_truth']:.2f} % | {ours('prediction_ground_truth')} |",
        "",
        *(f"- `{name}`: {title}" for name, title in METRIC_TITLES.items()),
        "",
        "## Trivial baselines",
        "",
        "Accuracy on the same folds, each baseline fitted on the training part only.",
        "",
        *baselines.markdown_table(metrics, results["baselines"], lambda _, value: f"{100 * value:.2f} %",
                                  results["folds"]),
        "",
        *(f"- {name}: {text}" for name, text in results["config"]["baselines"].items()),
        "",
        "## Folds",
        "",
        "| fold | held out | train / test | recognition | prediction (clusters) | prediction (ground truth) "
        "| SVM C, γ | cluster names |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for fold in results["folds"]:
        svm = f"{fold['svm']['C']:g}, {fold['svm']['gamma']:g}" if fold["svm"] else "constant"
        svm += f" (grid edge: {', '.join(fold['svm_edge'])})" if fold["svm_edge"] else ""
        lines.append(
            f"| {fold['name']} | {', '.join(fold['held_out'])} | {fold['n_train']} / {fold['n_test']} "
            f"| {fold['recognition']:.3f} | {fold['prediction_clusters']:.3f} | {fold['prediction_ground_truth']:.3f} "
            f"| {svm} | {', '.join(fold['cluster_classes'])} |"
        )
    provenance, config = results["provenance"], results["config"]
    lines += [
        "",
        "## Figures",
        "",
        f"![SOM cluster map]({figures['cluster_map']})",
        "",
        f"![Confusion matrices]({figures['confusion']})",
        "",
        f"![Accuracy per held-out object]({figures['per_object']})",
        "",
        "## Provenance",
        "",
        f"- table sha256 `{provenance['table']['sha256']}` ({provenance['table']['rows']} rows)",
        f"- split `{provenance['split']['name']}`, {provenance['split']['source']}",
        f"- seed {config['seed']}, quick {config['quick']}; learner parameters in `results.json` → `config`",
        "",
    ]
    return "\n".join(lines)
