"""hermans2011's closed loop, the clean-up task (``recorder.hermans2011_online``, ``learners.hermans2011_online``):
the clean-up behaviours in the simulator against the target region, the choice rule, the baselines and the
report; and, slow, the online experiment end to end on a tiny dataset recorded here."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pytest

from afford_data import closed_loop, pipeline
from afford_data.errors import InputError
from afford_data.schemas import HERMANS2011_BEHAVIOURS, HERMANS2011_CLEANUP
from afford_data.tables import FeatureTable, read_table
from converters import hermans2011 as converter
from learners import hermans2011_online as online_learner
from recorder import hermans2011, hermans2011_behaviours
from recorder import hermans2011_online as online_recorder
from recorder.hermans2011_online import PLACE_M, REGION_DEPTH_M, REGION_DISTANCE_M, CleanUp, clean_up

NONE = dict.fromkeys(online_learner.AFFORDANCE_OF.values(), False)


# --- the clean-up behaviours in the simulator

def test_a_pushed_box_ends_in_the_region_and_the_same_push_misses_a_farther_one() -> None:
    near = clean_up("box_01", "push", 0.0)
    far = clean_up("box_01", "push", 0.0, distance_m=2.0)
    assert near["success"] and near["in_region"] and near["upright"]
    assert near["object_toward_m"] >= REGION_DISTANCE_M and abs(near["object_beside_m"]) < 0.05
    assert not far["success"] and not far["in_region"]
    moved = {k: v for k, v in near.items() if k not in ("success", "in_region")}
    assert moved == {k: v for k, v in far.items() if k not in ("success", "in_region")}  # the same push


def test_a_shoved_ball_rolls_out_through_the_region_and_a_shoved_box_stops_short_of_it() -> None:
    ball, box = clean_up("ball_01", "shove", 0.0), clean_up("box_01", "shove", 0.0)
    assert not ball["success"] and ball["touched"] and ball["object_toward_m"] > REGION_DISTANCE_M + REGION_DEPTH_M
    assert not box["success"] and 0.0 < box["object_toward_m"] < REGION_DISTANCE_M


def test_drag_comes_from_beyond_the_region_and_reverses_the_object_into_it() -> None:
    dragging = CleanUp("container_01", "drag", 0.0)
    start = np.asarray(dragging.robot.base_pose.p[:2])
    assert start[0] > PLACE_M and abs(start[1]) < 1e-9  # on the region's side, heading back at the object
    assert np.allclose(dragging.along, [-1.0, 0.0]) and np.allclose(dragging.toward, [1.0, 0.0])
    dragged = clean_up("container_01", "drag", 0.0)
    assert dragged["success"] and dragged["grasped"] and dragged["object_toward_m"] > REGION_DISTANCE_M


def test_a_carried_object_is_put_down_upright_in_the_region() -> None:
    carried = clean_up("container_01", "carry", 90.0)
    assert carried["success"] and carried["lifted"] and carried["upright"]
    assert abs(carried["object_toward_m"] - PLACE_M) < 0.05  # put down where the robot stopped


def test_a_behaviour_that_cannot_clean_up_is_refused() -> None:
    with pytest.raises(InputError, match="clean-up behaviour must be one of carry, push, drag, shove"):
        CleanUp("box_01", "traverse", 0.0)


def test_the_situation_of_a_picture_is_its_seeds_and_the_behaviour_rigs() -> None:
    approach, draw = online_recorder.situation(7, "paper")
    assert online_recorder.situation(7, "paper") == (approach, draw)
    assert approach in hermans2011.APPROACHES_DEG
    assert draw == hermans2011_behaviours.attempt_draw("paper", 7) != hermans2011_behaviours.attempt_draw("none", 7)
    assert {online_recorder.situation(seed, "none")[0] for seed in range(12)} == set(hermans2011.APPROACHES_DEG)


def test_both_halves_name_the_same_behaviours_affordances_and_order() -> None:
    assert online_recorder.CLEANUP_AFFORDANCES == online_learner.AFFORDANCE_OF  # both from the contract
    assert online_recorder.CLEANUP_BEHAVIOURS == online_learner.PREFERENCE == HERMANS2011_CLEANUP
    assert set(HERMANS2011_CLEANUP) <= set(HERMANS2011_BEHAVIOURS) and len(set(HERMANS2011_CLEANUP)) == 4
    assert closed_loop.has_online_experiment("hermans2011")
    assert closed_loop.online_metrics("hermans2011") == {f"cleanup_{who}" for who in online_learner.CHOOSERS}


# --- the plan

def instances_table(instances: list[str]) -> FeatureTable:
    """A feature table holding only what the plan reads of a dataset: its instances, one row a picture."""
    return FeatureTable(pa.table({"instance": instances}), {"protocol": "hermans2011"}, "0" * 64)


def test_the_plan_records_one_new_picture_and_the_attempts_of_each_instance_on_seeds_of_their_own() -> None:
    table = instances_table(["box_01", "ball_01", "box_01"])
    rig = {**hermans2011.QUICK.to_json(), "image_codec": "png", "variability": "paper"}
    plan = online_recorder.plan(table, seed=3, quick=True, rig=rig)
    again = online_recorder.plan(table, seed=3, quick=True, rig=rig)
    assert plan.sessions == again.sessions and plan.details == again.details
    views, attempts = plan.sessions["views"], plan.sessions["behaviours"]
    assert views["instances"] == attempts["instances"] == ["ball_01", "box_01"] and views["views"] == 1
    assert attempts["behaviours"] is True and views["image_codec"] == attempts["image_codec"] == "png"
    assert views["variability"] == "paper" and tuple(views["resolution"]) == hermans2011.QUICK.resolution
    assert len({views["seed"], attempts["seed"], 3}) == 3
    assert online_recorder.plan(table, seed=4, quick=True).sessions["views"]["seed"] != views["seed"]
    assert online_recorder.plan(table, quick=True, trials=2).sessions["views"]["views"] == 2
    with pytest.raises(InputError, match="at least 1"):
        online_recorder.plan(table, quick=True, trials=0)


# --- the choice and the report

def test_pick_takes_the_first_present_affordance_in_the_preference_order() -> None:
    assert online_learner.pick(dict.fromkeys(NONE, True)) == "carry"
    assert online_learner.pick(NONE | {"pushable": True, "dragable": True, "rollable": True}) == "push"
    assert online_learner.pick(NONE | {"dragable": True, "rollable": True}) == "drag"
    assert online_learner.pick(NONE | {"rollable": True}) == "shove"
    assert online_learner.pick(NONE) == online_learner.FALLBACK == "push"


PLAN = {"views_per_instance": 1, "rig": {},
        "region": {"distance_m": 0.4, "depth_m": 0.6, "half_width_m": 0.5, "place_m": 0.5},
        "behaviours": online_learner.AFFORDANCE_OF, "session_seeds": {"views": 1, "behaviours": 2}, "seeds": ""}


def choice(instance: str, category: str, attribute: str, dp: str, true: str) -> dict[str, Any]:
    return {"sample_id": f"s/{instance}", "instance": instance, "category": category, "action": attribute,
            "picks": {"attribute": attribute, "dp": dp, "true": true}, "affordances": {}}


def outcome(*succeeding: str) -> dict[str, Any]:
    return {"approach_deg": 0.0, "chosen": "", "measures": {},
            "success": {b: b in succeeding for b in online_learner.PREFERENCE}}


@pytest.fixture(scope="module")
def online() -> dict[str, Any]:
    choices = [choice("ball_01", "ball", "carry", "shove", "carry"), choice("ball_02", "ball", "push", "push", "push"),
               choice("box_01", "box", "carry", "push", "push")]
    outcomes = [outcome("carry", "shove", "push"), outcome(), outcome("push")]
    model = online_learner.CleanupModel(data={}, seed=0, rows=6)
    return online_learner.results(model, choices, outcomes, plan=PLAN, table={"sha256": "x", "rows": 3}, failures=[])


def test_the_random_baseline_is_the_mean_over_behaviours_and_the_oracle_any(online: dict[str, Any]) -> None:
    metrics = online["metrics"]
    assert set(metrics) == set(online_learner.TITLES)
    scores = [p["scores"] for p in online["online"]["pictures"]]
    assert [s["random"] for s in scores] == [0.75, 0.0, 0.25] and [s["oracle"] for s in scores] == [1.0, 0.0, 1.0]
    assert [s["attribute"] for s in scores] == [1.0, 0.0, 0.0] and [s["dp"] for s in scores] == [1.0, 0.0, 1.0]
    assert metrics["cleanup_random"]["mean"] == pytest.approx(1 / 3)
    assert metrics["cleanup_attribute"]["mean"] == pytest.approx(1 / 3) and metrics["cleanup_true"]["mean"] == 2 / 3
    assert [row["category"] for row in online["online"]["per_category"]] == ["ball", "box"]
    assert metrics["cleanup_oracle"]["folds"] == [0.5, 1.0] and metrics["cleanup_oracle"]["std"] == 0.25
    assert all(m["paper"] is None for m in metrics.values())
    assert online["online"]["per_behaviour"] == {"carry": 1 / 3, "push": 2 / 3, "drag": 0.0, "shove": 1 / 3}


def test_the_report_section_and_its_bar_chart(online: dict[str, Any], tmp_path: Path) -> None:
    text = online_learner.section(online)
    assert text.startswith(online_learner.SECTION)
    assert "| ball | 2 | 50 % | 50 % | 50 % | 38 % | 50 % |" in text and "| box | 1 | 0 % | 100 %" in text
    assert "alone, performed on every object" in text and "carry 33 %, push 67 %, drag 0 %, shove 33 %." in text
    assert "| box_01 | 0° | carry ✗ | push ✓ | push ✓ | push |" in text and "| ball_02 | 0° | push ✗" in text
    online_learner.write_figures(tmp_path, online)
    assert (tmp_path / online_learner.FIGURE).read_bytes().startswith(b"\x89PNG")


# --- end to end

@pytest.mark.slow
def test_the_online_clean_up_on_a_tiny_recorded_dataset(tmp_path: Path) -> None:
    options = {"quick": True, "instances": "ball_01,box_01,towel_01"}
    sessions = [hermans2011.record_session(tmp_path / "recordings" / name, seed=1, **options, **extra)
                for name, extra in (("views", {}), ("behaviours", {"behaviours": True}))]
    converter.convert(sessions, tmp_path / "hermans2011.parquet")
    dataset = pipeline.publish(tmp_path / "hermans2011.parquet", "hermans2011", "v1", datasets_root=tmp_path / "ds")
    rig = json.loads((sessions[0] / "session.json").read_text())["config"]
    online = closed_loop.run_online_experiment("hermans2011", dataset, tmp_path / "online", seed=2, quick=True,
                                               rig=rig)
    pictures = online["online"]["pictures"]
    assert sorted(p["instance"] for p in pictures) == ["ball_01", "box_01", "towel_01"]
    assert online["online"]["failures"] == [] and online["online"]["model_pictures"] == 6
    table = read_table(tmp_path / "online" / closed_loop.TABLE_FILE)
    labels = {row["instance"]: row for row in table.table.to_pylist()}
    for p in pictures:
        assert p["affordances"]["true"] == {name: labels[p["instance"]][name] for name in converter.AFFORDANCE_LABELS}
        assert all(p["picks"][who] == online_learner.pick(p["affordances"][who]) for who in ("attribute", "dp", "true"))
        assert p["scores"]["random"] == np.mean(list(p["success"].values()))
    for name, metric in online["metrics"].items():
        assert 0.0 <= metric["mean"] <= online["metrics"]["cleanup_oracle"]["mean"] or name == "cleanup_oracle"
    again = closed_loop.run_online_experiment("hermans2011", dataset, tmp_path / "online", seed=2, quick=True,
                                              rig=rig)
    assert json.dumps(again, sort_keys=True) == json.dumps(online, sort_keys=True)
