"""Local executors: in-process and a spawned pool give the same outcomes; failures are Outcome.error."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from afford_data import executors
from afford_data.executors import (
    InProcessExecutor,
    Outcome,
    PoolExecutor,
    limit_native_threads,
    make_executor,
    native_threads,
)

from .processes import alive

ITEMS = ["[1, 2]", "{bad", "3", '"x\\ny"', "[1,\n"]
EXPECTED = {
    (0, json.dumps([1, 2]), None),
    (1, "null", "JSONDecodeError: Expecting property name enclosed in double quotes: line 1 column 2 (char 1)"),
    (2, "3", None),
    (3, json.dumps("x\ny"), None),
    (4, "null", "JSONDecodeError: Expecting value: line 2 column 1 (char 4)"),
}


def outcomes(executor_outcomes: list[Outcome]) -> set[tuple[int, str, str | None]]:
    return {(o.index, json.dumps(o.value), o.error) for o in executor_outcomes}


def test_in_process_runs_every_item_and_reports_failures() -> None:
    with make_executor("local", workers=1) as executor:
        assert isinstance(executor, InProcessExecutor)
        results = list(executor.imap_unordered(json.loads, ITEMS))
    assert outcomes(results) == EXPECTED
    assert [o.ok for o in sorted(results, key=lambda o: o.index)] == [True, False, True, True, False]


def test_pool_of_two_gives_the_same_outcomes_and_survives_a_dead_worker() -> None:
    with make_executor("local", workers=2) as executor:
        assert isinstance(executor, PoolExecutor)
        assert outcomes(list(executor.imap_unordered(json.loads, ITEMS))) == EXPECTED
        (crashed,) = executor.imap_unordered(os._exit, [3])
        assert crashed.index == 0 and crashed.error is not None
        assert crashed.error.startswith("BrokenProcessPool: ") and "\n" not in crashed.error
        assert outcomes(list(executor.imap_unordered(json.loads, ITEMS))) == EXPECTED


def test_leaving_the_loop_early_cancels_the_rest() -> None:
    with make_executor("local", workers=2) as executor:
        for outcome in executor.imap_unordered(json.loads, ITEMS * 20):
            assert outcome.index < 4
            break
        assert outcomes(list(executor.imap_unordered(json.loads, ITEMS))) == EXPECTED


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="workers must be at least 1"):
        make_executor("local", workers=0)
    with pytest.raises(ValueError, match="kind must be 'local' or 'ray'"):
        make_executor("dask")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="address is only meaningful"):
        make_executor("local", address="auto")


def test_keyboard_interrupt_stops_running_tasks_and_cancels_the_rest() -> None:
    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt)
    try:
        with make_executor("local", workers=2) as executor:
            list(executor.imap_unordered(json.loads, ITEMS))  # workers up before the clock starts
            start = time.monotonic()
            signal.setitimer(signal.ITIMER_REAL, 0.5)
            with pytest.raises(KeyboardInterrupt):
                list(executor.imap_unordered(time.sleep, [30] * 6))
            assert time.monotonic() - start < 10
            assert outcomes(list(executor.imap_unordered(json.loads, ITEMS))) == EXPECTED
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def threads_in_task(_: object) -> dict[str, int]:
    """A task reporting the native thread counts of the process that runs it."""
    return native_threads()


def test_native_threads_are_capped_in_pool_workers() -> None:
    with make_executor("local", workers=2, native_threads=1) as executor:
        seen = [o.value for o in executor.imap_unordered(threads_in_task, range(6))]
    assert seen == [{"opencv": 1, "blas": 1, "open3d": 1}] * 6
    with make_executor("local", workers=2) as executor:
        (uncapped,) = [o.value for o in executor.imap_unordered(threads_in_task, [0])]
    assert uncapped == native_threads()


def test_native_threads_are_capped_in_process_until_close() -> None:
    before = native_threads()
    restore = limit_native_threads(3)  # above the cap on any machine (Open3D: at most the core count)
    outer = native_threads()
    assert outer["opencv"] == outer["blas"] == 3
    try:
        with make_executor("local", workers=1, native_threads=1) as executor:
            (inside,) = [o.value for o in executor.imap_unordered(threads_in_task, [0])]
        assert inside == {"opencv": 1, "blas": 1, "open3d": 1}
        assert native_threads() == outer
    finally:
        restore()
    assert native_threads() == before


def test_native_threads_below_one_are_refused() -> None:
    with pytest.raises(ValueError, match="native_threads must be at least 1, got 0"):
        make_executor("local", workers=2, native_threads=0)


ORPHAN_SCRIPT = """
import sys, time
from afford_data.executors import make_executor
with make_executor("local", workers=2) as executor:
    list(executor.imap_unordered(time.sleep, [0.1, 0.1]))  # both workers up
    print(" ".join(str(pid) for pid in executor._pool._processes), flush=True)
    list(executor.imap_unordered(time.sleep, [120, 120]))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal is Linux's")
@pytest.mark.parametrize("signame", ["SIGKILL", "SIGTERM"])
def test_pool_workers_die_with_their_parent(signame: str) -> None:
    parent = subprocess.Popen([sys.executable, "-c", ORPHAN_SCRIPT], stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None
    workers = [int(pid) for pid in parent.stdout.readline().split()]
    assert len(workers) == 2 and all(alive(pid) for pid in workers)
    parent.send_signal(getattr(signal, signame))  # no chance to clean up: the workers must see it themselves
    parent.wait(timeout=30)
    deadline = time.monotonic() + 20
    while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in workers if alive(pid)]


def stubborn_sleep(seconds: float) -> float:
    """A task deaf to SIGTERM, as a worker inside a long native call is until the call returns."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    time.sleep(seconds)
    return seconds


def test_workers_deaf_to_sigterm_are_killed_after_the_grace_period(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(executors, "ABANDON_GRACE_S", 1.0)
    with make_executor("local", workers=2) as executor:
        runs = executor.imap_unordered(stubborn_sleep, [0.1, 120])
        assert next(runs).value == 0.1
        assert executor._pool is not None
        workers = list(executor._pool._processes)
        started = time.monotonic()
        runs.close()  # leaving the loop early abandons the running task
        assert time.monotonic() - started < 30
        assert not [pid for pid in workers if alive(pid)]
