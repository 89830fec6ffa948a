"""The command line's shape: help for every verb (bad input: ``test_bad_input_corpus.py``)."""

from __future__ import annotations

import subprocess
import sys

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
