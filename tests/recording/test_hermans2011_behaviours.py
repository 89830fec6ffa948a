"""hermans2011's behaviour attempts (physics only): the physics decides what each object affords, the
criteria catch what a real robot would see, and an attempt's MCAP opens with the reader and holds its outcome."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from afford_data.errors import InputError
from afford_data.reader import open_bag
from recorder import hermans2011
from recorder import hermans2011_behaviours as behaviours
from recorder import hermans2011_objects as objects
from recorder.session import first_trials

HEAVY_BOX = "box_07"
"""A 1.4 kg wooden box, 32.5 cm wide: wider than the paddles open."""


def test_a_ball_rolls_on_after_a_shove_and_the_base_cannot_drive_over_it() -> None:
    shoved = behaviours.try_behaviour("ball_01", "shove", 0.0)
    assert shoved.success and shoved.measures["travel_after_contact_m"] >= behaviours.ROLLED_M
    driven = behaviours.try_behaviour("ball_01", "traverse", 0.0)
    assert not driven.success and driven.measures["object_shift_m"] > behaviours.TRAVERSED_SHIFT_M


def test_a_box_slides_to_a_stop_when_shoved() -> None:
    shoved = behaviours.try_behaviour(HEAVY_BOX, "shove", 0.0)
    assert not shoved.success and shoved.measures["travel_after_contact_m"] < behaviours.ROLLED_M


def test_the_base_drives_over_a_towel_and_leaves_it_where_it_lay() -> None:
    attempt = behaviours.try_behaviour("towel_01", "traverse", 90.0)
    assert attempt.success and attempt.measures["object_shift_m"] < 0.05
    assert attempt.measures["base_along_m"] > 0.5  # the whole base went past it


def test_a_mug_is_grasped_and_lifted_off_the_floor() -> None:
    lifted = behaviours.try_behaviour("container_01", "lift", 0.0)
    assert lifted.success and lifted.measures["both_paddles_touch"] and lifted.measures["centre_between_paddles"]
    assert lifted.measures["lowest_rise_m"] >= behaviours.LIFTED_M
    assert lifted.measures["paddle_opening_m"] > 0.05  # closed on the mug, not on nothing


def test_a_heavy_wide_box_is_pushed_but_cannot_be_grasped_or_lifted() -> None:
    box = objects.get(HEAVY_BOX)
    assert box.weight_kg > 1.0 and box.width_cm > hermans2011.GRIPPER_OPENING * 100
    pushed = behaviours.try_behaviour(HEAVY_BOX, "push", 0.0)
    assert pushed.success and pushed.measures["object_along_m"] >= behaviours.PUSHED_M and pushed.measures["upright"]
    lifted = behaviours.try_behaviour(HEAVY_BOX, "lift", 0.0)
    assert not lifted.success and not lifted.measures["centre_between_paddles"]


def test_a_bottle_full_of_water_slips_from_the_paddles_where_a_nearly_empty_one_is_lifted() -> None:
    bottles = [i for i in objects.by_category()["container"] if i.kind == "bottle"]
    light = min(bottles, key=lambda i: i.weight_kg)
    full = max(bottles, key=lambda i: i.fill)
    assert light.fill < 0.6 < 0.9 < full.fill and full.weight_kg > 1.0 > 0.5 > light.weight_kg
    assert behaviours.try_behaviour(light.id, "lift", 0.0).success
    slipped = behaviours.try_behaviour(full.id, "lift", 0.0)
    assert slipped.measures["grasped"] and not slipped.success
    assert slipped.measures["lowest_rise_m"] < behaviours.LIFTED_M / 3


def test_a_childs_shoe_fits_between_the_paddles_from_the_side_where_an_adults_does_not() -> None:
    shoes = objects.by_category()["shoe"]
    child = next(i for i in shoes if i.kind == "child_shoe" and i.width_cm < hermans2011.GRIPPER_OPENING * 100 - 2)
    adult = next(i for i in shoes if i.kind == "sneaker")
    assert behaviours.try_behaviour(child.id, "grasp", 90.0).success
    assert not behaviours.try_behaviour(adult.id, "grasp", 90.0).success


def test_an_attempt_is_the_same_every_time() -> None:
    first, again = (behaviours.try_behaviour("shoe_01", "drag", 90.0) for _ in range(2))
    assert first == again


def test_an_affordance_holds_only_if_every_approach_succeeds() -> None:
    attempts = [behaviours.Attempt("shoe_01", "grasp", 0.0, False, {}),
                behaviours.Attempt("shoe_01", "grasp", 90.0, True, {}),
                behaviours.Attempt("shoe_01", "push", 0.0, True, {}),
                behaviours.Attempt("shoe_01", "push", 90.0, True, {})]
    assert behaviours.affordances(attempts) == {"shoe_01": {"graspable": False, "pushable": True}}


def test_a_behaviour_session_records_one_attempt_a_trial_with_its_outcome(tmp_path: Path) -> None:
    config = hermans2011.make_config(instances="towel_01", behaviours=True)
    assert config.trials == len(hermans2011.BEHAVIOURS) * len(hermans2011.APPROACHES_DEG) and config.images == 0
    assert config.attempt(0) == ("towel_01", "push", 0.0)
    assert config.attempt(config.trials - 1) == ("towel_01", "traverse", hermans2011.APPROACHES_DEG[-1])
    with first_trials(1):
        session = hermans2011.record_session(tmp_path / "s", instances="towel_01", behaviours=True, seed=3)
    by_topic: dict[str, list] = {}
    with open_bag(session / "trial-00000.mcap") as bag:
        for topic, _, message in bag.messages():
            by_topic.setdefault(topic, []).append(message)
    assert {"/afford/trial", "/joint_states", "/odom", "/groundtruth/objects"} <= set(by_topic)
    assert list(by_topic["/joint_states"][0].name) == list(hermans2011.Pioneer.JOINTS)
    events = by_topic["/afford/trial"]
    assert [e.phase for e in events] == ["trial_start", "action_start", "action_end", "trial_end"]
    assert {e.action for e in events} == {"push"}
    end = json.loads(events[-1].parameters_json)
    summary = json.loads((session / "session.json").read_text())["trials"][0]
    draw = behaviours.attempt_draw("paper", summary["seed"])
    assert end["variability"] == {"level": "paper", "draw": draw}
    assert draw != behaviours.attempt_draw("none", summary["seed"])
    tried = behaviours.try_behaviour("towel_01", "push", 0.0, draw)
    assert end["instance"] == "towel_01" and end["affordance"] == "pushable"
    assert end["outcome"] == {"success": tried.success, "measures": tried.measures}
    assert "outcome" not in json.loads(events[0].parameters_json)
    assert summary["success"] == tried.success and summary["behaviour"] == "push"


def test_a_pushed_ball_rolls_away_from_the_bumper_so_it_is_not_pushable() -> None:
    pushed = behaviours.try_behaviour("ball_01", "push", 0.0)
    assert not pushed.success and not pushed.measures["kept"]
    assert pushed.measures["travel_since_contact_at_stop_m"] > behaviours.KEPT_M
    assert pushed.measures["object_along_m"] >= behaviours.PUSHED_M  # it moved, but not with the robot


def test_an_attempt_happens_in_its_drawn_situation() -> None:
    nominal = behaviours.attempt_draw("none", 7)
    assert behaviours.try_behaviour(HEAVY_BOX, "push", 0.0, nominal) == behaviours.try_behaviour(HEAVY_BOX, "push", 0.0)
    aside = {**nominal, "approach.lateral_m": 0.04, "placement.yaw_deg": 20.0}
    pushed = behaviours.try_behaviour(HEAVY_BOX, "push", 0.0, aside)
    assert pushed.measures["object_across_m"] != behaviours.try_behaviour(HEAVY_BOX, "push", 0.0).measures[
        "object_across_m"]
    slippery, sticky = (behaviours.try_behaviour(HEAVY_BOX, "shove", 0.0, {**nominal, "floor.friction_scale": f})
                        for f in (0.6, 1.6))
    assert slippery.measures["travel_after_contact_m"] > sticky.measures["travel_after_contact_m"]


def test_a_behaviour_session_varies_only_the_behaviour_model_groups() -> None:
    hermans2011.make_config(instances="box_01", behaviours=True, variability="paper:floor,gripper")
    with pytest.raises(InputError, match="no group 'light'"):
        hermans2011.make_config(instances="box_01", behaviours=True, variability="paper:light")
    draw = behaviours.attempt_draw("paper:floor", 5)
    assert draw["approach.lateral_m"] == 0.0 and draw["floor.friction_scale"] == behaviours.attempt_draw("paper", 5)[
        "floor.friction_scale"] != 1.0


def test_an_unknown_behaviour_is_an_input_error() -> None:
    with pytest.raises(InputError, match="behaviour must be one of push, shove, grasp"):
        behaviours.try_behaviour("box_01", "juggle", 0.0)
