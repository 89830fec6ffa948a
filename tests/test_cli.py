"""The command line's shape: help for every verb, one-line errors, exit codes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from afford_data import cli

VERBS = ("record", "convert", "publish", "learn", "reproduce", "info", "doctor", "recover")


def run_afford(*args: str) -> subprocess.CompletedProcess[str]:
    """Run the installed console script's module in a fresh interpreter, as a user would."""
    return subprocess.run([sys.executable, "-m", "afford_data.cli", *args], capture_output=True, text=True,
                          timeout=120)


def test_top_level_help_lists_every_verb() -> None:
    result = run_afford("--help")
    assert result.returncode == 0
    for verb in VERBS:
        assert verb in result.stdout


@pytest.mark.parametrize("verb", VERBS)
def test_every_verb_has_help(verb: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main([verb, "--help"])
    assert exit_info.value.code == 0
    assert "usage: afford" in capsys.readouterr().out


def test_record_help_says_which_protocols_exist(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.main(["record", "--help"])
    assert "Protocols available:" in capsys.readouterr().out


def _assert_one_line_error(result: subprocess.CompletedProcess[str], code: int, fragment: str) -> None:
    assert result.returncode == code, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("afford: error:")
    assert fragment in lines[0]
    assert "Traceback" not in result.stderr


def test_unknown_protocol_is_one_line(tmp_path: Path) -> None:
    _assert_one_line_error(run_afford("record", "nosuch", "--out", str(tmp_path)), 2, "unknown protocol 'nosuch'")


def test_unimplemented_part_names_the_available_protocols(tmp_path: Path) -> None:
    result = run_afford("learn", "hermans2011", "--out", str(tmp_path))
    _assert_one_line_error(result, 2, "protocol 'hermans2011' has no learners module yet")


def test_missing_required_option_is_one_line() -> None:
    _assert_one_line_error(run_afford("convert", "x.mcap"), 2, "--protocol")


def test_no_verb_is_usage_error() -> None:
    result = run_afford()
    assert result.returncode == 2
    assert "Traceback" not in result.stderr


def test_missing_path_is_one_line(tmp_path: Path) -> None:
    _assert_one_line_error(run_afford("info", str(tmp_path / "absent.mcap")), 2, "absent.mcap")


@pytest.mark.parametrize(("protocol", "k", "fragment"), [
    ("ridge2009", "3", "ridge2009 does not discover its categories; --categories is for mar2015"),
    ("mar2015", "1", "--categories must be at least 2, got 1"),
])
def test_learn_categories_is_checked_before_any_work(tmp_path: Path, protocol: str, k: str, fragment: str) -> None:
    _assert_one_line_error(run_afford("learn", protocol, "--categories", k, "--out", str(tmp_path)), 2, fragment)
    assert not any(tmp_path.iterdir())
