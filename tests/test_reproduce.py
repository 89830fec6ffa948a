"""`afford reproduce` end to end through the command line: record, convert, publish and learn from nothing.

One quick ridge2009 run (8 trials) and one ridge2013 run; the quick mar2015 run with its online experiment and the
quick hermans2011 run (its viewing and behaviour sessions) are marked slow.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from afford_data import pipeline
from learners import mar2015_online as online_learner
from recorder import mar2015_online as online_recorder

METRIC_KEYS = {"mean", "std", "paper", "folds"}


def reproduce(protocol: str, out: Path) -> dict[str, Any]:
    """Run ``afford reproduce PROTOCOL --quick --out OUT``; the results it wrote."""
    result = subprocess.run([sys.executable, "-m", "afford_data.cli", "reproduce", protocol, "--quick", "--out",
                             str(out)], capture_output=True, text=True, timeout=1200, check=False)
    assert result.returncode == 0, result.stderr[-2000:]
    note, *metric_lines, last = result.stdout.strip().splitlines()
    assert last == f"report: {out / 'report' / 'results.md'}"
    results = json.loads((out / "report" / "results.json").read_text())
    assert [line.split()[0] for line in metric_lines] == list(results["metrics"])
    assert note == results["note"] and note.startswith("Quick run (`--quick`): ")  # not a failed reproduction
    assert f"\n> **{note}**\n" in (out / "report" / "results.md").read_text().split("## ")[0]
    return results


def assert_metrics(results: dict[str, Any], names: set[str]) -> None:
    assert names <= set(results["metrics"])
    for name in names:
        metric = results["metrics"][name]
        assert set(metric) == METRIC_KEYS, name
        assert isinstance(metric["folds"], list) and metric["folds"], name


def assert_published(dataset: Path, split: str) -> None:
    assert (dataset / "features.parquet").is_file()
    assert (dataset / "splits" / f"{split}.json").is_file()
    assert (dataset / "README.md").is_file()


def test_reproduce_ridge2009_quick_from_nothing(tmp_path: Path) -> None:
    out = tmp_path / "ridge2009"
    results = reproduce("ridge2009", out)
    assert results["protocol"] == "ridge2009"
    assert_metrics(results, {"recognition", "prediction_clusters", "prediction_ground_truth"})
    for metric in results["metrics"].values():
        assert 0.0 <= metric["mean"] <= 1.0
    assert (out / "report" / "results.md").read_text().strip()
    assert list((out / "report" / "figures").glob("*.png"))
    dataset = out / "datasets" / "ridge2009" / "v1"
    assert_published(dataset, "leave-one-object-out")
    assert_regenerates_and_drift_fails(dataset, tmp_path / "drifted", column="effect_distance")


def test_reproduce_ridge2013_quick_from_nothing(tmp_path: Path) -> None:
    out = tmp_path / "ridge2013"
    results = reproduce("ridge2013", out)
    assert results["protocol"] == "ridge2013"
    assert_metrics(results, {"class_discovery", "prediction_svm_full", "prediction_svm_reduced",
                             "prediction_sslvq_frc_10ep_full", "prediction_grlvq_10ep_full"})
    dataset = out / "datasets" / "ridge2013" / "v1"
    assert_published(dataset, "kfold10x10")
    assert "--quick --pushes 3" in (dataset / "README.md").read_text()
    result = afford("doctor", str(dataset), "--regenerate")  # trial 0 and the session's calibration again
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]


def assert_regenerates_and_drift_fails(dataset: Path, drifted: Path, *, column: str) -> None:
    """``afford doctor --regenerate``: the dataset just published regenerates its trial 0; the same dataset with
    one published value of trial 0 changed (as a rig that drifted since would give) fails, naming it."""
    result = afford("doctor", str(dataset), "--regenerate")
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert re.search(r"^ok +regenerates: \S+/00000(/\d+)? recorded and converted again: all \d+ columns agree",
                     result.stdout, flags=re.MULTILINE), result.stdout
    shutil.copytree(dataset, drifted)
    table = pq.read_table(drifted / "features.parquet")
    values = table.column(column).to_pylist()
    first = table.column("trial_index").to_pylist().index(0)
    values[first] *= 1.01
    pq.write_table(table.set_column(table.schema.get_field_index(column), table.schema.field(column),
                                    pa.array(values, table.schema.field(column).type)), drifted / "features.parquet")
    result = afford("doctor", str(drifted), "--regenerate")
    assert result.returncode == 1
    assert re.search(rf"^FAIL +regenerates: \S+/00000(/\d+)? differs .*[: ]{column}: published ", result.stdout,
                     flags=re.MULTILINE), result.stdout


def afford(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "afford_data.cli", *args], capture_output=True, text=True,
                          timeout=1200, check=False)


@pytest.mark.slow
def test_reproduce_mar2015_quick_ends_with_the_online_experiment(tmp_path: Path) -> None:
    out = tmp_path / "mar2015"
    results = reproduce("mar2015", out)
    assert results["protocol"] == "mar2015"
    assert_metrics(results, {"prediction_accuracy", "loo_accuracy", "goal_accuracy", "mean_abs_error"})
    assert 0.0 <= results["metrics"]["goal_accuracy"]["mean"] <= 1.0
    assert len(results["metrics"]["goal_accuracy"]["folds"]) == 9
    trials = results["online"]["trials"]
    assert len(trials) == 9 * online_recorder.QUICK_TRIALS_PER_POSE
    assert results["online"]["rig"]["resolution"] == [320, 240]
    assert online_learner.SECTION in (out / "report" / "results.md").read_text()
    assert (out / "report" / online_learner.FIGURE).is_file()
    dataset = out / "datasets" / "mar2015" / "v1"
    assert_published(dataset, "prediction")
    assert "--quick --trials-per-pose 3" in (dataset / "README.md").read_text()


def test_printed_metrics_mark_online_ones_and_print_counts_as_integers() -> None:
    results = {"protocol": "mar2015", "note": "Quick run (`--quick`): …", "online": {}, "metrics": {
        "prediction_accuracy": {"mean": 0.75, "std": 0.25, "paper": 0.819, "folds": [0.5, 1.0]},
        "k_best": {"mean": 5.0, "std": 0.8, "paper": 3, "folds": [5]},
        "goal_accuracy": {"mean": 0.8, "std": 0.1, "paper": 0.8651, "folds": [0.7, 0.9]},
    }}
    note, accuracy, k_best, online = pipeline.format_metrics(results).splitlines()
    assert note == results["note"]
    assert accuracy.split() == ["prediction_accuracy", "0.7500", "±", "0.2500", "paper", "0.819"]
    assert k_best.split() == ["k_best", "5", "paper", "3"]
    assert online.split()[:2] == ["goal_accuracy", "(online)"]


@pytest.mark.slow
def test_reproduce_hermans2011_quick_records_both_sessions_and_regenerates_every_picture_of_trial_0(
        tmp_path: Path) -> None:
    out = tmp_path / "hermans2011"
    results = reproduce("hermans2011", out)
    assert results["protocol"] == "hermans2011"
    assert_metrics(results, {"attribute_total", "dp_total", "ca_full_total", "ca_chain_total"})
    dataset = out / "datasets" / "hermans2011" / "v1"
    assert_published(dataset, "train-sizes")
    card = (dataset / "README.md").read_text()
    assert "--quick --behaviours" in card and f"afford convert {out / 'recordings' / 'hermans2011-views'} " in card
    pq_table = pq.read_table(dataset / "features.parquet", columns=["pushable", "traversable", "category"])
    assert set(pq_table.column("category").to_pylist()) == {"ball", "book", "box", "container", "shoe", "towel"}
    assert pq_table.column("traversable").null_count == 0  # labelled by the behaviour session
    assert_regenerates_and_drift_fails(dataset, tmp_path / "drifted", column="height_cm")
