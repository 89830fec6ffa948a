"""A bounded hand-off from the recording thread to one writing thread.

The recorder renders the next frame while this thread serialises, compresses and writes the last one:
zstd, lz4, ``zlib.crc32`` and file writes release the GIL, so they run beside SAPIEN's rendering (which
holds it). At most ``size`` items wait, so memory stays flat when writing falls behind; items are handled
in the order they were put, so the file's bytes do not depend on the thread.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any

_STOP = object()
RECORDING_QUEUE_SIZE = 32
"""Messages a recorder lets wait: about three 640×480 video frames with their masks and the states between
them (≈ 4 MB), enough to write one frame while the next renders."""


class WriteQueue:
    """Calls ``handle(item)`` on one thread for every item :meth:`put`, in order.

    An exception from ``handle`` is raised by every later :meth:`put` and :meth:`drain` (the items after the
    failed one are dropped unhandled); :meth:`close` returns it instead, so a caller can finish its file
    first.
    """

    def __init__(self, handle: Callable[[Any], None], size: int, *, name: str = "write queue") -> None:
        if size < 1:
            raise ValueError(f"the queue size must be at least 1, got {size}")
        self._handle = handle
        self._items: queue.Queue[Any] = queue.Queue(maxsize=size)
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    @property
    def waiting(self) -> int:
        """Items put but not yet handled (at most the queue's size, plus the one being handled)."""
        return self._items.unfinished_tasks

    def put(self, item: Any) -> None:
        """Hand ``item`` to the thread, waiting while the queue is full."""
        self._raise()
        if self._thread is None:
            raise ValueError("the write queue is closed")
        self._items.put(item)

    def drain(self) -> None:
        """Wait until every item put so far has been handled."""
        self._items.join()
        self._raise()

    def close(self) -> BaseException | None:
        """Handle what is queued, stop the thread (idempotent); returns the error not yet raised, if any."""
        if self._thread is not None:
            self._items.put(_STOP)
            self._thread.join()
            self._thread = None
        return self._error

    def _raise(self) -> None:
        if self._error is not None:
            raise self._error

    def _work(self) -> None:
        while True:
            item = self._items.get()
            try:
                if item is _STOP:
                    return
                if self._error is None:
                    self._handle(item)
            except BaseException as error:  # handed to the producer, which decides
                self._error = error
            finally:
                self._items.task_done()
