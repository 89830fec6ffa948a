"""ridge2013 experiment: the 10 × 10-fold manifest, the quick run's results.json (every metric, the paper's
numbers and the baselines beside them), figures, determinism, and the table check."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from afford_data import pipeline
from afford_data.errors import InputError, ValidationFailed
from afford_data.schemas import RIDGE2009, RIDGE2013, RIDGE2013_REDUCED
from afford_data.splits import repeated_permutation_kfold
from afford_data.tables import read_table, write_table
from learners import ridge2013
from learners.ridge2013 import EPOCHS, FEATURE_SETS, ONLINE_LEARNERS, PAPER, learn, published_splits, run_fold

CLASSES = ("left_rotation", "right_rotation", "forward_translation", "forward_topple")
OBJECTS = ("book", "marshmallow_box", "cookie_packet", "biscuit_box", "yoghurt_bottle")
REGIONS = ("top", "bottom", "left", "right", "centre")


def synthetic_rows(n: int = 135, seed: int = 0) -> list[dict]:
    """``n`` pushes of 4 affordance classes, separable with noise: each view is a class prototype plus noise,
    the effect view further apart than the object view (class discovery is easier than prediction)."""
    rng = np.random.default_rng(seed)
    columns = {view: RIDGE2013.view_columns(view) for view in RIDGE2013.views}
    prototypes = {view: rng.uniform(-0.1, 0.1, size=(len(CLASSES), len(cols))) for view, cols in columns.items()}
    rows = []
    for trial in range(n):
        label = trial % len(CLASSES)
        row = {"sample_id": f"ridge2013/synthetic/{trial:05d}", "protocol": "ridge2013", "session": "synthetic",
               "trial_index": trial, "object": OBJECTS[trial % 5], "push_region": REGIONS[(trial // 5) % 5],
               "seed": 1000 + trial, "affordance": CLASSES[label]}
        for view, noise in (("object", 0.03), ("effect", 0.01)):
            values = prototypes[view][label] + noise * rng.normal(size=len(columns[view]))
            row |= dict(zip(columns[view], values.tolist(), strict=True))
        rows.append(row)
    return rows


@pytest.fixture(scope="module")
def table_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ridge2013") / "features.parquet"
    write_table(synthetic_rows(), path, RIDGE2013, provenance={"converter": "synthetic test table"})
    return path


@pytest.fixture(scope="module")
def quick(table_path: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("ridge2013-report")
    return out, learn(out, table=table_path, quick=True, seed=3)


def test_published_splits_are_ten_trials_of_ten_contiguous_folds(table_path: Path) -> None:
    table = read_table(table_path)
    (split,) = published_splits(table)
    assert split.name == "kfold10x10" and len(split.folds) == 100
    for trial in range(10):
        folds = split.folds[10 * trial: 10 * trial + 10]
        tests = [set(fold.test) for fold in folds]
        assert [len(t) for t in tests] == [13] * 9 + [18]  # ⌊135/10⌋, the last takes the remainder
        assert set().union(*tests) == set(table.sample_ids)
        assert all(set(fold.train) == set(table.sample_ids) - set(fold.test) for fold in folds)
    assert split.folds[0].test != split.folds[10].test  # each trial a new permutation
    assert published_splits(table)[0] == split  # seeded


def test_repeated_permutation_kfold_refuses_too_few_rows(table_path: Path) -> None:
    with pytest.raises(ValueError, match="at least"):
        repeated_permutation_kfold(read_table(table_path), 200, 1, seed=0)


def test_quick_results_carry_every_metric_the_paper_and_the_baselines(quick) -> None:
    out, results = quick
    assert json.loads((out / "results.json").read_text()) == results
    metrics = results["metrics"]
    expected = {"class_discovery", "prediction_svm_full", "prediction_svm_reduced"}
    expected |= {f"prediction_{name}_{e}ep_{s}" for name in ONLINE_LEARNERS for e in EPOCHS for s in FEATURE_SETS}
    expected |= {f"class_discovery_{e}ep_{s}" for e in EPOCHS for s in FEATURE_SETS} - {"class_discovery_1ep_full"}
    assert set(metrics) == expected
    assert metrics["prediction_svm_full"]["paper"] == 0.92 and metrics["prediction_svm_reduced"]["paper"] == 0.96
    assert metrics["prediction_grlvq_10ep_full"]["paper"] == 0.85
    assert metrics["prediction_sslvq_frc_10ep_reduced"]["paper"] == 0.87
    assert metrics["class_discovery"]["paper"] == 0.94
    for name, metric in metrics.items():
        assert len(metric["folds"]) == 1 and 0 <= metric["mean"] <= 1 and metric["paper"] == PAPER[name]
        assert set(results["baselines"][name]) == {"majority", "1-NN", "stump"}
    # A separable problem: the batch SVM and class discovery get it, the baselines are what they are.
    assert metrics["prediction_svm_full"]["mean"] == 1.0
    assert metrics["class_discovery_10ep_full"]["mean"] >= 0.9
    assert results["baselines"]["prediction_svm_full"]["majority"]["mean"] < 0.5


def test_quick_results_curves_relevances_and_figures(quick) -> None:
    out, results = quick
    for name in FEATURE_SETS:
        n_features = len(RIDGE2013_REDUCED["object"]) if name == "reduced" else len(RIDGE2013.views["object"])
        for epochs in EPOCHS:
            curve = results["curves"][name][str(epochs)]
            assert len(curve["steps"]) == 3 and curve["steps"][-1] == 122 * epochs  # 135 − 13 test rows
            assert curve["phase_shift_step"] == -(-122 * epochs // 10)  # ⌈T/10⌉
            assert all(len(curve[c]["mean"]) == 3 for c in ("class_discovery", *ONLINE_LEARNERS))
            relevances = results["relevances"][name][str(epochs)]
            assert len(relevances["features"]) == n_features
            for learner in ("grlvq", "srng", "sslvq_frc"):
                assert np.isclose(sum(relevances[learner]["mean"]), 1.0)
                assert len(results["top_features"][name][str(epochs)][learner]) == 5
    assert results["top_features"]["paper"][0] == "object_whole_cx"
    for figure in ("fig6_full_1ep", "fig7_full_10ep", "fig8_reduced_1ep", "fig9_reduced_10ep"):
        assert (out / "figures" / f"{figure}.png").stat().st_size > 10_000
    report = (out / "results.md").read_text()
    assert "Quick run" in report and "92.0 %" in report and "majority" in report and "object_whole_cx" in report


def test_runs_are_seeded(table_path: Path) -> None:
    table = read_table(table_path)
    split = published_splits(table)[0]
    X = table.view("object")
    Y = table.view("effect")
    X, Y = (X - X.min(0)) / np.ptp(X, 0), (Y - Y.min(0)) / np.ptp(Y, 0)
    y = np.unique(table.column("affordance").astype(str), return_inverse=True)[1]
    task = {"X": X, "Y": Y, "y": y, "train": table.rows(split.folds[0].train), "test": table.rows(split.folds[0].test),
            "seed": 7, "epochs": (1,), "n_evaluations": 2, "phase_shift": 0.5, "class_discovery": "xmeans",
            "log2_C": (0,), "log2_gamma": (0,)}
    first, second = run_fold(task), run_fold(task)
    assert json.dumps(first) == json.dumps(second)
    assert json.dumps(run_fold({**task, "seed": 8})) != json.dumps(first)
    assert first["epochs"]["1"]["phase_shift_step"] == 61  # the code's half: 0.5 · 122


def test_check_table_refuses(table_path: Path, tmp_path: Path) -> None:
    other = tmp_path / "ridge2009.parquet"
    rows = [{"sample_id": f"s{i}", "protocol": "ridge2009", "session": "s", "trial_index": i, "object": "o",
             "push_index": i, "seed": i, "affordance": "roll",
             **dict.fromkeys(RIDGE2009.view_columns("object") + RIDGE2009.view_columns("effect"), 0.0)}
            for i in range(3)]
    write_table(rows, other, RIDGE2009, provenance={})
    with pytest.raises(InputError, match="not ridge2013"):
        ridge2013.check_table(read_table(other))
    gappy = synthetic_rows(20)
    gappy[3]["object_top_cz"] = None
    path = tmp_path / "gappy.parquet"
    write_table(gappy, path, RIDGE2013, provenance={})
    with pytest.raises(ValidationFailed, match="missing values"):
        ridge2013.check_table(read_table(path))
    one_class = [row | {"affordance": "left_rotation"} for row in synthetic_rows(20)]
    write_table(one_class, path, RIDGE2013, provenance={})
    with pytest.raises(ValidationFailed, match="two affordance classes"):
        ridge2013.check_table(read_table(path))


@pytest.mark.slow
def test_two_workers_write_the_same_bytes(table_path: Path, quick, tmp_path: Path) -> None:
    out, _ = quick
    learn(tmp_path, table=table_path, quick=True, seed=3, workers=2)
    assert (tmp_path / "results.json").read_bytes() == (out / "results.json").read_bytes()


def test_the_cli_options_reach_the_learner(table_path: Path, quick, tmp_path: Path) -> None:
    _, default = quick
    results = pipeline.learn("ridge2013", tmp_path, table=table_path, quick=True, seed=3, phase_shift=0.5,
                             class_discovery="vote", workers=None, categories=None)
    assert (default["config"]["phase_shift"], default["config"]["class_discovery"]) == (0.1, "xmeans")
    assert (results["config"]["phase_shift"], results["config"]["class_discovery"]) == (0.5, "vote")
