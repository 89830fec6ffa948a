"""hermans2011 conversion of a tiny real quick recording (two instances, two views each, recorded once per
module, at the quick 384 x 240): one row per picture with its PNG, LAB histogram and labels; bad input
is one error line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from afford_data import cli
from afford_data.reader import image_pixels, open_bag
from afford_data.schemas import HERMANS2011_IMAGES
from afford_data.tables import read_table
from afford_data.writer import RecordingWriter
from converters import hermans2011 as converter
from converters import hermans2011_features as features
from recorder import hermans2011 as recorder
from recorder import hermans2011_objects as objects

INSTANCES = ("ball_01", "towel_01")
VIEWS = 2


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return recorder.record_session(tmp_path_factory.mktemp("hermans2011") / "session", quick=True,
                                   instances=",".join(INSTANCES), views=VIEWS, seed=3)


@pytest.fixture(scope="module")
def table(session: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("hermans2011-table") / "features.parquet"
    assert cli.main(["convert", str(session), "--protocol", "hermans2011", "--out", str(out)]) == 0
    return out


def pictures(trial: Path) -> list[np.ndarray]:
    with open_bag(trial, None) as bag:
        return [image_pixels(message) for _, _, message in bag.messages([converter.IMAGE])]


def test_each_picture_is_one_row_with_its_png_lab_histogram_and_the_instance_labels(session: Path,
                                                                                   table: Path) -> None:
    converted = read_table(table)
    assert converted.protocol == "hermans2011" and len(converted) == len(INSTANCES) * VIEWS
    assert converted.table.schema.names == HERMANS2011_IMAGES.arrow_schema().names
    ids = converted.table.column("sample_id").to_pylist()
    assert ids == [f"hermans2011-s3/{t:05d}/{v:02d}" for t in range(len(INSTANCES)) for v in range(VIEWS)]
    rows = converted.table.to_pylist()
    recorded = [picture for trial in sorted(session.glob("trial-*.mcap")) for picture in pictures(trial)]
    for row, picture in zip(rows, recorded, strict=True):
        instance = objects.get(row["instance"])
        assert row["category"] == instance.category and row["view"] in (0, 1)
        assert row["image"] == f"images/hermans2011-s3/{row['instance']}_v{row['view']:02d}.png"
        assert np.array_equal(features.decode_png(row["image_png"]), picture)  # lossless
        truth = instance.attributes()
        assert all(row[name] == (bool(value) if name.startswith(("shape_", "colour_", "material_")) else value)
                   for name, value in truth.items())
        assert all(row[name] is None for name in converter.AFFORDANCE_LABELS)  # not joined yet
    lab = converted.view("colour")
    assert np.allclose(lab.sum(axis=1), 1.0)
    assert np.allclose(lab[0], features.lab_histogram(recorded[0]))
    assert not np.allclose(lab[0], lab[VIEWS])  # a ball and a towel differ in colour


def test_the_split_vocabularies_come_from_the_table_pictures_of_the_training_rows(table: Path) -> None:
    converted = read_table(table)
    train = np.arange(VIEWS)  # the ball's pictures train; the towel's only use the words
    small = features.VisualVocabulary(n_textons=32, n_sift_words=64)
    views = features.split_views(converted, train, random_state=0, vocabulary=small)
    assert {view: matrix.shape for view, matrix in views.items()} == {
        "texton": (len(converted), 32), "colour": (len(converted), 432), "sift": (len(converted), 64)}
    for matrix in views.values():
        assert np.allclose(matrix.sum(axis=1), 1.0)


def test_a_second_conversion_takes_every_row_from_the_cache_and_writes_the_same_rows(session: Path,
                                                                                    table: Path) -> None:
    before = read_table(table).table
    summary = converter.convert([session], table)
    assert summary.ok and summary.cached == len(INSTANCES) and summary.converted == 0
    assert summary.rows == len(INSTANCES) * VIEWS and f"wrote {summary.rows} rows" in str(summary)
    assert read_table(table).table.equals(before)  # the PNG bytes too, through the cache's JSON


def rewrite(source: Path, target: Path, *, drop_picture: int | None = None, rename: dict[str, str] | None = None
            ) -> Path:
    """A copy of a trial MCAP without its ``drop_picture``-th picture, or with topics renamed."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with open_bag(source, None) as bag, RecordingWriter(target, fsync=False) as writer:
        seen = -1
        for topic, log_time, message in bag.messages():
            if topic == converter.IMAGE:
                seen += 1
                if seen == drop_picture:
                    continue
            writer.write((rename or {}).get(topic, topic), message, log_time)
    return target


def test_a_trial_missing_a_picture_is_one_error_line(session: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    broken = rewrite(session / "trial-00000.mcap", tmp_path / "in" / "trial-00000.mcap", drop_picture=1)
    out = tmp_path / "t.parquet"
    assert cli.main(["convert", str(broken), "--protocol", "hermans2011", "--out", str(out)]) == 2
    error = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("convert hermans2011: ")]
    assert len(error) == 1 and error[0].startswith("afford: error:"), error  # besides the progress line
    assert "view 1: no /camera/color/image_raw after its pre_capture event" in error[0]
    assert not out.exists()


def test_pictures_on_another_topic_are_one_error_line_naming_it(session: Path, tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    renamed = rewrite(session / "trial-00001.mcap", tmp_path / "in" / "trial-00001.mcap",
                      rename={converter.IMAGE: "/camera/rgb/image_raw"})
    out = tmp_path / "t.parquet"
    assert cli.main(["convert", str(renamed), "--protocol", "hermans2011", "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "missing required topic /camera/color/image_raw" in error[0], error
    assert not out.exists()
