"""The command line's shape: help for every verb (bad input: ``test_bad_input_corpus.py``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from afford_data import cli

REPOSITORY = Path(__file__).resolve().parent.parent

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


HEAVY = ("sklearn", "scipy", "pyarrow", "matplotlib", "sapien", "open3d", "ray", "torch")


def modules_after(args: list[str]) -> set[str]:
    """The top-level packages a fresh interpreter has imported after ``afford ARGS`` (output discarded)."""
    program = ("import contextlib, io, sys\nfrom afford_data import cli\n"
               "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
               f"    cli.main({args!r})\n"
               "print(' '.join(sorted({name.split('.')[0] for name in sys.modules})))\n")
    result = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return set(result.stdout.split())


def test_help_and_info_on_a_recording_import_no_learning_or_table_machinery(tmp_path: Path) -> None:
    """A CLI that answers at once: scikit-learn (3.5 s of a 4 s import) and pyarrow load only for the
    verbs and paths that use them (timings: ``bench/bench_cli.py``)."""
    from afford_data import messages
    from afford_data.writer import RecordingWriter

    trial = tmp_path / "trial-00000.mcap"
    with RecordingWriter(trial) as writer:
        for i in range(3):
            t = (i + 1) * 10**8
            writer.write("/joint_states", messages.joint_state(t, ["j1"], [0.1 * i]), t)
    for args in (["--help"], ["info", str(trial)], ["doctor", str(trial)], ["recrod"]):
        assert not modules_after(args) & set(HEAVY), args
    table = modules_after(["info", str(REPOSITORY / "datasets" / "ridge2009" / "v1" / "features.parquet")])
    assert "pyarrow" in table and "sklearn" not in table and "cv2" not in table
