"""The paper's tool set (shared/specs/mar2015-tools.md): each tool's geometry and tooltip, the grasp and its three
orientations, the cube, real contact when a tool comes down on the cube, determinism, and the option recorded.
Unrendered, a handful of pulls (about 0.5 s each); one slow test records and converts two trials."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from recorder_probe import Contact

from afford_data.errors import InputError
from afford_data.tables import read_table
from converters import mar2015 as converter
from recorder import mar2015, tools
from recorder.hand import Hand
from recorder.scene import Stage, StageSpec

PAPER = tools.TOOL_SETS["paper"]
SPEC_BOXES = {  # spec §2: bounding box dx, dy, dz and butt z (model frame, before the 1.01 scale)
    "hook": ((0.1015, 0.0264, 0.3182), -0.0532), "hoe": ((0.0641, 0.0264, 0.3182), -0.0532),
    "rake": ((0.0526, 0.0920, 0.3008), -0.0495), "flatTop": ((0.0798, 0.0920, 0.3008), -0.0495),
    "hoe2": ((0.0626, 0.0520, 0.3008), -0.0495), "Lstick": ((0.1200, 0.0400, 0.2800), -0.0400),
    "Stick": ((0.0400, 0.0400, 0.2800), -0.0400),
}
HEAD_BEYOND_TIP = {  # spec §2: the head's z range relative to the tool tip (model frame)
    "hook": (0.035, 0.041), "hoe": (0.035, 0.041), "rake": (0.021, 0.027), "flatTop": (0.021, 0.027),
    "hoe2": (0.021, 0.027),
}
PAPER_CONFIG = mar2015.make_config(tool_set="paper", variability="none")
"""The paper's tools on the clean rig: these tests pin the spec's geometry (a reaching error would move the
contact they describe; the variability's draws are test_variability.py's)."""


def bounds(boxes: tuple[tools.Box, ...]) -> tuple[np.ndarray, np.ndarray]:
    low = np.min([np.subtract(b.centre, np.divide(b.size, 2)) for b in boxes], axis=0)
    high = np.max([np.add(b.centre, np.divide(b.size, 2)) for b in boxes], axis=0)
    return low, high


def test_the_paper_set_is_the_seven_tools_of_the_spec() -> None:
    assert tuple(PAPER.tools) == ("flatTop", "Stick", "Lstick", "hoe", "rake", "hook", "hoe2")
    assert tools.DEFAULT_TOOL_SET == "paper" and mar2015.DEFAULT.tool_set == "paper"
    assert mar2015.DEFAULT.tools == tuple(PAPER.tools) and mar2015.DEFAULT.trials == 567


@pytest.mark.parametrize("name", list(SPEC_BOXES))
def test_each_paper_tool_fills_the_spec_bounding_box_at_the_simulator_scale(name: str) -> None:
    (size, butt) = SPEC_BOXES[name]
    low, high = bounds(PAPER.tools[name].boxes)
    assert np.allclose(high - low, np.multiply(size, tools.SIM_SCALE), atol=2e-4)
    assert low[2] == pytest.approx(butt * tools.SIM_SCALE, abs=2e-4)
    head = HEAD_BEYOND_TIP.get(name)
    if head is not None:  # the head's top face lies as far beyond the tooltip as the spec says
        assert high[2] - tools.PAPER_TOOLTIP[2] == pytest.approx(head[1] * tools.SIM_SCALE, abs=6e-4)


def test_the_part_volumes_match_the_meshes() -> None:
    # Spec §3 (b): mesh volumes in cm3, at model scale; hoe2 with its fillets as stepped boxes.
    volumes = {"hook": 155.086, "hoe": 144.850, "rake": 127.910, "flatTop": 143.918, "hoe2": 116.675}
    for name, mesh in volumes.items():
        parts = sum(float(np.prod(b.size)) for b in PAPER.tools[name].boxes) / tools.SIM_SCALE**3 * 1e6
        assert parts == pytest.approx(mesh, rel=2e-3)


def paper_hand(tool: str, pose: str) -> Hand:
    return Hand(Stage(StageSpec(), render=False), PAPER.tools[tool], pose, render=False, tool_set=PAPER)


@pytest.mark.parametrize("pose", ["left", "front", "right"])
def test_the_tooltip_is_fixed_at_the_hand_point_of_the_spec_in_every_pose(pose: str) -> None:
    hand = paper_hand("hook", pose)
    assert np.allclose(hand.grasp.p, (0.16, -0.16, 0.03), atol=2e-4)  # spec §4: 0.2263 m from the origin
    assert np.allclose(hand.model.p, tools.PAPER_ORIGIN_IN_HAND, atol=1e-6)
    target = np.array([0.1, -0.2, 0.9])
    orientation = hand.pull_orientation((0.03, 0.0))
    assert np.allclose(hand.tooltip_pose(hand.hand_for_tooltip(target, orientation)).p, target, atol=1e-5)


def test_the_grasp_orientations_turn_the_effector_as_the_spec_says() -> None:
    root2 = np.sqrt(2.0)
    effector = {"front": (1 / root2, 1 / root2, 0.0), "left": (0.0, 0.0, 1.0), "right": (0.0, 0.0, -1.0)}
    for pose, expected in effector.items():
        axes = paper_hand("hoe", pose).model.to_transformation_matrix()[:3, :3]
        assert np.allclose(axes[:, 2], (1 / root2, -1 / root2, 0.0), atol=1e-6)  # the handle, in every pose
        assert np.allclose(axes[:, 0], expected, atol=1e-6)
    # In a pull (table frame, spec §4's table): the handle horizontal and away from the robot, turned towards
    # the robot's right (the waist is to the cube's left); front's effector down, left's to +y, right's to -y.
    for pose, down, side in (("front", -1.0, 0.0), ("left", 0.0, 1.0), ("right", 0.0, -1.0)):
        hand = paper_hand("hoe", pose)
        axes = (hand.pull_orientation((0.03, 0.0)) * hand.model).to_transformation_matrix()[:3, :3]
        handle, tip = axes[:, 2], axes[:, 0]
        assert abs(handle[2]) < 1e-6 and handle[0] > 0.95 and handle[1] < -0.1
        assert tip[2] == pytest.approx(down, abs=1e-6) and np.sign(round(tip[1], 6)) == side


def test_the_paper_cube_is_the_spec_s_and_rides_in_the_trial_parameters() -> None:
    trial = mar2015.Trial(PAPER_CONFIG, "hook", "left", seed=2, render=False)
    assert trial.cube_spec.mass == 1.0 and trial.cube_spec.parts[0].size == (0.05, 0.05, 0.05)
    assert trial.cube_spec.parts[0].colour == (0.0, 1.0, 0.0)
    parameters = trial.parameters()
    assert parameters["tool_set"] == "paper" and parameters["cube"]["size"] == 0.05
    assert np.allclose(parameters["tooltip_in_hand"], (0.16, -0.16, 0.03), atol=2e-4)


def test_a_stick_lowered_onto_the_cube_moves_it_and_never_passes_through() -> None:
    # Spec §7: at a = 0 the shaft descends onto the cube's top face (its underside ends 1.3 cm below it): the
    # hand presses on the cube and the drag tips it over; the tool never sinks into it.
    trial = mar2015.Trial(PAPER_CONFIG, "Stick", "front", seed=5, render=False)
    probe = Contact()
    trial.settle(probe)
    moved = trial.pull(0, 0.0, probe)
    assert moved > 0.02 or probe.max_tilt_deg > 30.0
    assert probe.deepest > -0.003


def test_a_hook_turned_left_catches_the_cube_from_its_right_and_misses_from_its_left() -> None:
    # Offsets + = the robot's left; the hook's arm points left, so it reaches across the cube from the right.
    caught = mar2015.perform_pull("hook", "left", -0.05, 5, config=PAPER_CONFIG)
    missed = mar2015.perform_pull("hook", "left", 0.05, 5, config=PAPER_CONFIG)
    assert caught > 0.10 and missed < 0.02


def test_the_same_seed_gives_the_same_paper_pull() -> None:
    first = mar2015.perform_pull("rake", "right", 0.02, 9, config=PAPER_CONFIG)
    assert mar2015.perform_pull("rake", "right", 0.02, 9, config=PAPER_CONFIG) == first


def test_the_tool_set_is_recorded_in_the_config_and_chooses_the_tools() -> None:
    assert PAPER_CONFIG.to_json()["tool_set"] == "paper" and PAPER_CONFIG.tools == tuple(PAPER.tools)
    assert mar2015.Config.from_json(PAPER_CONFIG.to_json()) == PAPER_CONFIG
    assert mar2015.make_config(quick=True, tool_set="paper").tools == ("Stick", "hook", "rake")
    assert mar2015.make_config(quick=True).tools == ("Stick", "hook", "rake")  # the default set: paper
    assert mar2015.make_config(quick=True, tool_set="ours").tools == ("stick", "hook", "rake")
    assert mar2015.make_config(tool_set="ours").tools == tuple(tools.TOOLS)
    with pytest.raises(InputError, match=r"unknown tool 'crook'; known tools: flatTop, .* \(tool set paper\)"):
        mar2015.make_config(tool_set="paper", tools="hook,crook")
    with pytest.raises(InputError, match="unknown tool set 'icub'; known tool sets: ours, paper"):
        mar2015.make_config(tool_set="icub")


class Lowest(mar2015.Unobserved):
    """The lowest point of the tool's boxes above the table (m) and the cube's highest centre (m)."""

    def __init__(self) -> None:
        self.tool = np.inf
        self.cube = -np.inf

    def stepped(self, trial: mar2015.Trial) -> None:
        table_z = trial.stage.table_pose.p[2]
        matrix = (trial.hand.pose * trial.hand.model).to_transformation_matrix()
        for box in trial.tool.boxes:
            half = np.array(np.meshgrid(*[(-s / 2, s / 2) for s in box.size])).reshape(3, -1).T
            corners = np.array(box.centre) + half
            self.tool = min(self.tool, float((corners @ matrix[:3, :3].T + matrix[:3, 3])[:, 2].min()) - table_z)
        self.cube = max(self.cube, float(trial.cube.pose.p[2]) - table_z)


def test_a_head_that_reaches_below_the_table_top_meets_it_and_the_cube_stays_on_the_table() -> None:
    # The front hook's 9 cm arm points down from a tooltip lowered to 2.5 cm: the table stops it (the paper's
    # simulator let it pass, and its finger then scooped the cube up from below on the way back).
    trial = mar2015.Trial(PAPER_CONFIG, "hook", "front", seed=6, render=False)
    probe = Lowest()
    trial.settle(probe)
    trial.pull(0, 0.05, probe)
    assert probe.tool > -0.003 and probe.cube < 0.05


@pytest.mark.slow
def test_a_paper_session_converts_to_75_tool_features_and_measured_effects(tmp_path: Path) -> None:
    # Two trials (about a minute with rendering): the converter segments the paper's tools in the tool view
    # and finds the 5 cm green cube before and after every pull.
    session = mar2015.record_session(tmp_path / "paper", quick=True, tool_set="paper", tools="hoe2,Lstick",
                                     poses="left", seed=3)
    summary = converter.convert([session], tmp_path / "paper.parquet")
    assert summary.ok and summary.rows == 2, str(summary)
    table = read_table(tmp_path / "paper.parquet")
    features = np.asarray(table.view("tool"))
    assert features.shape == (2, 75) and np.isfinite(features).all()
    assert not np.allclose(features[0], features[1])  # a blade and an L-stick look different
    truth = [t["groundtruth_displacements_m"] for t in json.loads((session / "session.json").read_text())["trials"]]
    assert np.allclose(np.asarray(table.view("effect")), truth, atol=0.01)


def test_a_session_config_from_before_the_tool_sets_reads_as_ours() -> None:
    old = mar2015.make_config(tool_set="ours", variability="none").to_json()
    del old["tool_set"], old["variability"]
    assert mar2015.Config.from_json(old).tool_set == "ours"
    assert mar2015.Config.from_json(mar2015.DEFAULT.to_json()) == mar2015.DEFAULT
