"""Physics of the mar2015 pulls of our own tools (`--tool-set ours`, datasets v1) without rendering (about 0.15 s
a pull): what each tool-pose does to the cube, the hand pushing it through contact, and the closed-loop pull's
contract."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from recorder_probe import Contact

from afford_data.errors import InputError
from recorder import mar2015, tools
from recorder.hand import Hand

RIG = mar2015.make_config(tool_set="ours", variability="none")
"""The clean rig of our own tools (datasets v1): these tests pin its mechanics (what the variability draws is
test_variability.py's; the paper's tool set is test_mar2015_tools.py's)."""
CAUGHT, MISSED = 0.15, 0.05
"""A caught cube comes most of the 20 cm drag; a missed one hardly moves."""


def pull(tool: str, pose: str, offset_cm: int, seed: int = 5) -> float:
    return mar2015.perform_pull(tool, pose, offset_cm / 100.0, seed, config=RIG)


def test_a_hook_catches_the_cube_on_the_side_its_prong_points_to_and_a_stick_does_not() -> None:
    assert pull("hook", "left", -3) > CAUGHT
    assert pull("hook", "right", 3) > CAUGHT
    assert pull("hook", "left", 4) < MISSED
    assert pull("stick", "left", -3) < MISSED
    assert pull("stick", "front", 3) < MISSED


def test_a_centred_stick_drags_the_cube_and_a_front_rake_catches_it_from_afar() -> None:
    assert pull("stick", "front", 0) > CAUGHT
    assert pull("rake", "front", -5) > CAUGHT
    assert pull("rake", "front", 5) > CAUGHT


def test_a_tool_that_comes_down_on_the_cube_presses_on_it_and_moves_it() -> None:
    # The front T-bar's prong towards the robot lands on the cube. This pinned "< 0.01" while a scripted stop
    # held the hand on top of the cube and dragged it over (issue 13); the compliant hand now presses on it and
    # the drag tips it over towards the robot, without the tool sinking into it.
    trial = mar2015.Trial(RIG, "double_hook", "front", seed=5, render=False)
    probe = Contact()
    trial.settle(probe)
    assert trial.pull(0, 0.0, probe) > 0.03
    assert probe.max_tilt_deg > 45.0 and probe.deepest > -0.003
    assert pull("double_hook", "left", 0) > CAUGHT


def test_the_same_seed_gives_the_same_pull() -> None:
    assert pull("crook", "left", 1, seed=9) == pull("crook", "left", 1, seed=9)


class Probe(mar2015.Unobserved):
    """Records the cube's planar position after every step of the action, and how low anything went."""

    def __init__(self) -> None:
        self.track: list[np.ndarray] = []
        self.lowest_cube = np.inf
        self.lowest_tool = np.inf

    def stepped(self, trial: mar2015.Trial) -> None:
        table_z = trial.stage.table_pose.p[2]
        self.lowest_cube = min(self.lowest_cube, trial.cube_spec.lowest_z(trial.cube.pose) - table_z)
        self.lowest_tool = min(self.lowest_tool, trial.hand.tooltip_pose().p[2] - tools.HEIGHT / 2 - table_z)
        if trial.phase == "action_start":
            self.track.append(trial.cube.pose.p[:2].copy())


def test_the_hand_pushes_the_cube_through_contact_and_nothing_sinks_into_the_table() -> None:
    trial = mar2015.Trial(RIG, "hook", "left", seed=3, render=False)
    probe = Probe()
    trial.settle(probe)
    moved = trial.pull(0, -0.02, probe)
    steps = np.linalg.norm(np.diff(np.array(probe.track), axis=0), axis=1)
    assert moved > CAUGHT
    assert steps.max() < 0.01 * RIG.pull_speed / 0.15, "the cube jumped: not pushed"
    assert probe.lowest_cube > -0.001 and probe.lowest_tool > 0.002


def test_the_tooltip_sits_where_the_hand_knows_it_in_every_pose() -> None:
    trial = mar2015.Trial(RIG, "blade", "right", seed=0, render=False)
    hand: Hand = trial.hand
    tip_in_hand = hand.pose.inv() * hand.tooltip_pose()
    assert np.allclose(tip_in_hand.p, tools.TOOLTIP_IN_HAND, atol=1e-6)
    target = np.array([0.2, -0.1, 0.9])
    assert np.allclose(hand.tooltip_pose(hand.hand_for_tooltip(target)).p, target, atol=1e-6)


def test_a_grasp_turn_turns_the_tool_about_its_handle_and_leaves_the_tooltip() -> None:
    turned = replace(RIG, grasp_turn_deg=10.0)
    angles = []
    for seed in range(6):
        trial = mar2015.Trial(turned, "hook", "front", seed=seed, render=False)
        grasp = trial.hand.grasp
        assert np.allclose(grasp.p, tools.TOOLTIP_IN_HAND, atol=1e-9)
        yaw = 2.0 * np.degrees(np.arctan2(grasp.q[3], grasp.q[0]))  # the grasp is a pure turn about z
        assert yaw == pytest.approx(trial.grasp_turn_deg, abs=1e-4)  # SAPIEN poses are float32
        assert trial.parameters()["grasp_turn_deg"] == pytest.approx(trial.grasp_turn_deg, abs=1e-6)
        angles.append(trial.grasp_turn_deg)
    assert 2.0 < np.std(angles) < 25.0 and len(set(angles)) == 6
    assert mar2015.Trial(turned, "hook", "front", seed=4, render=False).grasp_turn_deg == angles[4]
    exact = replace(RIG, grasp_turn_deg=0.0)
    assert mar2015.Trial(exact, "hook", "front", seed=4, render=False).grasp_turn_deg == 0.0


def test_the_closed_loop_pull_uses_the_rig_it_is_given() -> None:
    # A front hook that the hand-over turned right by more than 20° reaches over 2.7 cm sideways with its 8 cm
    # prong: it drags the cube from 3 cm to its left (the cube slides along the slanted prong and off it part
    # of the way), where the exact grasp's handle misses it.
    exact, turned = (replace(RIG, grasp_turn_deg=sigma) for sigma in (0.0, 20.0))
    seed = next(s for s in range(50) if mar2015.Trial(turned, "hook", "front", s, render=False).grasp_turn_deg < -20)
    assert mar2015.perform_pull("hook", "front", 0.03, seed, config=exact) < 0.01
    assert mar2015.perform_pull("hook", "front", 0.03, seed, config=turned) > 0.03


def test_every_tool_has_a_handle_and_a_description() -> None:
    assert len(tools.TOOLS) == 7 and set(tools.POSES) == {"left", "front", "right"}
    for spec in tools.TOOLS.values():
        assert spec.description and spec.boxes[0].size[2] > tools.GRIP


@pytest.mark.parametrize(("tool", "pose", "offset", "message"), [
    ("hammer", "left", 0.0, "unknown tool 'hammer'; known tools: flatTop, Stick, Lstick"),  # the default: paper
    ("hook", "up", 0.0, "unknown pose 'up'; known poses: left, front, right"),
    ("hook", "left", 0.2, "the approach offset must be between -0.10 and 0.10 m"),
])
def test_a_bad_closed_loop_pull_is_one_clear_error(tool: str, pose: str, offset: float, message: str) -> None:
    with pytest.raises(InputError, match=message.replace("(", r"\(")) as raised:
        mar2015.perform_pull(tool, pose, offset, seed=0)
    assert "\n" not in str(raised.value)
