"""The session runner with a stand-in protocol: layout, resume, failures, interruption, bad input."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import pytest

from afford_data import messages
from afford_data.errors import InputError
from afford_data.writer import RecordingWriter
from recorder import scene, session
from recorder.session import RecordingFailed, TrialTask, run_session, trial_file, trial_seed

CALLS: list[int] = []
FAIL: set[int] = set()
INTERRUPT: set[int] = set()


def record_trial(task: TrialTask) -> dict[str, Any]:
    """The stand-in protocol's trial: two messages, or a failure / an interruption on request."""
    CALLS.append(task.index)
    with RecordingWriter(task.path, metadata=task.metadata()) as writer:
        writer.write("/afford/trial", messages.trial_event(
            1_700_000_000_000_000_000, protocol=task.protocol, session=task.session, trial_index=task.index,
            phase="trial_start", seed=task.seed), 1_700_000_000_000_000_000)
        if task.index in INTERRUPT:
            raise KeyboardInterrupt
        if task.index in FAIL:
            raise RuntimeError("the stand-in was told to fail")
    return {"seed": task.seed}


@pytest.fixture(autouse=True)
def stand_in(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "recorder.standin", sys.modules[__name__])
    CALLS.clear()
    FAIL.clear()
    INTERRUPT.clear()


def run(out: Path, trials: int = 4, **kwargs: Any) -> Path:
    return run_session(out, "standin", {"objects": ["a"]}, trials, **kwargs)


def test_a_session_holds_its_trials_and_session_json(tmp_path: Path) -> None:
    out = run(tmp_path / "s", seed=7)
    assert sorted(p.name for p in out.iterdir()) == ["session.json", *(trial_file(i) for i in range(4))]
    state = json.loads((out / "session.json").read_text())
    assert (state["protocol"], state["seed"], state["trials_planned"]) == ("standin", 7, 4)
    assert state["config"] == {"objects": ["a"]}
    assert "packages" in state["provenance"]
    assert [t["index"] for t in state["trials"]] == [0, 1, 2, 3]
    assert state["trials"][2] == {"index": 2, "file": "trial-00002.mcap", "seed": trial_seed(7, 2)}


def test_rerunning_skips_finished_trials(tmp_path: Path) -> None:
    run(tmp_path / "s")
    (tmp_path / "s" / trial_file(1)).unlink()
    CALLS.clear()
    run(tmp_path / "s")
    assert CALLS == [1]


def test_failed_trials_are_reported_and_the_rest_kept(tmp_path: Path) -> None:
    FAIL.add(2)
    with pytest.raises(RecordingFailed, match=r"1 of 4 trials failed \(first: trial-00002.mcap: RuntimeError"):
        run(tmp_path / "s")
    assert not (tmp_path / "s" / trial_file(2)).exists()
    assert (tmp_path / "s" / (trial_file(2) + ".part")).exists()
    FAIL.clear()
    CALLS.clear()
    run(tmp_path / "s")
    assert CALLS == [2]


def test_an_interruption_keeps_the_finished_trials(tmp_path: Path) -> None:
    INTERRUPT.add(2)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "s")
    state = json.loads((tmp_path / "s" / "session.json").read_text())
    assert [t["index"] for t in state["trials"]] == [0, 1]
    assert (tmp_path / "s" / (trial_file(2) + ".part")).exists()
    INTERRUPT.clear()
    CALLS.clear()
    run(tmp_path / "s")
    assert CALLS == [2, 3]
    assert not list((tmp_path / "s").glob("*.part"))


def test_a_session_with_other_settings_is_refused(tmp_path: Path) -> None:
    run(tmp_path / "s", seed=1)
    with pytest.raises(InputError, match="recorded with other settings"):
        run(tmp_path / "s", seed=2)


def test_an_unwritable_output_directory_is_an_input_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(InputError, match="cannot write to output directory"):
        run(blocker / "s")


def test_bad_seed_and_workers_are_input_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="non-negative"):
        run(tmp_path / "s", seed=-1)
    with pytest.raises(InputError, match="--workers"):
        run(tmp_path / "s", workers=0)


def test_trial_seeds_are_stable_and_distinct() -> None:
    assert trial_seed(0, 0) == trial_seed(0, 0)
    assert len({trial_seed(s, i) for s in range(3) for i in range(50)}) == 150


def test_metadata_records_are_strings() -> None:
    task = TrialTask("standin", {"a": 1}, "s", 0, 3, "x.mcap", {"git": {"revision": "abc"}, "python": "3.11"})
    metadata = task.metadata()
    assert metadata["provenance"] == {"git": '{"revision": "abc"}', "python": "3.11"}
    assert metadata["trial"]["trial_index"] == "3" and json.loads(metadata["trial"]["config"]) == {"a": 1}
    assert session.SESSION_FILE == "session.json"


def test_recording_workers_share_the_cores_with_lavapipe(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each of two recording workers gives lavapipe half the cores (LP_NUM_THREADS, read when SAPIEN makes its
    Vulkan device), one worker all of them; a value the user set is kept."""
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    expected = str(max(1, len(os.sched_getaffinity(0)) // 2))
    with session.recording_executor("local", 2, None) as pool:
        assert [outcome.value for outcome in pool.imap_unordered(os.getenv, ["LP_NUM_THREADS"] * 2)] == [expected] * 2
    assert scene.worker_threads(1) is None
    monkeypatch.setenv("LP_NUM_THREADS", "7")
    with session.recording_executor("local", 2, None) as pool:
        assert [outcome.value for outcome in pool.imap_unordered(os.getenv, ["LP_NUM_THREADS"])] == ["7"]


def test_a_session_on_a_given_pool_leaves_it_open(tmp_path: Path) -> None:
    with session.recording_executor("local", 1, None) as pool:
        run(tmp_path / "a", pool=pool)
        run(tmp_path / "b", pool=pool)
        assert [outcome.value for outcome in pool.imap_unordered(abs, [-2])] == [2]
    assert sorted(CALLS) == [0, 0, 1, 1, 2, 2, 3, 3]
