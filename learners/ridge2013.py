"""Ridge & Ude 2013: self-supervised multi-view learning of push affordances from action-grounded 3-D features.

The method (``specs/learners.md`` §4, paper §III): an 8×8 hex SOM per view (pre-push ``object`` features,
post-push ``effect`` features), a Hebbian co-occurrence map between them, SOM then self-supervised LVQ in the
input view (the phase shift at one tenth of training, as the paper says; the code's half as an option),
X-means class discovery on the output prototypes, cross-view projection, prototype culling and the FRC
relevances (``learners.lvq.SSLVQ``); online GLVQ, GRLVQ and SRNG on the ground truth, and a batch SVM.

``learn`` runs the paper's evaluation (§IV-A, spec §4.5): 10 trials × 10-fold cross-validation, 1 and 10 epochs,
online evaluation at regular intervals over training, on the full (35 + 35) and the reduced (centroids only)
feature sets; every online learner of a run starts from the same initial codebook. It writes
``results.json``, ``results.md`` and ``figures/`` (like the paper's Figs 6–9).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.model_selection import GridSearchCV, StratifiedKFold
from sklearn.preprocessing import MinMaxScaler
from sklearn.svm import SVC

from afford_data.splits import Split
from learners import baselines
from learners.grid_search import edge_parameters, edge_summary
from learners.inputs import load_table_and_splits
from learners.lvq import GLVQ, GRLVQ, SRNG, SSLVQ, uniform_codebook

PROTOCOL = "ridge2013"
SPLIT_NAME = "kfold10x10"
LABEL_COLUMN = "affordance"
VIEWS = ("object", "effect")
FEATURE_SETS = ("full", "reduced")
EPOCHS = (1, 10)
ONLINE_LEARNERS = ("sslvq", "sslvq_frc", "glvq", "grlvq", "srng")
RELEVANCE_LEARNERS = ("grlvq", "srng", "sslvq_frc")
LEARNER_NAMES = {"sslvq": "SSLVQ", "sslvq_frc": "SSLVQ (FRC)", "glvq": "GLVQ", "grlvq": "GRLVQ", "srng": "SRNG",
                 "svm": "SVM (batch)"}
N_PROTOTYPES = 64  # 8 × 8
PHASE_SHIFT = 0.1  # paper §IV-A ("one tenth of the way through training"); the code: 0.5
# Paper §IV-B/C. Class discovery: "over 94 %" by the end of 1 epoch (full set); 1 epoch: the self-supervised
# learners "reaching a rate of 42 %"; the other 1-epoch and reduced-set numbers are only plotted (None).
PAPER: dict[str, float | None] = {
    "class_discovery": 0.94,
    **{f"class_discovery_{e}ep_{s}": None for s in FEATURE_SETS for e in EPOCHS},
    "prediction_svm_full": 0.92, "prediction_svm_reduced": 0.96,
    **{f"prediction_{name}_{e}ep_{s}": None for s in FEATURE_SETS for e in EPOCHS for name in ONLINE_LEARNERS},
}
PAPER.update({
    "prediction_sslvq_1ep_full": 0.42, "prediction_sslvq_frc_1ep_full": 0.42,
    "prediction_grlvq_10ep_full": 0.85, "prediction_srng_10ep_full": 0.81, "prediction_sslvq_frc_10ep_full": 0.74,
    "prediction_sslvq_10ep_full": 0.66, "prediction_glvq_10ep_full": 0.42, "prediction_sslvq_frc_10ep_reduced": 0.87,
})
del PAPER["class_discovery_1ep_full"]  # that is ``class_discovery``, the number the paper states
# §IV-B3: the features all three relevance learners rank highest after 10 epochs (full set).
PAPER_TOP_FEATURES = ["object_whole_cx", "object_left_cx", "object_right_cx", "object_front_cx", "object_top_cx"]
FIGURES = {("full", 1): "fig6", ("full", 10): "fig7", ("reduced", 1): "fig8", ("reduced", 10): "fig9"}
FULL = {"runs": None, "n_evaluations": 20, "log2_C": tuple(range(-1, 4)), "log2_gamma": tuple(range(-4, 2))}
QUICK = {"runs": 1, "n_evaluations": 3, "log2_C": (-1, 3), "log2_gamma": (-4, 1)}


def feature_columns(view: str, feature_set: str = "full") -> list[str]:
    """The columns of ``view`` in ``feature_set`` (``reduced``: the cells' centroids only, paper §IV-C)."""
    from afford_data.schemas import RIDGE2013, RIDGE2013_REDUCED

    return list(RIDGE2013.view_columns(view) if feature_set == "full" else RIDGE2013_REDUCED[view])


def published_splits(feature_table: Any) -> list[Split]:
    """The splits ``afford publish`` writes beside a ridge2013 table: 10 trials × 10-fold cross-validation,
    each trial a new permutation cut into contiguous folds (Ridge's ``KFoldCVEvaluator``, spec §4.5)."""
    from afford_data.splits import repeated_permutation_kfold

    return [repeated_permutation_kfold(feature_table, 10, 10, seed=0, name=SPLIT_NAME)]


def check_table(feature_table: Any) -> None:
    """Refuse (one line) a table this experiment cannot run on: not a ridge2013 table, not its schema,
    missing feature values or labels, fewer than two affordance classes or than ten pushes."""
    from afford_data.errors import InputError, ValidationFailed
    from afford_data.schemas import RIDGE2013
    from afford_data.tables import validate_table

    where = feature_table.path or "table"
    if feature_table.protocol != PROTOCOL:
        raise InputError(f"{where}: a {feature_table.protocol} table, not {PROTOCOL}")
    validate_table(feature_table, RIDGE2013)
    for view in VIEWS:
        missing = int(np.isnan(feature_table.view(view)).sum())
        if missing:
            raise ValidationFailed(f"{where}: {missing} missing values in the {view} view; "
                                   f"{PROTOCOL} needs complete feature rows")
    labels = feature_table.column(LABEL_COLUMN)
    if any(label is None for label in labels):
        raise ValidationFailed(f"{where}: pushes without an {LABEL_COLUMN} label")
    if len(set(labels)) < 2 or len(labels) < 10:
        raise ValidationFailed(f"{where}: {PROTOCOL} needs at least ten pushes of two affordance classes "
                               "(10-fold cross-validation)")


# --- one run: a fold of one trial, on one feature set -----------------------------------------------


def run_fold(task: dict[str, Any]) -> dict[str, Any]:
    """Train and evaluate every learner on one fold (module-level, so that an executor's worker can run it).

    ``task``: ``X``, ``Y`` (range-normalised views), ``y`` (class codes), ``train``, ``test`` (row indices),
    ``seed``, ``epochs``, ``n_evaluations``, ``phase_shift``, ``class_discovery``, ``log2_C``, ``log2_gamma``.
    Returns the curves (accuracy at each evaluation), the final relevances and cluster counts per number of
    epochs, the SVM's accuracy and the trivial baselines'.
    """
    X, Y, y = task["X"], task["Y"], task["y"]
    train, test = task["train"], task["test"]
    classes = np.unique(y)
    rng = np.random.RandomState(task["seed"])
    input_init = uniform_codebook(X[train], N_PROTOTYPES, rng)  # replicate_initial_conditions
    output_init = uniform_codebook(Y[train], N_PROTOTYPES, rng)
    result: dict[str, Any] = {"epochs": {}}
    for epochs in task["epochs"]:
        order = train[np.concatenate([rng.permutation(len(train)) for _ in range(epochs)])]
        result["epochs"][str(epochs)] = _online(task, order, classes, input_init, output_init,
                                                int(rng.randint(np.iinfo(np.int32).max)))
    result["svm"] = _svm(X[train], y[train], X[test], y[test], task, int(rng.randint(np.iinfo(np.int32).max)))
    result["baselines"] = {}
    for view, data in (("object", X), ("effect", Y)):
        predicted, _ = baselines.fit_predict(baselines.classifiers(MinMaxScaler()), data[train], y[train], data[test])
        result["baselines"][view] = {name: float(np.mean(guess == y[test])) for name, guess in predicted.items()}
    return result


def _online(task: dict[str, Any], order: np.ndarray, classes: np.ndarray, input_init: np.ndarray,
            output_init: np.ndarray, seed: int) -> dict[str, Any]:
    """The online learners trained on ``order`` (row indices, epochs concatenated), evaluated on the test rows
    at ``n_evaluations`` regular points of training."""
    X, Y, y, train, test = task["X"], task["Y"], task["y"], task["train"], task["test"]
    n_steps = len(order)
    checkpoints = np.unique(np.round(np.linspace(0, n_steps, task["n_evaluations"] + 1)[1:]).astype(int))
    sslvq = SSLVQ(n_steps=n_steps, phase_shift=task["phase_shift"], class_discovery=task["class_discovery"],
                  init=input_init, output_init=output_init, random_state=seed)
    supervised = {"glvq": GLVQ(init=input_init), "grlvq": GRLVQ(init=input_init), "srng": SRNG(init=input_init)}
    curves: dict[str, list[float]] = {name: [] for name in ("class_discovery", *ONLINE_LEARNERS)}
    clusters = []
    done = 0
    for checkpoint in checkpoints:
        chunk = order[done:checkpoint]
        done = checkpoint
        sslvq.partial_fit(X[chunk], Y[chunk])
        for model in supervised.values():
            model.partial_fit(X[chunk], y[chunk], classes=classes)
        names = _cluster_classes(sslvq.output_clusters(Y[train]), y[train], sslvq.n_clusters_)
        observed = sslvq.output_clusters(Y[test])
        curves["class_discovery"].append(float(np.mean(names[observed] == y[test])))
        for name, relevance in (("sslvq", "none"), ("sslvq_frc", "frc")):
            predicted = sslvq.set_params(relevance=relevance).predict(X[test])
            curves[name].append(float(np.mean(names[predicted] == y[test])))
        for name, model in supervised.items():
            curves[name].append(float(np.mean(model.predict(X[test]) == y[test])))
        clusters.append(sslvq.n_clusters_)
    relevances = {"grlvq": supervised["grlvq"].relevances_, "srng": supervised["srng"].relevances_,
                  "sslvq_frc": sslvq.relevances_ / sslvq.relevances_.sum()}
    return {"steps": checkpoints.tolist(), "phase_shift_step": sslvq.phase_one_steps_, "curves": curves,
            "relevances": {name: value.tolist() for name, value in relevances.items()}, "n_clusters": clusters,
            "lvq_updates": sslvq.lvq_updates_}


def _cluster_classes(clusters: np.ndarray, y: np.ndarray, n_clusters: int) -> np.ndarray:
    """Each output cluster's ground-truth class: the majority of the training samples whose output BMU lies in
    it (spec §4.3 step 6; ties: the smallest class code); a cluster no training sample falls in takes the
    overall majority class [assume]."""
    counts = np.zeros((n_clusters, int(y.max()) + 1), dtype=int)
    np.add.at(counts, (clusters, y), 1)
    names = counts.argmax(axis=1)
    names[counts.sum(axis=1) == 0] = np.bincount(y).argmax()
    return names


def _svm(X_train: np.ndarray, y_train: np.ndarray, X_test: np.ndarray, y_test: np.ndarray, task: dict[str, Any],
         seed: int) -> dict[str, Any]:
    """Batch RBF C-SVC (Ridge's ``SVMLearner``): grid over log₂C × log₂γ by stratified 5-fold CV on the
    training part, the last best point (≥, C-major) kept, refit, scored on the test part."""
    grid = [{"C": [2.0**c], "gamma": [2.0**g]} for c in task["log2_C"] for g in task["log2_gamma"]]
    n_splits = int(max(2, min(5, np.bincount(y_train)[np.unique(y_train)].min())))
    search = GridSearchCV(SVC(kernel="rbf"), grid[::-1],  # reversed: GridSearchCV keeps the first of tied points
                          cv=StratifiedKFold(n_splits, shuffle=True, random_state=seed))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="The least populated class", category=UserWarning)
        search.fit(X_train, y_train)
    best = (search.best_params_["C"], search.best_params_["gamma"])
    return {"accuracy": float(np.mean(search.predict(X_test) == y_test)), "C": float(best[0]),
            "gamma": float(best[1]), "edge": edge_parameters(np.log2(best), (task["log2_C"], task["log2_gamma"]))}


# --- the experiment -------------------------------------------------------------------------------------


def learn(out: Path, *, dataset: Path | None = None, table: Path | None = None, quick: bool = False,
          seed: int = 0, workers: int = 1, phase_shift: float = PHASE_SHIFT,
          class_discovery: str = "xmeans") -> dict[str, Any]:
    """10 trials × 10-fold cross-validation of every learner (spec §4.5) on a ridge2013 table.

    With ``dataset`` (a published ``datasets/ridge2013/<version>/``) its ``features.parquet`` (or ``table``)
    is evaluated on ``splits/kfold10x10.json``, refused when the table changed; with only ``table`` the split
    is generated (:func:`published_splits`). ``quick`` runs the first fold with three evaluation points and a 2 × 2
    SVM grid. ``workers`` processes share the runs (results do not depend on it); ``phase_shift`` is
    the fraction of training before SSLVQ starts (0.5: the authors' code); ``class_discovery`` ``xmeans``
    (paper) or ``vote`` (code). Writes ``results.json`` (same inputs and seed → same bytes), ``results.md``
    and ``figures/*.png`` under ``out``; returns the results.
    """
    from afford_data.errors import InputError
    from afford_data.provenance import collect, write_atomic

    if class_discovery not in ("xmeans", "vote"):
        raise InputError(f"--class-discovery must be xmeans or vote, got {class_discovery!r}")
    if not 0.0 <= phase_shift < 1.0:
        raise InputError(f"--phase-shift must be a fraction in [0, 1), got {phase_shift}")
    budget = QUICK if quick else FULL
    feature_table, split, split_source = _load(dataset, table)
    folds = split.folds[: budget["runs"]] if budget["runs"] else split.folds
    tasks = make_tasks(feature_table, folds, seed=seed, budget=budget, phase_shift=phase_shift,
                       class_discovery=class_discovery)
    runs = evaluate(tasks, workers=workers)

    results = _summarise(tasks, runs, np.unique(feature_table.column(LABEL_COLUMN).astype(str)))
    results.update({
        "protocol": PROTOCOL,
        "provenance": collect({
            "table": {"sha256": feature_table.sha256, "rows": len(feature_table),
                      "provenance": feature_table.provenance},
            "split": {"name": split.name, "generator": split.generator, "source": split_source,
                      "table_sha256": split.table_sha256, "folds_run": len(folds)},
        }),
        "config": {
            "seed": seed, "quick": quick, "std": "population (ddof=0) over the runs (trial × fold)",
            "run_seeds": "numpy SeedSequence(seed).spawn(runs): one per fold, shared by both feature sets",
            "prototypes": N_PROTOTYPES, "epochs": list(EPOCHS), "evaluations": budget["n_evaluations"],
            "phase_shift": phase_shift, "class_discovery": class_discovery,
            "learners": {"sslvq": SSLVQ().get_params(), "glvq": GLVQ().get_params(),
                         "grlvq": GRLVQ().get_params(), "srng": SRNG().get_params()},
            "svm": {"log2_C": list(budget["log2_C"]), "log2_gamma": list(budget["log2_gamma"]), "cv": 5},
            "normalisation": "min–max per view over all rows (Learner.normalize(Data, 'range'))",
            "relevances": "each learner's relevances normalised to sum 1 (FRC's max-1 scaling divided out)",
            "baselines": {"prediction": "fitted on the training part's object features and ground truth",
                          "class_discovery": "fitted on the training part's effect features and ground truth",
                          **baselines.DESCRIPTIONS["classification"]},
        },
    })
    for entry in results["config"]["learners"].values():
        entry.pop("random_state", None)
    if quick:
        results["note"] = (f"Quick run (`--quick`): {len(folds)} of the {len(split.folds)} folds, "
                           f"{budget['n_evaluations']} evaluation points, a {len(budget['log2_C'])} × "
                           f"{len(budget['log2_gamma'])} SVM grid. A smoke test of the pipeline, not a reproduction "
                           "of the paper (100 runs).")
    out = Path(out)
    write_atomic(out / "results.json", (json.dumps(results, indent=2, allow_nan=False) + "\n").encode())
    figures = _figures(out / "figures", results)
    write_atomic(out / "results.md", _report(results, figures).encode())
    return results


def make_tasks(feature_table: Any, folds: Sequence[Any], *, seed: int, budget: dict[str, Any] = FULL,
               phase_shift: float = PHASE_SHIFT, class_discovery: str = "xmeans") -> list[dict[str, Any]]:
    """One :func:`run_fold` task per fold and feature set: the range-normalised views (over all rows, spec
    §4.1), class codes, the fold's rows and its seed (numpy SeedSequence(seed).spawn(len(folds)))."""
    codes = np.unique(feature_table.column(LABEL_COLUMN).astype(str), return_inverse=True)[1]
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(len(folds))]
    views = {name: {view: MinMaxScaler().fit_transform(np.column_stack(
        [feature_table.column(column).astype(np.float64) for column in feature_columns(view, name)]))
        for view in VIEWS} for name in FEATURE_SETS}
    return [{"X": views[name]["object"], "Y": views[name]["effect"], "y": codes,
             "train": feature_table.rows(fold.train), "test": feature_table.rows(fold.test), "seed": fold_seed,
             "epochs": EPOCHS, "n_evaluations": budget["n_evaluations"], "phase_shift": phase_shift,
             "class_discovery": class_discovery, "log2_C": budget["log2_C"], "log2_gamma": budget["log2_gamma"],
             "feature_set": name, "fold": fold.name}
            for fold, fold_seed in zip(folds, seeds, strict=True) for name in FEATURE_SETS]


def evaluate(tasks: Sequence[dict[str, Any]], *, workers: int = 1) -> list[dict[str, Any]]:
    """:func:`run_fold` of every task on ``workers`` processes (the project's executor, one native thread
    each), in task order."""
    from afford_data.executors import make_executor

    with make_executor("local", workers=workers, native_threads=1) as executor:
        return executor.map_in_order(run_fold, tasks, "learn ridge2013", "run",
                                     lambda i: f"ridge2013 run {tasks[i]['fold']} ({tasks[i]['feature_set']})")


def _metric(values: list[float], paper: float | None) -> dict[str, Any]:
    return {"mean": float(np.mean(values)), "std": float(np.std(values)), "paper": paper,
            "folds": [float(v) for v in values]}


def _summarise(tasks: Sequence[dict[str, Any]], runs: Sequence[dict[str, Any]], class_names: np.ndarray
               ) -> dict[str, Any]:
    """Metrics (the last evaluation of each run), baselines, curves, relevances and top features."""
    metrics: dict[str, dict[str, Any]] = {}
    baseline_scores: dict[str, dict[str, Any]] = {}
    curves: dict[str, Any] = {}
    relevances: dict[str, Any] = {}
    top: dict[str, Any] = {"paper": PAPER_TOP_FEATURES}
    n_clusters: dict[str, Any] = {}
    for name in FEATURE_SETS:
        mine = [run for task, run in zip(tasks, runs, strict=True) if task["feature_set"] == name]
        columns = feature_columns("object", name)
        by_baseline = {view: {b: [run["baselines"][view][b] for run in mine] for b in mine[0]["baselines"][view]}
                       for view in VIEWS}
        metrics[f"prediction_svm_{name}"] = _metric([run["svm"]["accuracy"] for run in mine],
                                                    PAPER[f"prediction_svm_{name}"])
        baseline_scores[f"prediction_svm_{name}"] = baselines.summarise(by_baseline["object"])
        curves[name], relevances[name], top[name], n_clusters[name] = {}, {}, {}, {}
        for epochs in EPOCHS:
            per_epoch = [run["epochs"][str(epochs)] for run in mine]
            discovery = "class_discovery" if (name, epochs) == ("full", 1) else f"class_discovery_{epochs}ep_{name}"
            metrics[discovery] = _metric([e["curves"]["class_discovery"][-1] for e in per_epoch], PAPER[discovery])
            baseline_scores[discovery] = baselines.summarise(by_baseline["effect"])
            for learner in ONLINE_LEARNERS:
                key = f"prediction_{learner}_{epochs}ep_{name}"
                metrics[key] = _metric([e["curves"][learner][-1] for e in per_epoch], PAPER[key])
                baseline_scores[key] = baselines.summarise(by_baseline["object"])
            curves[name][str(epochs)] = {
                "steps": per_epoch[0]["steps"], "phase_shift_step": per_epoch[0]["phase_shift_step"],
                **{curve: {"mean": np.mean([e["curves"][curve] for e in per_epoch], axis=0).tolist(),
                           "std": np.std([e["curves"][curve] for e in per_epoch], axis=0).tolist()}
                   for curve in ("class_discovery", *ONLINE_LEARNERS)},
            }
            relevances[name][str(epochs)] = {"features": columns}
            top[name][str(epochs)] = {}
            for learner in RELEVANCE_LEARNERS:
                values = np.array([e["relevances"][learner] for e in per_epoch])
                relevances[name][str(epochs)][learner] = {"mean": values.mean(axis=0).tolist(),
                                                          "std": values.std(axis=0).tolist()}
                ranked = np.argsort(-values.mean(axis=0), kind="stable")[: len(PAPER_TOP_FEATURES)]
                top[name][str(epochs)][learner] = [columns[i] for i in ranked]
            counts = [e["n_clusters"][-1] for e in per_epoch]
            n_clusters[name][str(epochs)] = {"mean": float(np.mean(counts)), "std": float(np.std(counts)),
                                             "min": int(min(counts)), "max": int(max(counts))}
    folds = [{"fold": task["fold"], "feature_set": task["feature_set"], "n_train": len(task["train"]),
              "n_test": len(task["test"]), "svm": {k: v for k, v in run["svm"].items() if k != "edge"},
              "svm_edge": run["svm"]["edge"],
              "lvq_updates": {e: run["epochs"][e]["lvq_updates"] for e in run["epochs"]}}
             for task, run in zip(tasks, runs, strict=True)]
    warnings_ = [line for line in [edge_summary(folds)] if line]
    return {"metrics": metrics, "baselines": baseline_scores, "warnings": warnings_, "classes": class_names.tolist(),
            "curves": curves,
            "relevances": relevances, "top_features": top, "discovered_clusters": n_clusters, "folds": folds}


def _load(dataset: Path | None, table: Path | None) -> tuple[Any, Split, str]:
    """The feature table, its 10 × 10-fold split and where the split came from."""
    feature_table, splits = load_table_and_splits(
        "ridge2013", dataset, table, check_table=check_table, split_names={"main": SPLIT_NAME},
        published_splits=published_splits)
    return feature_table, *splits["main"]


# --- figures and report ---------------------------------------------------------------------------------


def _figures(directory: Path, results: dict[str, Any]) -> dict[str, str]:
    """Like the paper's Figs 6–9, one per feature set and number of epochs: class discovery and class
    prediction over training (mean ± std over the runs, the phase shift dashed, the batch SVM dotted) and
    the final relevances of GRLVQ, SRNG and SSLVQ (FRC)."""
    from matplotlib.figure import Figure

    directory.mkdir(parents=True, exist_ok=True)
    files = {}
    for (name, epochs), figure in FIGURES.items():
        curve = results["curves"][name][str(epochs)]
        steps = np.asarray(curve["steps"])
        fig = Figure(figsize=(15, 4.5))
        fig.subplots_adjust(left=0.04, right=0.99, bottom=0.25, top=0.88, wspace=0.2)
        discovery, prediction, relevance = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1, 1, 1.6]})
        for ax, learners in ((discovery, ("class_discovery",)), (prediction, ONLINE_LEARNERS)):
            for i, learner in enumerate(learners):
                mean, std = np.asarray(curve[learner]["mean"]), np.asarray(curve[learner]["std"])
                ax.plot(steps, mean, color=f"C{i}", label=LEARNER_NAMES.get(learner, "class discovery"))
                ax.fill_between(steps, mean - std, mean + std, color=f"C{i}", alpha=0.15)
            ax.axvline(curve["phase_shift_step"], color="black", linestyle="--", linewidth=1.5)
            ax.set(xlim=(0, steps[-1]), ylim=(0, 1.05), xlabel="training samples", ylabel="accuracy")
        prediction.axhline(results["metrics"][f"prediction_svm_{name}"]["mean"], color="grey", linestyle=":",
                           label="SVM (batch)")
        discovery.set_title("Class discovery")
        prediction.set_title("Class prediction")
        prediction.legend(fontsize=7, loc="lower right")
        features = results["relevances"][name][str(epochs)]
        width = 0.8 / len(RELEVANCE_LEARNERS)
        for i, learner in enumerate(RELEVANCE_LEARNERS):
            relevance.bar(np.arange(len(features["features"])) + (i - 1) * width, features[learner]["mean"], width,
                          yerr=features[learner]["std"], label=LEARNER_NAMES[learner], error_kw={"linewidth": 0.5})
        relevance.set_xticks(range(len(features["features"])))
        relevance.set_xticklabels([c.removeprefix("object_") for c in features["features"]], rotation=90,
                                  fontsize=6)
        relevance.set(title="Feature relevance (end of training)", ylabel="relevance (Σ = 1)")
        relevance.legend(fontsize=7)
        fig.suptitle(f"{name} feature set, {epochs} epoch{'s' if epochs > 1 else ''} (paper Fig. {figure[3:]}); "
                     f"mean ± std over {len(results['metrics']['class_discovery']['folds'])} run(s)")
        fig.savefig(directory / f"{figure}_{name}_{epochs}ep.png", dpi=90)
        files[(name, epochs)] = f"figures/{figure}_{name}_{epochs}ep.png"
    return {f"{name}_{epochs}": path for (name, epochs), path in files.items()}


def _report(results: dict[str, Any], figures: dict[str, str]) -> str:
    """results.md: the paper's numbers beside ours, the baselines, the top-ranked features and the figures."""
    metrics = results["metrics"]

    def cell(_: str, value: float | None) -> str:
        return "—" if value is None else f"{100 * value:.1f} %"

    def ours(key: str) -> str:
        return f"{100 * metrics[key]['mean']:.1f} % ± {100 * metrics[key]['std']:.1f}"

    lines = [
        "# ridge2013: self-supervised multi-view push affordances",
        "",
        *([f"> **{results['note']}**", ""] if "note" in results else []),
        *(line for warning in results["warnings"] for line in (f"> **Warning:** {warning}.", "")),
        f"10 trials × 10-fold cross-validation ({len(metrics['class_discovery']['folds'])} run(s) here); accuracy at "
        "the end of training, mean ± std over the runs (population std). Phase shift at "
        f"{results['config']['phase_shift']:g} of training; class discovery by {results['config']['class_discovery']}.",
        "",
        "## Class prediction, paper and ours",
        "",
        "| learner | epochs | full: paper | full: ours | reduced: paper | reduced: ours |",
        "|---|---|---|---|---|---|",
        f"| {LEARNER_NAMES['svm']} | batch | {cell('', PAPER['prediction_svm_full'])} | {ours('prediction_svm_full')} "
        f"| {cell('', PAPER['prediction_svm_reduced'])} | {ours('prediction_svm_reduced')} |",
    ]
    for epochs in EPOCHS:
        for learner in ONLINE_LEARNERS:
            full, reduced = f"prediction_{learner}_{epochs}ep_full", f"prediction_{learner}_{epochs}ep_reduced"
            lines.append(f"| {LEARNER_NAMES[learner]} | {epochs} | {cell('', PAPER[full])} | {ours(full)} "
                         f"| {cell('', PAPER[reduced])} | {ours(reduced)} |")
    lines += [
        "",
        "## Class discovery",
        "",
        "Test pushes whose effect falls in an output cluster named with their ground-truth class (paper: "
        "\"over 94 %\" after 1 epoch, full set).",
        "",
        "| feature set | epochs | ours | clusters found (mean, min–max) |",
        "|---|---|---|---|",
    ]
    for name in FEATURE_SETS:
        for epochs in EPOCHS:
            key = "class_discovery" if (name, epochs) == ("full", 1) else f"class_discovery_{epochs}ep_{name}"
            found = results["discovered_clusters"][name][str(epochs)]
            lines.append(f"| {name} | {epochs} | {ours(key)} | {found['mean']:.1f} ({found['min']}–{found['max']}) |")
    lines += [
        "",
        "## Trivial baselines",
        "",
        "Accuracy on the same runs, each baseline fitted on the training part only (object features for "
        "prediction, effect features for class discovery).",
        "",
        *baselines.markdown_table(metrics, results["baselines"], cell),
        "",
        *(f"- {name}: {text}" for name, text in results["config"]["baselines"].items()),
        "",
        "## Top-ranked features",
        "",
        f"Paper (all three learners, 10 epochs, full set): {', '.join(f'`{c}`' for c in PAPER_TOP_FEATURES)}.",
        "",
        "| feature set | epochs | learner | five highest mean relevances |",
        "|---|---|---|---|",
    ]
    for name in FEATURE_SETS:
        for epochs in EPOCHS:
            for learner in RELEVANCE_LEARNERS:
                ranked = results["top_features"][name][str(epochs)][learner]
                listed = ", ".join(f"`{c}`" for c in ranked)
                lines.append(f"| {name} | {epochs} | {LEARNER_NAMES[learner]} | {listed} |")
    lines += ["", "## Figures", ""]
    for key, path in figures.items():
        lines += [f"![{key}]({path})", ""]
    provenance, config = results["provenance"], results["config"]
    lines += [
        "## Provenance",
        "",
        f"- table sha256 `{provenance['table']['sha256']}` ({provenance['table']['rows']} rows)",
        f"- split `{provenance['split']['name']}`, {provenance['split']['source']}, "
        f"{provenance['split']['folds_run']} folds run",
        f"- seed {config['seed']}, quick {config['quick']}; learner parameters in `results.json` → `config`",
        "",
    ]
    return "\n".join(lines)
