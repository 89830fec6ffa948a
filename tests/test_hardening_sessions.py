"""Sessions under hostile conditions, through the real CLI: two recorders on one directory, a finished
trial left corrupt, SIGTERM to a recorder with workers, a full disk, and bad requests that must be one
clear exit-2 line (issue 10, items 1-4 and 14)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from core.processes import alive

from afford_data.integrity import verify_recording
from afford_data.reader import open_bag
from recorder.session import LOCK_FILE

SMALL = ["--quick", "--resolution", "64x48", "--time-limit", "1", "--variability", "none"]
"""Quick ridge2009 trials of about 120 KB that record in seconds once SAPIEN is up (the clean rig: image noise
compresses badly and would make them 350 KB, more than the small disk below holds)."""


def record_command(out: Path, objects: str, *extra: str) -> list[str]:
    return [sys.executable, "-m", "afford_data.cli", "record", "ridge2009", "--out", str(out), "--objects", objects,
            *extra]


def afford(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "afford_data.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def error_lines(stderr: str) -> list[str]:
    """The ``afford:`` lines of stderr (the progress bar writes the rest)."""
    return [line for line in stderr.splitlines() if line.startswith("afford:")]


def one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.stderr and "internal error" not in result.stderr, \
        result.stderr
    assert lines[0].startswith("afford: error: ")
    return lines[0]


def wait_for(condition: Any, process: subprocess.Popen[str], timeout: float = 240) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def descendants(root: int) -> set[int]:
    """The pids of every live process below ``root``."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found: set[int] = set()
    frontier = {root}
    while frontier:
        frontier = {pid for pid, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


# --- two recorders, and a corrupt finished trial --------------------------------------------------------


@pytest.fixture(scope="module")
def contested(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A two-trial session whose recorder was joined by a second one on the same directory."""
    out = tmp_path_factory.mktemp("contested") / "session"
    command = record_command(out, "tea_box,book", *SMALL)
    first = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    lock = out / LOCK_FILE
    wait_for(lambda: lock.is_file() and lock.read_text().strip() == str(first.pid), first)
    second = subprocess.run(command, capture_output=True, text=True, timeout=120)
    _, first_stderr = first.communicate(timeout=300)
    return {"out": out, "command": command, "first": first, "first_stderr": first_stderr, "second": second}


def test_a_second_recorder_on_a_directory_is_refused_naming_the_first(contested: dict[str, Any]) -> None:
    line = one_error_line(contested["second"])
    assert f"is in use by another afford run (pid {contested['first'].pid})" in line
    assert contested["first"].returncode == 0, contested["first_stderr"]
    assert "\r" not in contested["first_stderr"]  # redirected: progress as lines, no bar
    assert "record ridge2009: 2/2 trials (" in contested["first_stderr"]
    out = contested["out"]
    assert sorted(p.name for p in out.iterdir()) == ["session.json", "trial-00000.mcap", "trial-00001.mcap"]
    assert afford("doctor", str(out)).returncode == 0


def test_a_corrupt_finished_trial_is_moved_aside_and_recorded_again(contested: dict[str, Any]) -> None:
    out = contested["out"]
    trial, other = out / "trial-00000.mcap", out / "trial-00001.mcap"
    # What a second writer in the same inode leaves: its bytes over the first's, from the same offsets.
    data, theirs = bytearray(trial.read_bytes()), other.read_bytes()
    middle = len(data) // 2
    data[middle:middle + 20_000] = theirs[middle:middle + 20_000]
    trial.write_bytes(bytes(data))
    assert verify_recording(trial) is not None
    untouched = other.stat().st_mtime_ns
    rerun = subprocess.run(contested["command"], capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    [warning] = error_lines(rerun.stderr)
    assert warning.startswith("afford: warning: trial-00000.mcap is not sound (")
    assert warning.endswith("moved to trial-00000.mcap.corrupt, recording it again")
    assert (out / "trial-00000.mcap.corrupt").read_bytes() == bytes(data)
    assert verify_recording(trial) is None and other.stat().st_mtime_ns == untouched
    assert [t["index"] for t in json.loads((out / "session.json").read_text())["trials"]] == [0, 1]
    doctor = afford("doctor", str(out))
    assert doctor.returncode == 0, doctor.stdout


# --- SIGTERM to a recorder with workers -------------------------------------------------------------------


def test_sigterm_to_a_two_worker_recorder_leaves_no_process_and_finished_parts(tmp_path: Path) -> None:
    out = tmp_path / "session"
    command = record_command(out, "tea_box,book", "--quick", "--workers", "2")
    recorder = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    parts = [out / "trial-00000.mcap.part", out / "trial-00001.mcap.part"]
    wait_for(lambda: any(part.is_file() and part.stat().st_size > 0 for part in parts), recorder)
    family = descendants(recorder.pid)
    assert len(family) >= 2  # the two workers (and the resource tracker)
    recorder.send_signal(signal.SIGTERM)
    _, stderr = recorder.communicate(timeout=120)
    assert recorder.returncode == 128 + signal.SIGTERM, stderr
    deadline = time.monotonic() + 30
    while any(alive(pid) for pid in family) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in family if alive(pid)]
    lines = error_lines(stderr)
    assert lines[-1] == "afford: error: interrupted; finished work was kept"
    left = [part for part in parts if part.exists()]
    assert left and lines[:-1] == [f"afford: interrupted: {part.name.removesuffix('.part')} finished with its "
                                   f"summary as {part} (a rerun records it again)" for part in left]
    for part in left:
        with open_bag(part) as bag:
            assert bag.report.complete, bag.report
    assert not (out / LOCK_FILE).exists()  # free for the rerun, which records the parts again (the same as after
    # Ctrl-C: tests/recording/test_rig_session.py::test_an_interruption_keeps_the_finished_trials, without a
    # third SAPIEN start-up here)


# --- a full disk ----------------------------------------------------------------------------------------


@pytest.fixture()
def small_disk(tmp_path: Path) -> Any:
    """A 300 KB tmpfs: room for two small trials, not three (needs root, as CI has)."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root")
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(mount)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_a_full_disk_stops_the_session_and_keeps_the_finished_trials(small_disk: Path, tmp_path: Path) -> None:
    out = small_disk / "session"
    done = subprocess.run(record_command(out, "tea_box,book,cd_box,drink_carton", *SMALL), capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    [line] = error_lines(done.stderr)
    assert line.startswith("afford: error: no space left on device while writing trial-00002.mcap (")
    assert line.endswith("the session stopped there, its 2 finished trials are kept: free some space and rerun "
                         "the same command")
    assert [t["index"] for t in json.loads((out / "session.json").read_text())["trials"]] == [0, 1]
    assert verify_recording(out / "trial-00000.mcap") is None and verify_recording(out / "trial-00001.mcap") is None
    assert not list(out.glob("trial-00003*"))  # the remaining trial was not attempted
    part = out / "trial-00002.mcap.part"
    if part.exists():  # kept only when it holds something: then it is salvageable
        assert f"what it holds is kept in {part}" in line
        salvaged = afford("recover", str(part), str(tmp_path / "salvaged.mcap"))
        assert salvaged.returncode == 0, salvaged.stderr
        with open_bag(tmp_path / "salvaged.mcap") as bag:
            assert sum(bag.message_counts.values()) > 0
    else:
        assert "nothing of it was kept" in line


# --- bad requests -----------------------------------------------------------------------------------------


def test_an_address_without_the_ray_executor_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "session"
    line = one_error_line(afford("record", "ridge2009", "--quick", "--out", str(out), "--address", "1.2.3.4:1"))
    assert "--address" in line and "--executor ray" in line
    assert not out.exists()


def test_a_session_json_that_is_a_list_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "session"
    out.mkdir()
    (out / "session.json").write_text("[1, 2]\n")
    line = one_error_line(afford("record", "ridge2009", "--quick", "--out", str(out)))
    assert "not a session file" in line
    assert sorted(p.name for p in out.iterdir()) == ["session.json"]
    assert (out / "session.json").read_text() == "[1, 2]\n"
