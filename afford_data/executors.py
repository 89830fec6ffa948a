"""Executors run a pure function over items and yield an Outcome per item as tasks finish.

A failing task is reported in its Outcome (``"ExcType: message"``, one line) and never stops the run.
``local`` with one worker runs in-process; with more, a process pool whose workers are spawned, never
forked (SAPIEN and Vulkan are not fork-safe). ``ray`` runs tasks on a Ray cluster, or on a local Ray
instance it starts and stops itself. Interrupting the iteration (KeyboardInterrupt, or leaving the loop
early) cancels the tasks not yet finished.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Literal

from afford_data.errors import AffordError

_Result = tuple[Any, str | None]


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


class InProcessExecutor(Executor):
    """Runs tasks one after another in this process."""

    workers = 1

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Outcome]:
        for index, item in enumerate(items):
            yield Outcome(index, *_call(fn, item))


class PoolExecutor(Executor):
    """A ``ProcessPoolExecutor`` of ``workers`` spawned processes; at most ``workers`` tasks in flight, so
    an interruption leaves nothing queued. A worker that dies fails the tasks it held, and the pool is
    replaced for the remaining items."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: cf.ProcessPoolExecutor | None = None

    def _ensure_pool(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))
        return self._pool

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
            for process in list(getattr(self._pool, "_processes", {}).values()):
                process.terminate()
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor(Executor):
    """Tasks as Ray remote functions. Connects to ``address`` (a running cluster, or ``"auto"``), or
    starts a local instance with ``workers`` CPUs; shuts Ray down on exit only if it started it."""

    def __init__(self, workers: int, address: str | None) -> None:
        try:
            import ray
        except ImportError:
            raise AffordError("the ray executor needs Ray: pip install 'afford-data[ray]'") from None
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            try:
                ray.init(address=address or None, num_cpus=None if address else workers,
                         include_dashboard=False, log_to_driver=False, logging_level="error")
            except ConnectionError as error:
                raise AffordError(f"cannot connect to Ray at {address}: {error_line(error)}") from None
            self._started = True
        self.workers = max(1, int(ray.cluster_resources().get("CPU", workers)))
        self._remote = ray.remote(_call)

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
                    pending[self._remote.remote(fn_ref, item)] = index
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
                  address: str | None = None) -> Executor:
    """An executor of ``kind`` with ``workers`` processes (``address`` is for Ray only)."""
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if kind == "local":
        if address is not None:
            raise ValueError("address is only meaningful with the ray executor")
        return InProcessExecutor() if workers == 1 else PoolExecutor(workers)
    if kind == "ray":
        return RayExecutor(workers, address)
    raise ValueError(f"executor kind must be 'local' or 'ray', got {kind!r}")
