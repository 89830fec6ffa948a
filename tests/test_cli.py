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


def _rosbag2_mcap(path: Path) -> Path:
    """An MCAP as ``ros2 bag record -s mcap`` writes it: 20 messages at 10 Hz and rosbag2's metadata, a YAML
    document with nested mappings and lists, in one metadata value."""
    from mcap.writer import Writer

    serialized = ("rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n"
                  "  topics_with_message_count:\n    - topic_metadata:\n        name: /chatter\n"
                  "        type: std_msgs/msg/String\n      message_count: 20\n")
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start("ros2", "rosbag2")
        channel = writer.register_channel("/chatter", "cdr", writer.register_schema("std_msgs/msg/String", "ros2msg",
                                                                                  b"string data"))
        for i in range(20):
            writer.add_message(channel, (i + 1) * 10**8, b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00", (i + 1) * 10**8)
        writer.add_metadata("rosbag2", {"serialized_metadata": serialized})
        writer.finish()
    return path


def test_info_indents_nested_rosbag2_metadata_and_shows_rates(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["info", str(_rosbag2_mcap(tmp_path / "bag.mcap"))]) == 0
    out = capsys.readouterr().out
    assert "  - topic=/chatter, type=std_msgs/msg/String, messages=20, rate_hz=10.0\n" in out
    assert ("  rosbag2:\n"
            "    serialized_metadata:\n"
            "      rosbag2_bagfile_information:\n"
            "        version: 8\n"
            "        storage_identifier: mcap\n"
            "        topics_with_message_count:\n"
            "          - topic_metadata:\n"
            "              name: /chatter\n"
            "              type: std_msgs/msg/String\n"
            "            message_count: 20\n") in out


def test_info_on_a_dataset_summarises_the_source_hashes(capsys: pytest.CaptureFixture[str]) -> None:
    dataset = str(REPOSITORY / "datasets" / "ridge2009" / "v1")
    assert cli.main(["info", dataset]) == 0
    summary = capsys.readouterr().out
    assert summary.count("trial-00") == 3 and "… 157 more (160 in all; --verbose lists them)" in summary
    assert cli.main(["info", dataset, "--verbose"]) == 0
    assert capsys.readouterr().out.count("trial-00") == 160


def test_doctor_on_a_session_counts_passing_checks_and_lists_failing_ones(tmp_path: Path,
                                                                          capsys: pytest.CaptureFixture[str]) -> None:
    trial = _rosbag2_mcap(tmp_path / "trial.mcap")
    session = tmp_path / "session"
    session.mkdir()
    (session / "session.json").write_text('{"protocol": "unregistered", "seed": 0}')
    for index in range(3):
        (session / f"trial-{index:05d}.mcap").write_bytes(trial.read_bytes())
    (session / "trial-00002.mcap").write_bytes(trial.read_bytes()[:-64])  # its summary cut off
    assert cli.main(["doctor", str(session)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert "ok    chunk CRCs: passed for 3 of 3 trials" in lines
    assert "ok    summary: passed for 2 of 3 trials" in lines
    assert any(line.startswith("FAIL  trial-00002.mcap: summary: ") for line in lines)
    assert not any(line.startswith("ok    trial-0000") for line in lines)
    assert lines[-1].endswith(" failed (--verbose lists every check)")
    assert cli.main(["doctor", str(session), "--verbose"]) == 1
    verbose = capsys.readouterr().out.splitlines()
    assert "ok    trial-00000.mcap: summary: " in "\n".join(verbose) and len(verbose) > len(lines)


def test_output_into_a_closed_pipe_ends_quietly() -> None:
    """`afford info X | head -1`: the reader leaves early; no error line, the shell's SIGPIPE status."""
    process = subprocess.Popen([sys.executable, "-m", "afford_data.cli", "info", "--verbose",
                                str(REPOSITORY / "datasets" / "ridge2009" / "v1")],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()  # before the child writes: its first write meets a closed pipe
    stderr = process.stderr.read()
    assert process.wait(timeout=120) == 141
    assert stderr == ""
