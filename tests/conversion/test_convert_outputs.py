"""``afford convert``'s output: a table made from other inputs is refused unless --force, a rerun of the same
conversion resumes from its row cache, one run at a time holds a table, and bad requests are one exit-2
line with nothing written (issue 10, items 1, 12 and 14); progress is one line per converted trial when
redirected, and none at all for a request refused before any work (issue 11, item 14)."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest

from afford_data import cli
from afford_data.locking import exclusive
from afford_data.tables import read_table


@pytest.fixture()
def session(synthetic_session, tmp_path: Path) -> Path:
    """A private copy of the four-trial synthetic session."""
    return Path(shutil.copytree(synthetic_session[0], tmp_path / "session"))


def convert(capsys: pytest.CaptureFixture[str], *args: str | Path) -> tuple[int, str, str]:
    code = cli.main(["convert", *(str(arg) for arg in args), "--protocol", "ridge2009"])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and "internal error" not in err and "Traceback" not in err, err
    assert lines[0].startswith("afford: error: ")
    return lines[0]


def test_a_table_from_other_inputs_is_refused_unless_forced(session: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "t.parquet"
    assert convert(capsys, session, "--out", out)[0] == 0
    before = out.read_bytes()
    cache = sorted(p.name for p in (tmp_path / "t.parquet.cache").iterdir())
    code, _, err = convert(capsys, session / "trial-00000.mcap", "--out", out)
    assert code == 2
    assert "holds a table made from other inputs (1 inputs added, 4 missing, 0 changed); pass --force" in one_line(err)
    assert out.read_bytes() == before
    assert sorted(p.name for p in (tmp_path / "t.parquet.cache").iterdir()) == cache
    assert sorted(p.name for p in tmp_path.iterdir()) == ["session", "t.parquet", "t.parquet.cache"]
    code, stdout, _ = convert(capsys, session / "trial-00000.mcap", "--out", out, "--force")
    assert code == 0 and "wrote 1 rows" in stdout
    assert len(read_table(out)) == 1


def test_changed_inputs_are_other_inputs(session: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "t.parquet"
    assert convert(capsys, session, "--out", out)[0] == 0
    shutil.copy(session / "trial-00001.mcap", session / "trial-00000.mcap")
    code, _, err = convert(capsys, session, "--out", out)
    assert code == 2 and "(0 inputs added, 0 missing, 1 changed)" in one_line(err)


def test_a_rerun_of_the_same_conversion_resumes_from_its_cache(session: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "t.parquet"
    assert convert(capsys, session, "--out", out)[0] == 0
    before = out.read_bytes()
    code, stdout, _ = convert(capsys, session, "--out", out)
    assert code == 0 and "(0 converted at 0.00 trials/s, 4 from cache)" in stdout
    assert out.read_bytes() == before


def test_a_file_that_is_not_a_table_is_refused(session: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "t.parquet"
    out.write_text("my notes")
    code, _, err = convert(capsys, session, "--out", out)
    assert code == 2 and "exists and is not a table converted by afford" in one_line(err)
    assert out.read_text() == "my notes"


def test_a_second_conversion_into_a_table_is_refused_naming_the_first(session: Path, tmp_path: Path,
                                                                      capsys) -> None:
    out = tmp_path / "t.parquet"
    with exclusive(tmp_path / "t.parquet.lock", "another run"):
        code, _, err = convert(capsys, session, "--out", out)
    assert code == 2 and f"table {out} is in use by another afford run (pid {os.getpid()})" in one_line(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["session"]


@pytest.mark.parametrize(("args", "message"), [
    (["--out", "t.csv"], "must end in .parquet, got"),
    (["--out", "t.parquet", "--workers", "0"], "--workers must be at least 1, got 0"),
    (["--out", "t.parquet", "--workers", "-1"], "--workers must be at least 1, got -1"),
    (["--out", "t.parquet", "--address", "1.2.3.4:1"], "--address names a Ray cluster; it needs --executor ray"),
])
def test_bad_requests_are_one_line_and_write_nothing(session: Path, tmp_path: Path, capsys, args: list[str],
                                                     message: str) -> None:
    args = [str(tmp_path / arg) if arg.startswith("t.") else arg for arg in args]
    code, _, err = convert(capsys, session, *args)
    assert code == 2 and message in one_line(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["session"]


def test_a_redirected_conversion_reports_one_line_per_trial_and_a_cached_rerun_none(session: Path, tmp_path: Path,
                                                                                   capsys) -> None:
    out = tmp_path / "t.parquet"
    code, _, err = convert(capsys, session, "--out", out)
    assert code == 0 and "\r" not in err
    assert [re.sub(r" \(\d+\.\d s\)$", "", line) for line in err.splitlines()] == [
        f"convert ridge2009: {i}/4 trials" for i in (1, 2, 3, 4)]
    code, printed, err = convert(capsys, session, "--out", out)
    assert code == 0 and "4 from cache" in printed and err == ""  # nothing left to convert: nothing to report
