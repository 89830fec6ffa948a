"""Executors run a pure function over items and yield an Outcome per item as tasks finish.

A failing task is reported in its Outcome (``"ExcType: message"``, one line) and never stops the run.
``local`` with one worker runs in-process; with more, a process pool whose workers are spawned, never
forked (SAPIEN and Vulkan are not fork-safe), and end with their parent however it ends (on Linux).
``ray`` runs tasks on a Ray cluster, or on a local Ray instance it starts and stops itself. Interrupting
the iteration (KeyboardInterrupt, or leaving the loop early) cancels the tasks not yet finished; leaving
the executor on an exception stops the running ones.

``native_threads`` caps the thread pools of the native libraries (OpenBLAS under numpy and OpenCV,
OpenCV's own, and Open3D's oneTBB) in whatever process runs the tasks, for as long as the executor lives:
work that is parallel across tasks gains little from them on small arrays, and their threads (spinning,
or oversubscribing the cores the other workers need) take CPU from the other workers (see
``bench/bench_convert.py``). Worker processes also give lavapipe's rasteriser that many threads
(``LP_NUM_THREADS``; see ``bench/bench_record.py``).
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import functools
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from types import FrameType, TracebackType
from typing import Any, Literal

import cv2
from threadpoolctl import ThreadpoolController

from afford_data.errors import AffordError

_Result = tuple[Any, str | None]
ABANDON_GRACE_S = 10.0
"""How long stopped workers get to finish their open files before they are killed."""
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


@dataclass(frozen=True)
class Outcome:
    """The result of item ``index``: ``value``, or ``error`` (one line) when the task failed."""

    index: int
    value: Any
    error: str | None

    @property
    def ok(self) -> bool:
        """Whether the task succeeded."""
        return self.error is None


def error_line(error: BaseException) -> str:
    """``"ExcType: message"`` on one line."""
    message = " ".join(str(error).split())
    return f"{type(error).__name__}: {message}" if message else type(error).__name__


def native_threads() -> dict[str, int]:
    """The thread counts of this process's native thread pools: ``opencv``, ``blas`` (the largest) and
    ``open3d``."""
    blas = [pool.num_threads for pool in _thread_pools().select(user_api="blas").lib_controllers]
    return {"opencv": cv2.getNumThreads(), "blas": max(blas, default=1),
            "open3d": _open3d().utility.get_max_threads()}


def limit_native_threads(threads: int) -> Callable[[], None]:
    """Cap OpenCV's, BLAS's and Open3D's thread pools in this process at ``threads``; returns the function
    that restores the previous settings."""
    opencv, open3d = cv2.getNumThreads(), _open3d().utility.get_max_threads()
    cv2.setNumThreads(threads)
    blas = _thread_pools().limit(limits=threads, user_api="blas")
    _open3d().utility.set_max_threads(threads)

    def restore() -> None:
        _open3d().utility.set_max_threads(open3d)
        blas.restore_original_limits()
        cv2.setNumThreads(opencv)

    return restore


@functools.cache
def _open3d() -> Any:
    """Open3D, imported on first use (half a second; only processes that cap their threads need it).
    threadpoolctl cannot see its oneTBB pool, which only ``open3d.utility.set_max_threads`` bounds."""
    import open3d

    return open3d


@functools.cache
def _thread_pools() -> ThreadpoolController:
    """The process's native thread pools, found once (finding them walks the loaded libraries)."""
    return ThreadpoolController()


_worker_threads: int | None = None
"""The native thread cap this worker process was given (None: not a worker, or no cap)."""


def _start_worker(parent: int, threads: int | None) -> None:
    """A pool worker's start: die with the parent ``parent`` (see :func:`_die_with_parent`), and cap its
    native threads."""
    _die_with_parent(parent)
    _limit_worker(threads)


def _die_with_parent(parent: int) -> None:
    """Make this worker process end when its parent does, however the parent ends.

    On Linux the kernel sends SIGTERM when the parent dies (``prctl(PR_SET_PDEATHSIG)``); a parent already
    gone by now ends the worker at once. SIGTERM, from there or from the pool, ends the worker for real
    (a bare ``SystemExit`` would be caught by the pool's task loop, which would wait on for more tasks);
    handlers installed for a task (a recording's :func:`afford_data.writer.finish_on_signals`) run first.
    SIGINT is ignored: Ctrl-C reaches the whole process group, and the parent stops its workers itself.
    """
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != parent:
        os._exit(128 + signal.SIGTERM)
    signal.signal(signal.SIGTERM, _end_by_signal)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _end_by_signal(signum: int, frame: FrameType | None) -> None:
    """End the process by ``signum`` with its default disposition (the parent sees a worker killed)."""
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _limit_worker(threads: int | None) -> None:
    """A worker's start (or its first task, for Ray): cap its native threads for the rest of its life."""
    global _worker_threads
    if threads is not None and _worker_threads != threads:
        # lavapipe (SAPIEN's CPU renderer) sizes its rasteriser pool from this when the process makes its
        # first Vulkan device; one the user set is kept.
        os.environ.setdefault("LP_NUM_THREADS", str(threads))
        limit_native_threads(threads)
        _worker_threads = threads


def _call_in_worker(fn: Callable[[Any], Any], item: Any, threads: int | None) -> _Result:
    """:func:`_call` in a Ray worker, capping its native threads first."""
    _limit_worker(threads)
    return _call(fn, item)


def _call(fn: Callable[[Any], Any], item: Any) -> _Result:
    """Run one task; an exception becomes the error line, so only plain values cross processes."""
    try:
        return fn(item), None
    except Exception as error:
        return None, error_line(error)


class Executor:
    """Base of the executors: a context manager with ``imap_unordered``."""

    workers: int

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Release workers (idempotent)."""

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Outcome]:
        """Yield one Outcome per item of ``items``, in completion order. ``fn`` must be picklable
        (a module-level function) for executors that leave the process."""
        raise NotImplementedError

    def map_in_order(self, fn: Callable[[Any], Any], items: Sequence[Any], description: str, unit: str,
                     failed: Callable[[int], str]) -> list[Any]:
        """``fn`` of every item, in item order, with a progress bar; RuntimeError ``"{failed(index)} failed:
        {error}"`` at the first item that failed."""
        from afford_data.progress import tracked

        values: list[Any] = [None] * len(items)
        for outcome in tracked(self.imap_unordered(fn, items), description, unit=unit, total=len(items)):
            if not outcome.ok:
                raise RuntimeError(f"{failed(outcome.index)} failed: {outcome.error}")
            values[outcome.index] = outcome.value
        return values


class InProcessExecutor(Executor):
    """Runs tasks one after another in this process (native threads capped from creation to close)."""

    workers = 1

    def __init__(self, native_threads: int | None = None) -> None:
        self._restore = limit_native_threads(native_threads) if native_threads is not None else None

    def close(self) -> None:
        if self._restore is not None:
            self._restore()
            self._restore = None

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Outcome]:
        for index, item in enumerate(items):
            yield Outcome(index, *_call(fn, item))


class PoolExecutor(Executor):
    """A ``ProcessPoolExecutor`` of ``workers`` spawned processes; at most ``workers`` tasks in flight, so
    an interruption leaves nothing queued. A worker that dies fails the tasks it held, and the pool is
    replaced for the remaining items."""

    def __init__(self, workers: int, native_threads: int | None = None) -> None:
        self.workers = workers
        self.native_threads = native_threads
        self._pool: cf.ProcessPoolExecutor | None = None

    def _ensure_pool(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                                initializer=_start_worker,
                                                initargs=(os.getpid(), self.native_threads))
        return self._pool

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        if kind is None:
            self.close()
        else:  # interrupted, or failing: stop the running tasks instead of waiting for them
            self._abandon()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Outcome]:
        pending: dict[cf.Future[_Result], int] = {}
        queue = enumerate(items)
        try:
            while True:
                for index, item in queue:
                    pending[self._ensure_pool().submit(_call, fn, item)] = index
                    if len(pending) >= self.workers:
                        break
                if not pending:
                    return
                done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for future in done:
                    yield self._outcome(pending.pop(future), future)
        finally:
            for future in pending:
                future.cancel()
            if pending:  # interrupted: stop the running tasks too
                self._abandon()

    def _outcome(self, index: int, future: cf.Future[_Result]) -> Outcome:
        try:
            return Outcome(index, *future.result())
        except cf.process.BrokenProcessPool as error:
            self._abandon()
            return Outcome(index, None, error_line(error))
        except Exception as error:  # e.g. an item or a result that cannot be pickled
            return Outcome(index, None, error_line(error))

    def _abandon(self) -> None:
        """Drop the pool without waiting for its running tasks; the next submit starts a new one."""
        if self._pool is not None:
            processes = list(getattr(self._pool, "_processes", {}).values())
            for process in processes:
                process.terminate()
            # A worker inside a long native call (SAPIEN's first render) runs its SIGTERM handler only when the
            # call returns; past the grace period it is killed, its open trial left for the next run to redo.
            deadline = time.monotonic() + ABANDON_GRACE_S
            for process in processes:
                process.join(max(0.0, deadline - time.monotonic()))
                if process.is_alive():
                    process.kill()
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor(Executor):
    """Tasks as Ray remote functions. Connects to ``address`` (a running cluster, or ``"auto"``), or
    starts a local instance with ``workers`` CPUs; shuts Ray down on exit only if it started it."""

    def __init__(self, workers: int, address: str | None, native_threads: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise AffordError("the ray executor needs Ray: pip install 'afford-data[ray]'") from None
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            sigterm = signal.getsignal(signal.SIGTERM)
            try:
                ray.init(address=address or None, num_cpus=None if address else workers,
                         include_dashboard=False, log_to_driver=False, logging_level="error")
            except ConnectionError as error:
                raise AffordError(f"cannot connect to Ray at {address}: {error_line(error)}") from None
            finally:  # ray.init replaces it with a bare sys.exit; the caller's own handling stays
                if threading.current_thread() is threading.main_thread():
                    signal.signal(signal.SIGTERM, sigterm)
            self._started = True
        self.workers = max(1, int(ray.cluster_resources().get("CPU", workers)))
        self.native_threads = native_threads
        self._remote = ray.remote(_call_in_worker)

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Outcome]:
        ray = self._ray
        pending: dict[Any, int] = {}
        queue = enumerate(items)
        window = 2 * self.workers
        fn_ref = ray.put(fn)
        try:
            while True:
                for index, item in queue:
                    pending[self._remote.remote(fn_ref, item, self.native_threads)] = index
                    if len(pending) >= window:
                        break
                if not pending:
                    return
                (ref,), _ = ray.wait(list(pending), num_returns=1)
                index = pending.pop(ref)
                try:
                    outcome = Outcome(index, *ray.get(ref))
                except Exception as error:  # the worker died, or the task could not start
                    outcome = Outcome(index, None, error_line(getattr(error, "cause", None) or error))
                yield outcome
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)


def make_executor(kind: Literal["local", "ray"] = "local", *, workers: int = 1,
                  address: str | None = None, native_threads: int | None = None) -> Executor:
    """An executor of ``kind`` with ``workers`` processes (``address`` is for Ray only), whose tasks run with
    at most ``native_threads`` threads in each native thread pool (None: the libraries' defaults)."""
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if native_threads is not None and native_threads < 1:
        raise ValueError(f"native_threads must be at least 1, got {native_threads}")
    if kind == "local":
        if address is not None:
            raise ValueError("address is only meaningful with the ray executor")
        return InProcessExecutor(native_threads) if workers == 1 else PoolExecutor(workers, native_threads)
    if kind == "ray":
        return RayExecutor(workers, address, native_threads)
    raise ValueError(f"executor kind must be 'local' or 'ray', got {kind!r}")
