"""The mar2015 converter on a quick session recorded once per module (the default tool set, the paper's: Stick,
hook and rake in all three grasps): displacements within 1 cm of the simulator's truth, effect vectors that
tell a hook from a stick, tool blobs that lie on the tool, no use of ground truth, and bad input as one clear
line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from afford_data import messages
from afford_data.errors import InputError
from afford_data.reader import open_bag
from afford_data.schemas import MAR2015
from afford_data.tables import read_table
from afford_data.writer import RecordingWriter
from converters import mar2015, pipeline
from recorder import mar2015 as recorder

EFFECTS = MAR2015.view_columns("effect")
TOOL_FEATURES = MAR2015.view_columns("tool")
CAUGHT = 0.12
"""A caught cube comes most of the 20 cm drag (m); a tipped one about its 5 cm edge."""


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # The clean rig: these tests pin the converter against the ground truth there. With --variability paper
    # the nine trials of this seed convert too (effects within 2 mm of the truth); with our own tools
    # (--tool-set ours) a hook/right trial then carries the cube up out of view and is refused
    # (docs/variability.md).
    return recorder.record_session(tmp_path_factory.mktemp("mar2015") / "quick", quick=True, seed=11,
                                   variability="none")


@pytest.fixture(scope="module")
def table(session: Path) -> Any:
    out = session.parent / "mar2015.parquet"
    summary = mar2015.convert([session], out)
    assert summary.ok and summary.rows == recorder.QUICK.trials, str(summary)
    return read_table(out)


@pytest.fixture(scope="module")
def analyses(session: Path) -> list[tuple[mar2015.TrialAnalysis, dict[str, list[tuple[int, Any]]]]]:
    """Each trial's analysis with its ground-truth topics."""
    result = []
    for path in sorted(session.glob("trial-*.mcap")):
        with open_bag(path) as bag:
            analysis = mar2015.analyse_trial(bag, pipeline.trial_windows(bag)[0])
            truth: dict[str, list[tuple[int, Any]]] = {}
            for topic, log_time, message in bag.messages(["/afford/trial", "/groundtruth/cube",
                                                          "/groundtruth/camera/left/mask"]):
                truth.setdefault(topic, []).append((log_time, message))
        result.append((analysis, truth))
    return result


def row_of(table: Any, tool: str, pose: str) -> dict[str, Any]:
    frame = table.table.to_pandas()
    (index,) = np.flatnonzero((frame["tool"] == tool) & (frame["pose"] == pose))
    return frame.iloc[index].to_dict()


def test_one_row_per_trial_with_the_schema_columns(table: Any) -> None:
    frame = table.table.to_pandas()
    assert table.table.schema.names == MAR2015.arrow_schema().names
    assert sorted(frame["tool_pose"]) == sorted(f"{t}/{p}" for t, p in recorder.QUICK.tool_poses)
    assert list(frame["sample_id"]) == [f"mar2015-s11/{i:05d}" for i in range(recorder.QUICK.trials)]
    assert np.isfinite(frame[TOOL_FEATURES + EFFECTS].to_numpy()).all()


def test_displacements_are_within_a_centimetre_of_the_truth(analyses: list) -> None:
    errors = []
    for analysis, truth in analyses:
        cube = {t: np.array([m.pose.position.x, m.pose.position.y]) for t, m in truth["/groundtruth/cube"]}
        captures = {phase: [t for t, e in truth["/afford/trial"] if e.phase == phase]
                    for phase in ("pre_capture", "post_capture")}
        before = np.array([cube[t] for t in captures["pre_capture"]])
        after = np.array([cube[t] for t in captures["post_capture"]])
        measured = np.array([analysis.row[column] for column in EFFECTS])
        errors.append(np.abs(measured - np.hypot(*(after - before).T)))
        table_before = before - recorder.CUBE_HOME  # world and table frames differ by a height only
        errors.append(np.linalg.norm(analysis.cube_before - table_before, axis=1))
    assert np.max(errors) <= 0.01
    assert np.mean(errors) < 0.004


def test_a_hook_and_a_stick_have_different_effect_vectors(table: Any) -> None:
    # The paper's tools come down on the 5 cm cube (the tooltip starts 5 - |offset|/2 cm above the table): a
    # part that lands on it tips it over towards the robot, about its edge (about 5 cm a tip); only an effector
    # that reaches behind it drags it most of the 20 cm. The Stick has none: on the clean rig it never drags it.
    hook = np.array([row_of(table, "hook", "left")[c] for c in EFFECTS])
    stick = np.array([row_of(table, "Stick", "left")[c] for c in EFFECTS])
    right = np.array([row_of(table, "hook", "right")[c] for c in EFFECTS])
    assert hook[:2].min() > CAUGHT > stick.max(), "the left hook catches the cube from its right, the Stick never"
    assert right[-3:].min() > CAUGHT > hook[-3:].max(), "the right hook catches it from its left"
    assert 0.03 < stick[5] < CAUGHT, "a centred Stick lands on the cube and tips it over"


def test_tool_features_tell_the_tool_poses_apart(table: Any) -> None:
    features = table.table.to_pandas()[TOOL_FEATURES].to_numpy()
    scaled = (features - features.mean(axis=0)) / (features.std(axis=0) + 1e-12)
    distances = np.linalg.norm(scaled[:, None] - scaled[None], axis=-1)
    assert distances[~np.eye(len(features), dtype=bool)].min() > 1.0


def test_the_tool_blob_lies_on_the_tool(session: Path, analyses: list) -> None:
    for path, (analysis, truth) in zip(sorted(session.glob("trial-*.mcap")), analyses, strict=True):
        view_time = next(t for t, e in truth["/afford/trial"] if e.phase == "tool_view")
        hand_and_tool = next(messages.array_from_image(m) for t, m in truth["/groundtruth/camera/left/mask"]
                             if t == view_time) > 0
        with open_bag(path) as bag:
            image = next(pixels for t, pixels in bag.images("/camera/left/image_raw") if t == view_time)
        red, _, blue = np.moveaxis(image.astype(int), -1, 0)
        rows, cols = np.indices(blue.shape)
        tip, hand = analysis.tool.tooltip_px, analysis.tool.hand_px
        tip_side = (cols - hand[0]) * (tip[0] - hand[0]) + (rows - hand[1]) * (tip[1] - hand[1]) > 0
        # The truth mask holds the fist too; the paint is blue. The paper's grips reach past the hand, where the
        # fist hides where they join the shaft: the blob grown from the tooltip is the tool on the tooltip's side.
        tool = hand_and_tool & (blue > red + 60) & tip_side
        blob = analysis.tool.mask
        assert (blob & hand_and_tool).sum() / blob.sum() > 0.97
        assert (blob & tool).sum() / tool.sum() > 0.95


def _copy_without(source: Path, target: Path, dropped: tuple[str, ...]) -> Path:
    with open_bag(source) as bag, RecordingWriter(target, compression="none") as writer:
        for topic, log_time, message in bag.messages():
            if not topic.startswith(dropped):
                writer.write(topic, message, log_time, typename=bag.topics[topic])
    return target


def test_the_converter_reads_no_ground_truth(session: Path, table: Any, tmp_path: Path) -> None:
    stripped = _copy_without(session / "trial-00004.mcap", tmp_path / "trial-00004.mcap", ("/groundtruth/",))
    mar2015.convert([stripped], tmp_path / "stripped.parquet")
    row = read_table(tmp_path / "stripped.parquet").table.to_pandas().iloc[0]
    original = table.table.to_pandas().iloc[4]
    assert row["sample_id"] == original["sample_id"]
    columns = TOOL_FEATURES + EFFECTS
    assert np.array_equal(row[columns].to_numpy(float), original[columns].to_numpy(float))


def test_a_trial_without_the_hand_kinematics_is_one_clear_error(session: Path, tmp_path: Path) -> None:
    broken = _copy_without(session / "trial-00000.mcap", tmp_path / "trial-00000.mcap", ("/hand/pose",))
    with pytest.raises(pipeline.ConversionFailed, match="missing required topic /hand/pose") as raised:
        mar2015.convert([broken], tmp_path / "broken.parquet")
    assert "\n" not in str(raised.value)


def test_a_missing_input_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        mar2015.convert([tmp_path / "nothing"], tmp_path / "t.parquet")
