"""Ridge et al. 2009 learner and experiment, on a small synthetic ridge2009-shaped table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import (
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
)

from afford_data.errors import ValidationFailed
from afford_data.schemas import RIDGE2009
from afford_data.splits import leave_one_group_out, load_split, save_split
from afford_data.tables import read_table, write_table
from learners import ridge2009
from learners.ridge2009 import Ridge2009AffordanceLearner

ROLLING = ("wipes", "pepsi", "sprite", "tennis_balls")
SLIDING = ("book", "cd_box", "tea", "carton")


def synthetic_rows(pushes: int = 5, seed: int = 0) -> list[dict]:
    """8 objects × ``pushes``: rolling objects are curved and move far and fast, sliding ones are flat and
    stop soon. Features are a class prototype plus a per-object offset plus per-push noise."""
    rng = np.random.default_rng(seed)
    n_object, n_effect = len(RIDGE2009.views["object"]), len(RIDGE2009.views["effect"])
    prototypes = {"roll": (rng.uniform(size=n_object) + 1.0, 0.6), "slide": (rng.uniform(size=n_object), 0.08)}
    rows = []
    for index, name in enumerate(ROLLING + SLIDING):
        label = "roll" if name in ROLLING else "slide"
        shape, motion = prototypes[label]
        shape = shape + 0.25 * rng.normal(size=n_object)
        for push in range(pushes):
            trial = index * pushes + push
            row = {
                "sample_id": f"ridge2009/synthetic/{trial:05d}", "protocol": "ridge2009", "session": "synthetic",
                "trial_index": trial, "object": name, "push_index": push, "seed": 1000 + trial,
                "affordance": label,
            }
            properties = shape + 0.05 * rng.normal(size=n_object)
            effects = motion * (1 + 0.15 * rng.normal(size=n_effect))
            row |= dict(zip(RIDGE2009.view_columns("object"), properties.tolist(), strict=True))
            row |= dict(zip(RIDGE2009.view_columns("effect"), effects.tolist(), strict=True))
            rows.append(row)
    return rows


@pytest.fixture(scope="module")
def table_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ridge2009") / "features.parquet"
    write_table(synthetic_rows(), path, RIDGE2009, provenance={"converter": "synthetic test table"})
    return path


def arrays(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    table = read_table(path)
    return (table.view("object"), table.view("effect"), table.column("affordance").astype(str),
            table.column("object").astype(str))


# --- the estimator ------------------------------------------------------------------------------------


@pytest.mark.parametrize("check", [
    check_parameters_default_constructible, check_no_attributes_set_in_init, check_get_params_invariance,
    check_set_params,
])
def test_sklearn_parameter_checks(check) -> None:
    # Only the parameter checks apply: fit takes two views (object, effect), not sklearn's (X, y).
    check("Ridge2009AffordanceLearner", Ridge2009AffordanceLearner())


def test_clone_and_paper_defaults() -> None:
    learner = Ridge2009AffordanceLearner(n_epochs=3, random_state=5)
    assert clone(learner).get_params() == learner.get_params()
    defaults = Ridge2009AffordanceLearner().get_params()
    assert (defaults["n_rows"], defaults["n_cols"], defaults["learning_rate"], defaults["n_clusters"],
            defaults["n_neighbors"]) == (10, 10, 0.7, 2, 3)
    assert list(defaults["log2_C"]) == [-1, 0, 1, 2, 3] and list(defaults["log2_gamma"]) == [-4, -3, -2, -1, 0, 1]


@pytest.fixture(scope="module")
def fitted(table_path: Path) -> tuple[Ridge2009AffordanceLearner, tuple]:
    data = arrays(table_path)
    return Ridge2009AffordanceLearner(random_state=0).fit(*data[:3]), data


def test_fit_on_arrays(fitted) -> None:
    learner, (P, R, y, _) = fitted
    assert learner.som_.codebook_.shape == (100, R.shape[1])
    assert set(learner.node_clusters_) == {0, 1}
    np.testing.assert_array_equal(learner.predict_effect(R), learner.training_clusters_)
    assert sorted(learner.cluster_classes_) == ["roll", "slide"]
    np.testing.assert_array_equal(learner.ground_truth(learner.predict_effect(R)), y)  # recognition = 1
    assert np.mean(learner.ground_truth(learner.predict(P)) == y) == 1.0
    assert learner.n_features_in_ == P.shape[1] and learner.n_effect_features_in_ == R.shape[1]


def test_knn_labels_are_the_majority_of_the_three_nearest_nodes(fitted) -> None:
    learner, (_, R, _, _) = fitted
    normalised = learner.effect_scaler_.transform(R)
    for row, label in zip(normalised, learner.predict_effect(R), strict=True):
        nearest = np.argsort(((learner.som_.codebook_ - row) ** 2).sum(axis=1))[:3]
        assert label == np.bincount(learner.node_clusters_[nearest]).argmax()


def test_ties_go_to_the_nearest_voter() -> None:
    learner = Ridge2009AffordanceLearner(n_clusters=3, n_neighbors=3, normalise=False)
    learner.som_ = type("Codebook", (), {"codebook_": np.array([[0.0], [1.0], [2.0], [10.0]])})()
    learner.node_clusters_ = np.array([2, 0, 1, 0])
    np.testing.assert_array_equal(learner._knn_clusters(np.array([[0.1], [1.9], [9.0]])), [2, 1, 0])


def test_grid_search_keeps_the_last_best(fitted) -> None:
    learner, _ = fitted
    assert learner.cv_scores_.shape == (5, 6)
    best = learner.cv_scores_.max()
    last = np.flatnonzero(learner.cv_scores_.ravel() == best)[-1]
    i, j = np.unravel_index(last, learner.cv_scores_.shape)
    assert learner.best_params_ == {"C": 2.0 ** learner.log2_C[i], "gamma": 2.0 ** learner.log2_gamma[j]}


def test_determinism_by_random_state(table_path: Path) -> None:
    P, R, y, _ = arrays(table_path)
    first = Ridge2009AffordanceLearner(random_state=3).fit(P, R, y)
    again = Ridge2009AffordanceLearner(random_state=3).fit(P, R, y)
    np.testing.assert_array_equal(first.som_.codebook_, again.som_.codebook_)
    np.testing.assert_array_equal(first.predict(P), again.predict(P))
    assert first.best_params_ == again.best_params_


def test_refit_without_labels_drops_the_cluster_names(table_path: Path) -> None:
    P, R, y, _ = arrays(table_path)
    learner = Ridge2009AffordanceLearner(n_epochs=2, random_state=0).fit(P, R, y)
    learner.fit(P, R)
    assert not hasattr(learner, "cluster_classes_")
    with pytest.raises(ValueError, match="fit with y"):
        learner.ground_truth([0, 1])


def test_input_errors(fitted) -> None:
    learner, (P, R, _, _) = fitted
    with pytest.raises(NotFittedError):
        Ridge2009AffordanceLearner().predict(P)
    with pytest.raises(ValueError):
        learner.predict(P[:, :5])
    with pytest.raises(ValueError):
        learner.predict_effect(R[:, :5])
    with pytest.raises(ValueError):
        Ridge2009AffordanceLearner().fit(P, R[:-1])
    with pytest.raises(ValueError):
        Ridge2009AffordanceLearner(n_clusters=0).fit(P, R)


# --- the experiment -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def report(table_path: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("report")
    return out, ridge2009.learn(out, table=table_path, seed=0)


def test_whole_experiment_on_a_small_table(report) -> None:
    out, results = report
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "accuracy_per_object.png", "confusion.png", "som_clusters.png"]
    assert json.loads((out / "results.json").read_text()) == results
    assert results["protocol"] == "ridge2009"
    assert set(results["metrics"]) == {"recognition", "prediction_clusters", "prediction_ground_truth"}
    for name, metric in results["metrics"].items():
        assert metric["paper"] == ridge2009.PAPER[name]
        assert len(metric["folds"]) == 8
        assert all(0.0 <= value <= 1.0 for value in metric["folds"])
        assert 0.0 <= metric["mean"] <= 1.0 and metric["std"] >= 0.0
        assert metric["mean"] == pytest.approx(np.mean(metric["folds"]))
    assert sorted(h for fold in results["folds"] for h in fold["held_out"]) == sorted(ROLLING + SLIDING)
    assert results["metrics"]["recognition"]["mean"] == 1.0  # the synthetic effects separate cleanly
    assert {"provenance", "config"} <= results.keys()
    assert results["provenance"]["split"]["source"] == "generated"
    markdown = (out / "results.md").read_text()
    assert "91.56 %" in markdown and "figures/som_clusters.png" in markdown


def test_report_carries_the_trivial_baselines(report) -> None:
    out, results = report
    assert set(results["baselines"]) == set(results["metrics"])
    for name, per_baseline in results["baselines"].items():
        assert set(per_baseline) == {"majority", "1-NN", "stump"}
        for baseline, summary in per_baseline.items():
            assert summary["folds"] == [fold["baselines"][name][baseline] for fold in results["folds"]]
            assert summary["mean"] == pytest.approx(np.mean(summary["folds"]))
    # The majority is each fold's training majority: holding out one of 4 rolling and 4 sliding objects leaves
    # the other class in the majority, wrong on every held-out push.
    assert results["baselines"]["prediction_ground_truth"]["majority"]["folds"] == [0.0] * 8
    assert results["baselines"]["recognition"]["stump"]["mean"] == 1.0  # the synthetic effects: one threshold
    for fold in results["folds"]:
        assert fold["stumps"]["recognition"]["feature"] in RIDGE2009.view_columns("effect")
        assert fold["stumps"]["prediction_ground_truth"]["feature"] in RIDGE2009.view_columns("object")
    markdown = (out / "results.md").read_text()
    assert "## Trivial baselines" in markdown and "| `recognition` | 100.00 % |" in markdown
    flagged = [fold for fold in results["folds"] if fold["svm_edge"]]
    assert bool(results["warnings"]) == bool(flagged)
    assert ("grid edge:" in markdown) == bool(flagged)


def test_an_svm_optimum_on_the_grid_edge_is_flagged(fitted) -> None:
    learner, (P, R, y, _) = fitted
    assert learner.edge_params_ == [name for name, value, grid in (
        ("C", learner.best_params_["C"], learner.log2_C), ("gamma", learner.best_params_["gamma"], learner.log2_gamma))
        if np.log2(value) in (min(grid), max(grid))]
    single_c = clone(learner).set_params(log2_C=(0,), log2_gamma=(-3, -2, -1, 0, 1)).fit(P, R, y)
    assert "C" in single_c.edge_params_  # a one-value axis: its only value is its edge


def test_same_table_and_seed_give_identical_results_bytes(report, table_path: Path, tmp_path: Path) -> None:
    out, _ = report
    ridge2009.learn(tmp_path, table=table_path, seed=0)
    assert (tmp_path / "results.json").read_bytes() == (out / "results.json").read_bytes()


def make_dataset(directory: Path, rows: list[dict]) -> Path:
    """A published-dataset layout: features.parquet and splits/leave-one-object-out.json."""
    table_path = directory / "features.parquet"
    write_table(rows, table_path, RIDGE2009, provenance={"converter": "synthetic test table"})
    split = leave_one_group_out(read_table(table_path), "object", name="leave-one-object-out")
    save_split(split, directory / "splits" / "leave-one-object-out.json")
    return directory


def test_published_split(tmp_path: Path) -> None:
    dataset = make_dataset(tmp_path / "v1", synthetic_rows())
    results = ridge2009.learn(tmp_path / "report", dataset=dataset, quick=True)
    generated = ridge2009.learn(tmp_path / "report-generated", table=dataset / "features.parquet", quick=True)
    assert results["provenance"]["split"]["source"].startswith("published")
    assert results["metrics"] == generated["metrics"]  # the published split is the generated one
    assert results["config"]["quick"] is True


def test_split_on_a_changed_table_is_refused(tmp_path: Path) -> None:
    rows = synthetic_rows()
    dataset = make_dataset(tmp_path / "v1", rows)
    rows[0]["effect_distance"] += 1.0
    write_table(rows, dataset / "features.parquet", RIDGE2009, provenance={"converter": "synthetic test table"})
    with pytest.raises(ValidationFailed, match="sha256"):
        load_split(dataset / "splits" / "leave-one-object-out.json", dataset / "features.parquet")
    with pytest.raises(ValidationFailed, match="sha256"):
        ridge2009.learn(tmp_path / "report", dataset=dataset)
    assert not (tmp_path / "report").exists()


def test_missing_feature_values_are_refused(tmp_path: Path) -> None:
    rows = synthetic_rows()
    rows[3]["object_area"] = None
    write_table(rows, tmp_path / "features.parquet", RIDGE2009, provenance={})
    with pytest.raises(ValidationFailed, match="missing values in the object view"):
        ridge2009.learn(tmp_path / "report", table=tmp_path / "features.parquet")
