"""The conversion machinery on synthetic trial recordings: discovery, trial windows, resume, failures,
damaged inputs, parallel workers, determinism and the CLI's one-line errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from afford_data import cli
from afford_data.errors import InputError
from afford_data.reader import open_bag
from afford_data.tables import read_table
from converters import pipeline, ridge2009


@pytest.fixture()
def session(synthetic_session, tmp_path: Path) -> Path:
    """A private copy of the four-trial synthetic session."""
    return Path(shutil.copytree(synthetic_session[0], tmp_path / "session"))


def metadata(table: Path) -> dict:
    return json.loads(pq.read_schema(table).metadata[b"afford"])


def test_session_converts_to_one_row_per_trial_with_provenance(session: Path, tmp_path: Path) -> None:
    out = tmp_path / "table.parquet"
    summary = ridge2009.convert([session], out)
    assert (summary.converted, summary.cached, summary.failures, summary.exit_code) == (4, 0, [], 0)
    table = read_table(out)
    assert list(table.sample_ids) == [f"synthetic/{i:05d}" for i in range(4)]
    assert table.column("affordance").tolist() == ["slide", "roll", "slide", "roll"]
    assert table.view("object").shape == (4, 12) and table.view("effect").shape == (4, 12)
    meta = metadata(out)
    assert meta["provenance"]["converter"]["version"] == ridge2009.VERSION
    assert sorted(meta["provenance"]["sources"]) == [f"session/trial-{i:05d}.mcap" for i in range(4)]
    assert meta["extra"] == {"failures": [], "damaged": []}


def test_rerun_resumes_from_the_row_cache_and_writes_the_same_bytes(session: Path, tmp_path: Path) -> None:
    out = tmp_path / "table.parquet"
    ridge2009.convert([session / "trial-00000.mcap", session / "trial-00001.mcap"], out)
    first = ridge2009.convert([session], out, force=True)  # other inputs: the table is replaced, its cache used
    assert (first.converted, first.cached) == (2, 2)
    before = out.read_bytes()
    again = ridge2009.convert([session], out)
    assert (again.converted, again.cached) == (0, 4)
    assert out.read_bytes() == before


def test_two_workers_give_the_same_table(session: Path, tmp_path: Path) -> None:
    one, two = tmp_path / "one.parquet", tmp_path / "two.parquet"
    ridge2009.convert([session], one)
    summary = ridge2009.convert([session], two, workers=2)
    assert summary.converted == 4
    assert one.read_bytes() == two.read_bytes()


def test_a_bag_of_several_trials_is_split_by_its_events(session: Path, copy_bag, tmp_path: Path) -> None:
    combined = copy_bag(sorted(session.glob("trial-*.mcap"))[:3], tmp_path / "three.mcap")
    with open_bag(combined) as bag:
        windows = pipeline.trial_windows(bag)
    assert [(w.ordinal, w.trial_index, w.complete) for w in windows] == [(0, 0, True), (1, 1, True), (2, 2, True)]
    out = tmp_path / "combined.parquet"
    assert ridge2009.convert([combined], out).converted == 3
    separate = tmp_path / "separate.parquet"
    ridge2009.convert(sorted(session.glob("trial-*.mcap"))[:3], separate)
    assert read_table(out).table.drop(["sample_id"]).equals(read_table(separate).table.drop(["sample_id"]))


def test_failed_trials_are_reported_listed_and_kept_out(session: Path, copy_bag, tmp_path: Path) -> None:
    copy_bag([session / "trial-00001.mcap"], session / "trial-00001-nodepth.mcap", drop=("/stereo/depth/image_raw",))
    (session / "trial-00001.mcap").unlink()
    (session / "trial-00009.mcap.part").write_bytes(b"\x89MCAP0\r\n")
    out = tmp_path / "table.parquet"
    summary = ridge2009.convert([session], out)
    assert summary.converted == 3 and summary.exit_code == 1 and not summary.ok
    reasons = {f.source: f.reason for f in summary.failures}
    assert "missing required topic /stereo/depth/image_raw" in reasons["session/trial-00001-nodepth.mcap"]
    assert "afford recover" in reasons["session/trial-00009.mcap.part"]
    assert len(read_table(out)) == 3
    assert {f["source"] for f in metadata(out)["extra"]["failures"]} == set(reasons)
    assert "failed: session/trial-00001-nodepth.mcap: missing required topic" in str(summary)
    assert ridge2009.convert([session], out, allow_failures=True).exit_code == 0


def test_truncated_and_corrupt_inputs_convert_what_is_sound(session: Path, copy_bag, tmp_path: Path) -> None:
    combined = copy_bag(sorted(session.glob("trial-*.mcap")), tmp_path / "four.mcap")
    data = combined.read_bytes()
    combined.write_bytes(data[: int(len(data) * 0.85)])  # the last trial loses its end
    corrupt = session / "trial-00002.mcap"
    raw = bytearray(corrupt.read_bytes())
    middle = len(raw) // 2
    raw[middle:middle + 64] = bytes(64)  # zero a stretch inside a chunk of video frames
    corrupt.write_bytes(bytes(raw))
    out = tmp_path / "table.parquet"
    summary = ridge2009.convert([combined, corrupt], out)
    assert summary.converted == 3
    reasons = {f.source: f.reason for f in summary.failures}
    assert "truncated" in reasons["four.mcap#trial3"]
    assert "video frames missing" in reasons["trial-00002.mcap"]
    assert {d.source for d in summary.damaged} == {"four.mcap", "trial-00002.mcap"}
    assert summary.exit_code == 1


def test_a_recording_of_another_protocol_fails_with_its_name(synthetic_trial, tmp_path: Path) -> None:
    synthetic_trial(tmp_path / "other.mcap", "box", frames=12, still=4, protocol="mar2015")
    with pytest.raises(pipeline.ConversionFailed, match="recorded with protocol 'mar2015', not 'ridge2009'"):
        ridge2009.convert([tmp_path / "other.mcap"], tmp_path / "table.parquet")


def test_nothing_converted_is_one_error(session: Path, copy_bag, tmp_path: Path) -> None:
    bare = copy_bag([session / "trial-00000.mcap"], tmp_path / "bare.mcap", drop=("/tf_static",))
    with pytest.raises(pipeline.ConversionFailed, match=r"no trial converted .*missing required topic /tf_static"):
        ridge2009.convert([bare], tmp_path / "table.parquet")
    assert not (tmp_path / "table.parquet").exists()


def test_inputs_that_are_not_there_or_hold_nothing(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        ridge2009.convert([tmp_path / "missing"], tmp_path / "t.parquet")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="holds no recordings"):
        ridge2009.convert([tmp_path / "empty"], tmp_path / "t.parquet")


def test_cli_errors_are_one_line(session: Path, copy_bag, tmp_path: Path, capsys) -> None:
    out = str(tmp_path / "t.parquet")
    assert cli.main(["convert", str(session), "--protocol", "nope", "--out", out]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    renamed = copy_bag([session / "trial-00000.mcap"], tmp_path / "renamed.mcap",
                       rename={"/camera/color/image_raw": "/front/image"})
    assert cli.main(["convert", str(renamed), "--protocol", "ridge2009", "--out", out]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "missing required topic /camera/color/image_raw" in error
    topic_map = tmp_path / "map.yaml"
    topic_map.write_text("topics:\n  /front/image: /camera/color/image_raw\n")
    assert cli.main(["convert", str(renamed), "--protocol", "ridge2009", "--out", out,
                     "--topic-map", str(topic_map)]) == 0
    assert "wrote 1 rows" in capsys.readouterr().out
