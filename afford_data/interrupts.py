"""SIGTERM ends a run the way Ctrl-C does: as an exception that unwinds it, so workers are stopped, locks
released, open recordings finished and finished work kept (the default disposition would kill the process
on the spot, leaving its workers running)."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class Terminated(KeyboardInterrupt):
    """The run received SIGTERM; handled like KeyboardInterrupt, with the conventional exit status."""

    exit_code = 128 + signal.SIGTERM


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While active (on the main thread; elsewhere a no-op), SIGTERM raises :class:`Terminated`."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum: int, frame: FrameType | None) -> None:
        raise Terminated

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
