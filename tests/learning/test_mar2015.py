"""The mar2015 model (normalisation, prototypes, category prediction, action selection) and the whole
experiment on small synthetic tables written with the MAR2015 schema."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone

import afford_data.provenance
from afford_data.errors import InputError, ValidationFailed
from afford_data.schemas import MAR2015, RIDGE2009
from afford_data.splits import leave_one_group_out, per_group_fraction, save_split
from afford_data.tables import read_table, write_table
from learners import mar2015
from learners.grid_search import RecursiveGridSearchSVC
from learners.mar2015 import FeatureNormaliser, ToolAffordanceModel, cap_effects, rmse

OFFSETS = np.arange(-5, 6)
# Large effects when the hand approaches on the left, in the centre, or on the right (paper Fig. 7).
PROTOTYPES = {"left": 0.2 * np.exp(-((OFFSETS + 4) / 2.5) ** 2), "front": 0.18 * np.exp(-(OFFSETS / 2.5) ** 2),
              "right": 0.2 * np.exp(-((OFFSETS - 4) / 2.5) ** 2)}


def synthetic_rows(n_tools: int = 2, trials: int = 8, seed: int = 0) -> list[dict]:
    """Rows whose effects follow the pose's prototype and whose features separate the poses."""
    rng = np.random.default_rng(seed)
    pose_features = {pose: rng.normal(0, 1, 75) for pose in PROTOTYPES}
    rows = []
    for t in range(n_tools):
        tool_features = rng.normal(0, 1, 75)
        for pose, prototype in PROTOTYPES.items():
            scale = rng.uniform(0.8, 1.1)
            for _ in range(trials):
                index = len(rows)
                effect = np.clip(scale * prototype + rng.normal(0, 0.015, 11), 0, None)
                features = 4 * pose_features[pose] + tool_features + rng.normal(0, 0.5, 75)
                row = {"sample_id": f"t{index:04d}", "protocol": "mar2015", "session": "synthetic",
                       "trial_index": index, "tool": f"tool{t}", "pose": pose, "tool_pose": f"tool{t}/{pose}",
                       "seed": index}
                row |= dict(zip(MAR2015.view_columns("tool"), features.tolist(), strict=True))
                row |= dict(zip(MAR2015.view_columns("effect"), effect.tolist(), strict=True))
                rows.append(row)
    return rows


@pytest.fixture
def fixed_git(monkeypatch: pytest.MonkeyPatch) -> None:
    """Other work in the checkout must not change the provenance between two runs."""
    revision = {"revision": "0" * 40, "dirty": False}
    monkeypatch.setattr(afford_data.provenance, "git_revision", lambda directory: revision)


@pytest.fixture
def small_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    """An even smaller ``quick`` budget where the test is about plumbing rather than the search."""
    monkeypatch.setitem(mar2015.QUICK, "n_rounds", 10)
    monkeypatch.setitem(mar2015.QUICK, "max_rounds", 1)
    monkeypatch.setitem(mar2015.QUICK, "n_points", 3)


@pytest.fixture
def table(tmp_path: Path) -> Path:
    path = tmp_path / "mar2015.parquet"
    write_table(synthetic_rows(), path, MAR2015, provenance={"generator": "tests/learning/test_mar2015.py"})
    return path


# --- the model -----------------------------------------------------------------------------------------


def test_feature_normaliser_uses_training_statistics_only() -> None:
    train = np.array([[1.0, 5.0], [2.0, 5.0], [3.0, 5.0], [1000.0, 5.0]])
    normaliser = FeatureNormaliser(outlier_std=1.0).fit(train)
    median, std = np.median(train[:, 0]), np.std(train[:, 0])
    assert normaliser.threshold_[0] == pytest.approx(median + std)
    cleaned = np.array([1.0, 2.0, 3.0, median])  # 1000 exceeds median + 1 std: replaced by the median
    z = normaliser.transform(train)
    np.testing.assert_allclose(z[:, 0], (cleaned - cleaned.mean()) / cleaned.std())
    np.testing.assert_array_equal(z[:, 1], 0.0)  # a constant feature maps to 0
    test = normaliser.transform(np.array([[np.nan, 5.0], [2000.0, 5.0]]))
    np.testing.assert_allclose(test[:, 0], [0.0, (median - cleaned.mean()) / cleaned.std()])
    with pytest.raises(ValueError, match="outlier_std"):
        FeatureNormaliser(outlier_std=0).fit(train)


def _model_data(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows = synthetic_rows(n_tools=3, trials=6, seed=seed)
    X = np.array([[r[c] for c in MAR2015.view_columns("tool")] for r in rows])
    Y = np.array([[r[c] for c in MAR2015.view_columns("effect")] for r in rows])
    poses = np.array([r["pose"] for r in rows])
    return X, Y, poses


def test_model_learns_categories_and_selects_actions() -> None:
    X, Y, poses = _model_data()
    classifier = RecursiveGridSearchSVC(n_points=5, max_rounds=2)
    model = ToolAffordanceModel(n_categories=3, classifier=classifier, random_state=0).fit(X, Y)
    assert model.prototypes_.shape == (3, 11)
    # Each category is one pose; its prototype peaks where that pose's effect does.
    for pose, prototype in PROTOTYPES.items():
        categories = set(model.categories_[poses == pose])
        assert len(categories) == 1
        assert np.argmax(model.prototypes_[categories.pop()]) == np.argmax(prototype)
    np.testing.assert_array_equal(model.predict_category(X), model.categories_)
    np.testing.assert_array_equal(model.predict(X), model.prototypes_[model.categories_])
    best = {"left": 1, "front": 5, "right": 9}  # offsets −4, 0, +4 cm
    np.testing.assert_array_equal(model.select_action(X), [best[p] for p in poses])
    np.testing.assert_array_equal(model.category_of_effect(Y), model.categories_)
    assert model.classifier_ is not classifier and model.classifier_.random_state is not None


def test_model_keeps_given_prototypes_and_tolerates_missing_features() -> None:
    X, Y, _ = _model_data(seed=1)
    prototypes = np.stack(list(PROTOTYPES.values()))
    X[3, 10] = np.nan
    model = ToolAffordanceModel(prototypes=prototypes, classifier=RecursiveGridSearchSVC(n_points=3, max_rounds=1),
                                random_state=0).fit(X, Y)
    np.testing.assert_array_equal(model.prototypes_, prototypes)
    assert np.isfinite(model.predict(X)).all()
    np.testing.assert_array_equal(clone(model).get_params()["prototypes"], prototypes)
    with pytest.raises(ValueError, match="prototypes must be"):
        ToolAffordanceModel(prototypes=prototypes[:, :5]).fit(X, Y)
    with pytest.raises(ValueError, match="Y must be"):
        ToolAffordanceModel().fit(X, Y[:-1])
    with pytest.raises(ValueError, match="n_categories"):
        ToolAffordanceModel(n_categories=0).fit(X, Y)


def test_effect_cap_and_rmse() -> None:
    np.testing.assert_array_equal(cap_effects(np.array([0.1, 0.4, 0.41, 2.0])), [0.1, 0.4, 0.3, 0.3])
    assert rmse(np.zeros((2, 3)), np.full((2, 3), 0.5)) == 0.5


# --- the experiment ------------------------------------------------------------------------------------


def test_learn_on_a_table(tmp_path: Path, table: Path, fixed_git: None) -> None:
    results = mar2015.learn(tmp_path / "run", table=table, quick=True, seed=3)
    assert results["protocol"] == "mar2015"
    assert list(results["metrics"]) == list(mar2015.PAPER)
    for name, metric in results["metrics"].items():
        assert set(metric) == {"mean", "std", "paper", "folds"} and metric["paper"] == mar2015.PAPER[name]
        if "accuracy" in name:
            assert 0.0 <= metric["mean"] <= 1.0
    metrics = results["metrics"]
    assert metrics["k_best"]["mean"] == 3 and metrics["k_best"]["paper"] == 3
    assert len(metrics["loo_accuracy"]["folds"]) == 6 and len(metrics["prediction_accuracy"]["folds"]) == 1
    assert metrics["prediction_accuracy"]["mean"] == 1.0  # the synthetic poses are easy to tell apart
    assert metrics["prediction_rmse"]["mean"] < 0.03
    assert metrics["action_goal_accuracy"]["mean"] == 1.0
    confusion = np.array(results["confusion"]["leave_one_out"])
    assert confusion.sum() == 48 and np.trace(confusion) / 48 == pytest.approx(metrics["loo_accuracy"]["mean"])
    assert sum(results["categories"]["winner_counts"]["somtoolbox"]) == mar2015.QUICK["n_rounds"]
    assert json.loads((tmp_path / "run" / "results.json").read_text()) == results
    report = (tmp_path / "run" / "results.md").read_text()
    assert "81.9 %" in report and "0.077" in report and "K_best" in report
    figures = sorted(p.name for p in (tmp_path / "run" / "figures").iterdir())
    assert figures == ["confusion.png", "k_best_histogram.png", "loo_per_tool_pose.png", "prototypes.png"]
    for name in figures:
        assert f"figures/{name}" in report


def test_learn_reports_baselines_the_no_leak_loo_and_k_at_the_top(tmp_path: Path, table: Path, fixed_git: None,
                                                                   small_budget: None) -> None:
    results = mar2015.learn(tmp_path / "run", table=table, quick=True, seed=3)
    metrics, baselines = results["metrics"], results["baselines"]
    # Leave-one-out both ways: prototypes from all the data (the authors') and from the training tool-poses only.
    for name in ("loo_accuracy_no_leak", "loo_rmse_no_leak"):
        assert metrics[name]["paper"] is None and len(metrics[name]["folds"]) == 6
    assert [f["held_out"] for f in results["folds"]["leave_one_out_no_leak"]] == [
        f["held_out"] for f in results["folds"]["leave_one_out"]]
    # Every fold metric has its baselines, with the summary of the per-fold values.
    assert set(baselines) == {name for name in metrics if not name.startswith("k_best")}
    for name, per_baseline in baselines.items():
        expected = {"majority", "1-NN", "stump"} if name.endswith(("accuracy", "accuracy_no_leak")) and \
            not name.startswith("action") else {"mean", "1-NN", "stump"}
        assert set(per_baseline) == expected, name
        for summary in per_baseline.values():
            assert set(summary) == {"mean", "std", "folds"}
            assert len(summary["folds"]) == len(metrics[name]["folds"])
    fold = results["folds"]["prediction"][0]
    assert fold["baselines"]["prediction_accuracy"]["1-NN"] == baselines["prediction_accuracy"]["1-NN"]["folds"][0]
    assert fold["stumps"]["prediction_accuracy"]["feature"] in MAR2015.view_columns("tool")
    assert baselines["prediction_accuracy"]["1-NN"]["mean"] == 1.0  # the synthetic poses are easy: 1-NN too
    # The rMSE "mean" baseline is the training part's mean effect vector, predicted for every test trial.
    loaded = read_table(table)
    split = per_group_fraction(loaded, "tool_pose", 0.75, seed=0, name="prediction")
    Y = cap_effects(loaded.view("effect"))
    train, test = loaded.rows(split.folds[0].train), loaded.rows(split.folds[0].test)
    expected_rmse = rmse(Y[test], np.broadcast_to(Y[train].mean(axis=0), Y[test].shape))
    assert baselines["prediction_rmse"]["mean"]["mean"] == pytest.approx(expected_rmse)
    # 6 tool-poses give K = 2 … 3; K_best = 3 is the top, so it reads "≥ 3" with a warning.
    assert results["categories"]["k_best_labels"]["k_best"] == "≥ 3"
    assert any(w.startswith("k_best is ≥ 3") for w in results["warnings"])
    report = (tmp_path / "run" / "results.md").read_text()
    assert "| ≥ 3 ±" in report and "> **Warning:** k_best is ≥ 3" in report
    spread = results["metrics"]["k_best"]["std"]  # a count's spread reads as a count, not 0.703136
    assert f"| ≥ 3 ± {spread:.0f} |" in report if float(spread).is_integer() else f"| ≥ 3 ± {spread:.1f} |" in report
    assert "## Trivial baselines" in report and "| `loo_accuracy_no_leak` |" in report
    assert all(f"{key}: the SVM's grid-search optimum" in report
               for key, folds in results["folds"].items() if any(f["svm_edge"] for f in folds))


def test_learn_with_a_fixed_number_of_categories(tmp_path: Path, table: Path, fixed_git: None,
                                                  small_budget: None) -> None:
    results = mar2015.learn(tmp_path / "fixed", table=table, quick=True, seed=3, categories=2)
    categories = results["categories"]
    assert categories["k_best"] == results["metrics"]["k_best"]["mean"] == 3  # discovery still runs
    assert categories["k"] == 2 and categories["k_source"] == "fixed"
    assert len(categories["prototypes_m"]) == 2 and sum(categories["sizes"]) == 48
    assert np.array(results["confusion"]["leave_one_out"]).shape == (2, 2)
    discovered = mar2015.learn(tmp_path / "discovered", table=table, quick=True, seed=3)
    assert discovered["categories"]["k"] == 3 and discovered["categories"]["k_source"] == "discovered"
    assert "the experiment uses K = 2 (fixed" in (tmp_path / "fixed" / "results.md").read_text()
    model = mar2015.fit_final_model(table=table, quick=True, seed=3, categories=2)
    assert np.allclose(model.prototypes_, categories["prototypes_m"])
    for bad in (1, 48, 2.5):
        with pytest.raises(ValueError, match="categories must be an integer from 2 to 47"):
            mar2015.learn(tmp_path / "bad", table=table, quick=True, categories=bad)


def test_same_seed_same_bytes(tmp_path: Path, table: Path, fixed_git: None, small_budget: None) -> None:
    mar2015.learn(tmp_path / "a", table=table, quick=True, seed=1)
    mar2015.learn(tmp_path / "b", table=table, quick=True, seed=1)
    assert (tmp_path / "a" / "results.json").read_bytes() == (tmp_path / "b" / "results.json").read_bytes()


def test_learn_on_a_published_dataset(tmp_path: Path, table: Path, fixed_git: None, small_budget: None) -> None:
    dataset = tmp_path / "datasets" / "mar2015" / "v1"
    (dataset / "splits").mkdir(parents=True)
    features = dataset / "features.parquet"
    features.write_bytes(table.read_bytes())
    loaded = read_table(features)
    save_split(per_group_fraction(loaded, "tool_pose", 0.75, seed=0, name="prediction"),
               dataset / "splits" / "prediction.json")
    save_split(leave_one_group_out(loaded, "tool_pose", name="leave-one-tool-pose-out"),
               dataset / "splits" / "leave-one-tool-pose-out.json")
    published = mar2015.learn(tmp_path / "published", dataset=dataset, quick=True)
    generated = mar2015.learn(tmp_path / "generated", table=table, quick=True)
    assert published["metrics"] == generated["metrics"]  # the published splits are the generated ones
    assert published["provenance"]["splits"]["prediction"]["source"] == "published (prediction.json)"
    changed = synthetic_rows(seed=5)
    write_table(changed, features, MAR2015, provenance={"generator": "changed"})
    with pytest.raises(ValidationFailed, match="sha256"):
        mar2015.learn(tmp_path / "refused", dataset=dataset, quick=True)


def test_learn_refuses_bad_input(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="dataset directory or a feature table"):
        mar2015.learn(tmp_path / "out")
    other = tmp_path / "ridge.parquet"
    row = {"sample_id": "a", "protocol": "ridge2009", "session": "s", "trial_index": 0, "object": "ball",
           "push_index": 0, "seed": 0, "affordance": "roll"}
    row |= dict.fromkeys([c for v in RIDGE2009.views for c in RIDGE2009.view_columns(v)], 0.0)
    write_table([row], other, RIDGE2009, provenance={})
    with pytest.raises(InputError, match="not mar2015"):
        mar2015.learn(tmp_path / "out", table=other)
    rows = synthetic_rows(trials=4)
    rows[0]["effect_offset_0"] = None
    write_table(rows, tmp_path / "nan.parquet", MAR2015, provenance={})
    with pytest.raises(ValidationFailed, match="missing values in the effect view"):
        mar2015.learn(tmp_path / "out", table=tmp_path / "nan.parquet")
    single = [r for r in synthetic_rows(trials=4) if r["tool_pose"] == "tool0/left"]
    write_table(single, tmp_path / "single.parquet", MAR2015, provenance={})
    with pytest.raises(ValidationFailed, match="two tool-poses"):
        mar2015.learn(tmp_path / "out", table=tmp_path / "single.parquet")
