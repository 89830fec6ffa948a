"""One writer per output: an advisory lock held for a run, so a second run on the same output is refused.

``exclusive(path, what)`` takes an ``flock`` on the lock file ``path`` (created if needed) for the block,
records the holder's pid in it, and removes it on the way out. ``flock`` belongs to the open file, so the
kernel releases it when the holder dies, however it dies (a lock file left by a SIGKILL is taken over by
the next run); the descriptor is close-on-exec, so spawned workers never inherit it. Removing the file
while another process waits on the old one is safe: a process that locks a file no longer at ``path``
drops it and tries again.
"""

from __future__ import annotations

import fcntl
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from afford_data.errors import InputError

_PID_WAIT_S = 1.0
"""How long a refused run waits for a holder that has just taken the lock to write its pid."""


class Busy(InputError):
    """Another process holds the output (one line, exit 2)."""


@contextmanager
def exclusive(path: str | os.PathLike[str], what: str) -> Iterator[None]:
    """Hold the lock file ``path`` for the block; raises :class:`Busy`, naming the holder's pid, when another
    process holds it. ``what`` names the guarded output in that message."""
    path = Path(path)
    descriptor = _acquire(path, what)
    try:
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        path.unlink(missing_ok=True)  # still ours: nobody else can lock it until the close below
        os.close(descriptor)


def _acquire(path: Path, what: str) -> int:
    while True:
        descriptor = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(descriptor)
            os.close(descriptor)
            raise Busy(f"{what} is in use by another afford run (pid {holder}); wait for it to end or stop it, "
                       "then run again") from None
        except BaseException:
            os.close(descriptor)
            raise
        try:
            current = os.stat(path).st_ino
        except FileNotFoundError:
            current = None
        if current == os.fstat(descriptor).st_ino:
            return descriptor
        os.close(descriptor)  # the holder removed the file between our open and our lock: take the new one


def _holder(descriptor: int) -> str:
    """The pid written in the lock file (the holder writes it right after locking; wait a moment for it)."""
    deadline = time.monotonic() + _PID_WAIT_S
    while True:
        text = os.pread(descriptor, 32, 0).decode("ascii", "replace").strip()
        if text.isdigit() or time.monotonic() > deadline:
            return text or "unknown"
        time.sleep(0.02)
