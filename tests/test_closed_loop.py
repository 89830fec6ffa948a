"""The closed loop (``afford_data.closed_loop``) with mar2015's online experiment (paper §III-C) on a dataset
published from a real quick session, recorded once per module: the default tool set's (the paper's) hook and
Stick, left and right grasps, three trials each (the prediction split needs a test trial); then one online trial
per tool-pose."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import afford_data.provenance
from afford_data import closed_loop, pipeline
from afford_data.errors import InputError
from afford_data.tables import read_table
from converters import mar2015 as converter
from learners import mar2015 as learner
from learners import mar2015_online as online_learner
from recorder import mar2015 as recorder

OPTIONS: dict[str, Any] = {"quick": True, "tools": "hook,Stick", "poses": "left,right", "trials_per_pose": 3,
                           "grasp_turn": 15.0, "image_codec": "png"}
"""A small session whose rig differs from the default in a noise and the image codec, which the online trials
must repeat (and the converter read)."""
SEED = 3
TOOL_POSES = ["Stick/left", "Stick/right", "hook/left", "hook/right"]


@pytest.fixture(scope="module", autouse=True)
def fixed_git() -> Iterator[None]:
    """Other work in the checkout must not change the provenance between two runs."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(afford_data.provenance, "git_revision", lambda directory: {"revision": "0" * 40, "dirty": False})
        yield


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("closed_loop")


@pytest.fixture(scope="module")
def session(work: Path) -> Path:
    return recorder.record_session(work / "recordings" / "quick", seed=SEED, **OPTIONS)


@pytest.fixture(scope="module")
def dataset(work: Path, session: Path) -> Path:
    converter.convert([session], work / "mar2015.parquet")
    return pipeline.publish(work / "mar2015.parquet", "mar2015", "v1", datasets_root=work / "datasets")


RIG_KEYS = ("resolution", "pull_speed", "grasp_turn_deg", "tracker_noise", "render", "image_codec")
"""What of the dataset's recorder config the online trials repeat."""


@pytest.fixture(scope="module")
def rig(session: Path) -> dict[str, Any]:
    return json.loads((session / "session.json").read_text())["config"]


@pytest.fixture(scope="module")
def online(work: Path, dataset: Path, rig: dict[str, Any]) -> dict[str, Any]:
    return closed_loop.run_online_experiment("mar2015", dataset, work / "online", trials=1, seed=SEED, quick=True,
                                             rig=rig)


def test_one_new_trial_per_tool_pose_with_metrics_in_range(online: dict[str, Any]) -> None:
    trials = online["online"]["trials"]
    assert sorted(t["tool_pose"] for t in trials) == TOOL_POSES  # in the online table's order (by sample_id)
    assert online["online"]["failures"] == []
    assert [row["tool_pose"] for row in online["online"]["per_tool_pose"]] == TOOL_POSES
    goal, error = online["metrics"]["goal_accuracy"], online["metrics"]["mean_abs_error"]
    assert set(goal) == set(error) == {"mean", "std", "paper", "folds"}
    assert (goal["paper"], error["paper"]) == (0.8651, 0.064)
    assert len(goal["folds"]) == len(error["folds"]) == len(TOOL_POSES)
    assert 0.0 <= goal["mean"] <= 1.0 and all(value in (0.0, 1.0) for value in goal["folds"])
    assert goal["mean"] == np.mean([t["measured_m"] > learner.GOAL_DISPLACEMENT_M for t in trials])
    assert 0.0 <= error["mean"] < 0.3
    assert error["mean"] == pytest.approx(np.mean([abs(t["predicted_m"] - t["measured_m"]) for t in trials]))


def test_each_pull_is_from_the_offset_of_the_largest_prototype_effect(online: dict[str, Any]) -> None:
    prototypes = np.asarray(online["online"]["prototypes_m"])
    for trial in online["online"]["trials"]:
        prototype = prototypes[trial["category"]]
        assert trial["offset_m"] == recorder.OFFSETS_M[int(np.argmax(prototype))]
        assert trial["predicted_m"] == pytest.approx(prototype.max(), abs=1e-12)


def test_the_categories_are_predicted_from_the_new_trials_features(online: dict[str, Any], work: Path,
                                                                   dataset: Path) -> None:
    model = learner.fit_final_model(dataset=dataset, quick=True, seed=SEED)
    table = read_table(work / "online" / closed_loop.TABLE_FILE)
    assert model.predict_category(table.view("tool")).tolist() == [t["category"] for t in online["online"]["trials"]]
    np.testing.assert_allclose(model.prototypes_, online["online"]["prototypes_m"], atol=1e-12)


def test_the_model_acts_with_the_categories_learn_reports(online: dict[str, Any], dataset: Path, work: Path) -> None:
    results = learner.learn(work / "learn", dataset=dataset, quick=True, seed=SEED)
    assert online["online"]["prototypes_m"] == results["categories"]["prototypes_m"]


def test_the_measured_displacement_is_the_simulators_pull_on_the_datasets_rig(online: dict[str, Any],
                                                                             rig: dict[str, Any]) -> None:
    config = recorder.Config.from_json(rig)
    assert config.grasp_turn_deg == 15.0
    for trial in online["online"]["trials"][:2]:
        tool, pose = trial["tool_pose"].split("/")
        assert recorder.perform_pull(tool, pose, trial["offset_m"], trial["seed"], config=config) == trial["measured_m"]


def test_the_new_trials_are_recorded_afresh_on_the_datasets_rig(online: dict[str, Any], work: Path, dataset: Path,
                                                                rig: dict[str, Any]) -> None:
    old_seeds = set(read_table(dataset / "features.parquet").column("seed").tolist())
    assert not old_seeds & {t["seed"] for t in online["online"]["trials"]}
    for tool_pose, seed in online["online"]["session_seeds"].items():
        state = json.loads((work / "online" / "recordings" / tool_pose.replace("/", "-") / "session.json").read_text())
        assert state["seed"] == seed != SEED
        for key in RIG_KEYS:
            assert state["config"][key] == rig[key], key
        assert [state["config"]["tools"], state["config"]["poses"]] == [[part] for part in tool_pose.split("/")]
    assert online["online"]["rig"] == {key: rig[key] for key in RIG_KEYS}


def test_rerunning_gives_the_same_results(online: dict[str, Any], work: Path, dataset: Path,
                                          rig: dict[str, Any]) -> None:
    again = closed_loop.run_online_experiment("mar2015", dataset, work / "online", trials=1, seed=SEED, quick=True,
                                              rig=rig)
    assert json.dumps(again, sort_keys=True) == json.dumps(online, sort_keys=True)


def test_the_results_merge_into_the_learn_report(online: dict[str, Any], dataset: Path, work: Path) -> None:
    report = work / "report"
    learner.learn(report, dataset=dataset, quick=True, seed=SEED)
    closed_loop.add_to_report("mar2015", report, online)
    first = (report / "results.json").read_bytes(), (report / "results.md").read_text()
    closed_loop.add_to_report("mar2015", report, online)
    assert ((report / "results.json").read_bytes(), (report / "results.md").read_text()) == first
    results = json.loads(first[0])
    assert {"prediction_accuracy", "loo_accuracy", "goal_accuracy", "mean_abs_error"} <= set(results["metrics"])
    assert results["metrics"]["goal_accuracy"] == online["metrics"]["goal_accuracy"]
    assert results["online"]["trials"] == online["online"]["trials"]
    assert first[1].count(online_learner.SECTION) == 1 and "| hook/left | 1 |" in first[1]
    assert (report / online_learner.FIGURE).stat().st_size > 0


def test_no_trials_is_one_clear_error(dataset: Path, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="at least 1"):
        closed_loop.run_online_experiment("mar2015", dataset, tmp_path, trials=0, quick=True)


def test_the_model_acts_with_a_fixed_number_of_categories(dataset: Path, rig: dict[str, Any], tmp_path: Path) -> None:
    online = closed_loop.run_online_experiment("mar2015", dataset, tmp_path, trials=1, seed=SEED, quick=True,
                                               rig=rig, categories=2)
    assert online["online"]["k_best"] == len(online["online"]["prototypes_m"]) == 2
    assert {t["category"] for t in online["online"]["trials"]} <= {0, 1}
