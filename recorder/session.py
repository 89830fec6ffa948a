"""The session runner, shared by every protocol.

A trial is a pure function of (protocol, config, session seed, trial index) that writes one MCAP:
``recorder.<protocol>.record_trial(task)``. A session directory holds ``trial-00000.mcap`` … and
``session.json`` (protocol, config, seed, provenance, the trials finished so far). Rerunning a session skips
the finished trials that verify as sound; an interrupted trial stays behind as ``*.mcap.part`` (finished with
its summary on SIGINT/SIGTERM) and is recorded afresh. While a run records, it holds ``.afford.lock`` in
the directory, and a second run on the same directory is refused.
"""

from __future__ import annotations

import errno
import importlib
import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, nullcontext
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from afford_data import provenance, salvage
from afford_data.errors import AffordError, InputError
from afford_data.executors import Executor, make_executor
from afford_data.integrity import verify_recording
from afford_data.interrupts import sigterm_as_interrupt
from afford_data.locking import exclusive
from afford_data.progress import progress
from afford_data.writer import finish_on_signals, part_path
from recorder.scene import check_renderer, worker_threads

SESSION_FILE = "session.json"
LOCK_FILE = ".afford.lock"
"""Held (and present) while a run records into the session directory."""
CORRUPT_SUFFIX = ".corrupt"
PROG = "afford"


class RecordingFailed(AffordError):
    """Some trials of a session could not be recorded (the finished ones are kept)."""


class DiskFull(Exception):
    """A trial hit ENOSPC; the session stops (travels from a worker as its error line)."""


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


_trial_limit: ContextVar[int | None] = ContextVar("trial_limit", default=None)


@contextmanager
def first_trials(count: int) -> Iterator[None]:
    """Record only the first ``count`` trials of any session started inside (the rest stay to do, as in an
    interrupted session): how a published version's data card is checked against one regenerated trial."""
    token = _trial_limit.set(count)
    try:
        yield
    finally:
        _trial_limit.reset(token)


def session_id(protocol: str, seed: int) -> str:
    """The session's name inside its trials (``/afford/trial`` and the MCAP metadata), and so the first part
    of every sample_id: ``<protocol>-s<seed>``. It derives from the protocol and seed only, never from the
    output folder, so the same seed gives the same bytes and the same sample_ids wherever it is recorded."""
    return f"{protocol}-s{seed}"


def trial_seed(session_seed: int, index: int) -> int:
    """A 64-bit seed for trial ``index`` of a session seeded ``session_seed``."""
    return int(np.random.SeedSequence([session_seed, index]).generate_state(1, np.uint64)[0])


def trial_file(index: int) -> str:
    """The file name of trial ``index``."""
    return f"trial-{index:05d}.mcap"


def run_trial(task: TrialTask) -> dict[str, Any]:
    """Record one trial with its protocol's ``record_trial``; returns the trial's summary.

    SIGINT or SIGTERM finish the open file as ``.part`` (with its summary); a full disk raises
    :class:`DiskFull`, leaving the ``.part`` when it holds a sound chunk and removing it otherwise.
    """
    module = importlib.import_module(f"recorder.{task.protocol}")
    with finish_on_signals():
        try:
            return dict(module.record_trial(task))
        except OSError as error:
            if not _disk_full(error):
                raise
            part = part_path(task.path)
            kept = _holds_data(part)
            if not kept:
                part.unlink(missing_ok=True)
            raise DiskFull(f"no space left on device while writing {Path(task.path).name} ("
                           + (f"what it holds is kept in {part}" if kept else "nothing of it was kept") + ")") from None


def run_session(out: Path, protocol: str, config: Mapping[str, Any], trials: int, *, seed: int = 0,
                workers: int = 1, executor: str = "local", address: str | None = None,
                pool: Executor | None = None) -> Path:
    """Record the ``trials`` trials of a session into ``out`` (resuming it if it exists); returns ``out``.

    One run at a time holds a session (a second is refused, naming the holder's pid). On resume, a finished
    trial is kept only if :func:`afford_data.integrity.verify_recording` finds it sound; one that is not is
    moved aside to ``trial-NNNNN.mcap.corrupt`` with a warning and recorded again, and unfinished ``.part``
    files are removed (the trial is a pure function of the session, so it is recorded again whole). A full
    disk stops the session at the trial that hit it.
    """
    out = Path(out)
    if seed < 0:
        raise InputError(f"the session seed must be a non-negative integer, got {seed}")
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if address is not None and executor != "ray":
        raise InputError("--address names a Ray cluster; it needs --executor ray")
    _require_writable(out)
    with sigterm_as_interrupt(), exclusive(out / LOCK_FILE, f"session {out}"):
        config = json.loads(json.dumps(config))
        state = _load_or_start(out, protocol, config, seed, trials)
        check_renderer()
        done = _finished_trials(out, state, trials)
        state["trials"] = sorted(done.values(), key=lambda entry: entry["index"])
        _save(out, state)
        wanted = range(min(trials, _trial_limit.get() or trials))
        for index in wanted:
            if index not in done:
                part_path(out / trial_file(index)).unlink(missing_ok=True)
        tasks = [TrialTask(protocol, config, session_id(protocol, seed), seed, index, str(out / trial_file(index)),
                           state["provenance"]) for index in wanted if index not in done]
        try:
            failures = _record(out, state, done, tasks, protocol, len(wanted), workers, executor, address, pool)
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the workers are stopped, their files finished
            _say_unfinished([task for task in tasks if task.index not in done])
            raise
    if failures and failures[0].startswith(f"{DiskFull.__name__}: "):
        raise RecordingFailed(f"{failures[0].removeprefix(DiskFull.__name__ + ': ')}; the session stopped there, "
                              f"its {len(done)} finished trials are kept: free some space and rerun the same command")
    if failures:
        raise RecordingFailed(f"{len(failures)} of {len(tasks)} trials failed (first: {failures[0]}); the finished "
                              f"trials are kept, rerun the same command to retry")
    return out


def recording_executor(executor: str, workers: int, address: str | None) -> Executor:
    """The executor a session records on: ``workers`` processes whose renderers and native thread pools
    share the cores (:func:`recorder.scene.worker_threads`)."""
    return make_executor(executor, workers=workers, address=address, native_threads=worker_threads(workers))


def _record(out: Path, state: dict[str, Any], done: dict[int, dict[str, Any]], tasks: list[TrialTask],
            protocol: str, trials: int, workers: int, executor: str, address: str | None,
            pool: Executor | None = None) -> list[str]:
    """Run ``tasks`` on ``pool`` (None: a :func:`recording_executor` of their own), saving each finished
    trial into ``state``; returns the failures (a full disk first and alone: it stops the run)."""
    failures: list[str] = []
    runner = pool or recording_executor(executor, workers, address)
    with (runner if pool is None else nullcontext(runner)) as pool, \
            progress(trials, f"record {protocol}", initial=trials - len(tasks)) as bar:
        for outcome in pool.imap_unordered(run_trial, tasks):
            task = tasks[outcome.index]
            if outcome.ok:
                done[task.index] = {"index": task.index, "file": trial_file(task.index), **outcome.value}
                state["trials"] = sorted(done.values(), key=lambda entry: entry["index"])
                _save(out, state)
            elif str(outcome.error).startswith(f"{DiskFull.__name__}: "):
                return [str(outcome.error)]
            else:
                failures.append(f"{trial_file(task.index)}: {outcome.error}")
            bar.update(1)
    return failures


def _finished_trials(out: Path, state: dict[str, Any], trials: int) -> dict[int, dict[str, Any]]:
    """The trials of ``out`` that are finished and sound, by index (from session.json, or found on disk);
    unsound ones are moved aside with a warning."""
    listed = {entry["index"]: entry for entry in state["trials"]}
    done = {}
    for index in range(trials):
        path = out / trial_file(index)
        if not path.is_file():
            continue
        problem = verify_recording(path)
        if problem is None:
            done[index] = listed.get(index, {"index": index, "file": trial_file(index)})
            continue
        aside = path.with_name(path.name + CORRUPT_SUFFIX)
        os.replace(path, aside)
        print(f"{PROG}: warning: {path.name} is not sound ({problem}); moved to {aside.name}, recording it again",
              file=sys.stderr, flush=True)
    return done


def _say_unfinished(tasks: list[TrialTask]) -> None:
    """One line for each trial of ``tasks`` that an interruption left as ``.part``."""
    for task in tasks:
        part = part_path(task.path)
        if part.exists():
            state = "finished with its summary" if _finished(part) else "left unfinished"
            print(f"{PROG}: interrupted: {Path(task.path).name} {state} as {part} (a rerun records it again)",
                  file=sys.stderr, flush=True)


def _finished(part: Path) -> bool:
    """Whether the recording ``part`` was finished (summary and data end present)."""
    try:
        scan = salvage.scan(part)
    except InputError:
        return False
    return scan.summary_ok and scan.data_end_offset is not None


def _disk_full(error: BaseException | None) -> bool:
    """Whether ``error``, or an error it was raised while handling, is ENOSPC or EDQUOT."""
    while error is not None:
        if isinstance(error, OSError) and error.errno in (errno.ENOSPC, errno.EDQUOT):
            return True
        error = error.__context__
    return False


def _holds_data(part: Path) -> bool:
    """Whether the unfinished recording ``part`` holds at least one complete chunk or message."""
    try:
        scan = salvage.scan(part)
    except InputError:
        return False
    return bool(scan.chunks or scan.loose_messages)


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
    if not isinstance(state, dict) or not isinstance(state.get("trials"), list) \
            or not all(isinstance(entry, dict) and isinstance(entry.get("index"), int) for entry in state["trials"]):
        raise InputError(f"{path}: not a session file (a JSON object with a list of trials); choose another --out")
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
                            executor: str, address: str | None, quick: bool, options: Mapping[str, Any],
                            pool: Executor | None = None) -> Path:
    """Build a protocol's config from its CLI options and record (or resume) its session into ``out``
    (on ``pool`` when given, e.g. one executor for many sessions)."""
    if executor not in ("local", "ray"):
        raise InputError(f"--executor must be 'local' or 'ray', got {executor!r}")
    try:
        config = make_config(quick=quick, **options)
    except TypeError as error:
        raise InputError(f"{protocol}: {error}") from None
    return run_session(Path(out), protocol, config.to_json(), config.trials, seed=seed, workers=workers,
                       executor=executor, address=address, pool=pool)
