"""The session runner, shared by every protocol.

A trial is a pure function of (protocol, config, session seed, trial index) that writes one MCAP:
``recorder.<protocol>.record_trial(task)``. A session directory holds ``trial-00000.mcap`` … and
``session.json`` (protocol, config, seed, provenance, the trials finished so far). Rerunning a session skips
the finished trials; an interrupted trial stays behind as ``*.mcap.part`` and is recorded afresh.
"""

from __future__ import annotations

import importlib
import json
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from afford_data import provenance
from afford_data.errors import AffordError, InputError
from afford_data.executors import make_executor
from recorder.scene import check_renderer

SESSION_FILE = "session.json"


class RecordingFailed(AffordError):
    """Some trials of a session could not be recorded (the finished ones are kept)."""


@dataclass(frozen=True)
class TrialTask:
    """Everything one trial depends on; picklable, so it can travel to a worker process or a Ray node."""

    protocol: str
    config: Mapping[str, Any]
    session: str
    session_seed: int
    index: int
    path: str
    provenance: Mapping[str, Any]

    @property
    def seed(self) -> int:
        """The trial's own seed, derived from (session seed, trial index)."""
        return trial_seed(self.session_seed, self.index)

    def metadata(self) -> dict[str, dict[str, str]]:
        """MCAP metadata records: provenance, and the session and trial this file belongs to."""
        return {
            "provenance": {key: _text(value) for key, value in self.provenance.items()},
            "trial": {"protocol": self.protocol, "session": self.session, "session_seed": str(self.session_seed),
                      "trial_index": str(self.index), "seed": str(self.seed),
                      "config": json.dumps(self.config, sort_keys=True)},
        }


def trial_seed(session_seed: int, index: int) -> int:
    """A 64-bit seed for trial ``index`` of a session seeded ``session_seed``."""
    return int(np.random.SeedSequence([session_seed, index]).generate_state(1, np.uint64)[0])


def trial_file(index: int) -> str:
    """The file name of trial ``index``."""
    return f"trial-{index:05d}.mcap"


def run_trial(task: TrialTask) -> dict[str, Any]:
    """Record one trial with its protocol's ``record_trial``; returns the trial's summary."""
    module = importlib.import_module(f"recorder.{task.protocol}")
    return dict(module.record_trial(task))


def run_session(out: Path, protocol: str, config: Mapping[str, Any], trials: int, *, seed: int = 0,
                workers: int = 1, executor: str = "local", address: str | None = None) -> Path:
    """Record the ``trials`` trials of a session into ``out`` (resuming it if it exists); returns ``out``."""
    out = Path(out)
    if seed < 0:
        raise InputError(f"the session seed must be a non-negative integer, got {seed}")
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    _require_writable(out)
    config = json.loads(json.dumps(config))
    state = _load_or_start(out, protocol, config, seed, trials)
    check_renderer()
    done = {entry["index"]: entry for entry in state["trials"] if (out / entry["file"]).is_file()}
    for index in range(trials):
        if index not in done and (out / trial_file(index)).is_file():
            done[index] = {"index": index, "file": trial_file(index)}
    state["trials"] = sorted(done.values(), key=lambda entry: entry["index"])
    _save(out, state)
    tasks = [TrialTask(protocol, config, out.name, seed, index, str(out / trial_file(index)), state["provenance"])
             for index in range(trials) if index not in done]
    failures: list[str] = []
    with make_executor(executor, workers=workers, address=address) as pool, \
            tqdm(total=trials, initial=trials - len(tasks), unit="trial", desc=f"record {protocol}") as bar:
        for outcome in pool.imap_unordered(run_trial, tasks):
            task = tasks[outcome.index]
            if outcome.ok:
                done[task.index] = {"index": task.index, "file": trial_file(task.index), **outcome.value}
                state["trials"] = sorted(done.values(), key=lambda entry: entry["index"])
                _save(out, state)
            else:
                failures.append(f"{trial_file(task.index)}: {outcome.error}")
            bar.update(1)
    if failures:
        raise RecordingFailed(f"{len(failures)} of {len(tasks)} trials failed (first: {failures[0]}); the finished "
                              f"trials are kept, rerun the same command to retry")
    return out


def _require_writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-"):
            pass
    except OSError as error:
        raise InputError(f"cannot write to output directory {out}: {error.strerror or error}") from None


def _load_or_start(out: Path, protocol: str, config: dict[str, Any], seed: int, trials: int) -> dict[str, Any]:
    path = out / SESSION_FILE
    if not path.exists():
        return {"protocol": protocol, "seed": seed, "trials_planned": trials, "config": config,
                "provenance": provenance.collect(), "trials": []}
    try:
        state = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"{path}: not a readable session file ({error})") from None
    recorded = (state.get("protocol"), state.get("seed"), state.get("config"))
    if recorded != (protocol, seed, config):
        raise InputError(f"{out} holds a session recorded with other settings (protocol {state.get('protocol')}, "
                         f"seed {state.get('seed')}); rerun with the same options or choose another --out")
    return state


def _save(out: Path, state: dict[str, Any]) -> None:
    provenance.write_atomic(out / SESSION_FILE, (json.dumps(state, indent=2) + "\n").encode())


def _text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True)


def parse_resolution(text: str) -> tuple[int, int]:
    """``"640x480"`` as (width, height), or one clear error."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--resolution must look like 640x480, got {text!r}") from None
    return width, height


def record_protocol_session(out: Path, protocol: str, make_config: Callable[..., Any], *, seed: int, workers: int,
                            executor: str, address: str | None, quick: bool, options: Mapping[str, Any]) -> Path:
    """Build a protocol's config from its CLI options and record (or resume) its session into ``out``."""
    if executor not in ("local", "ray"):
        raise InputError(f"--executor must be 'local' or 'ray', got {executor!r}")
    try:
        config = make_config(quick=quick, **options)
    except TypeError as error:
        raise InputError(f"{protocol}: {error}") from None
    return run_session(Path(out), protocol, config.to_json(), config.trials, seed=seed, workers=workers,
                       executor=executor, address=address)
