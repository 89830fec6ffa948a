"""The file under the recording writer: writes go straight through to the OS, while a worker thread keeps
the CRC of everything written and runs the fsyncs, so neither holds up recording (``zlib.crc32`` and
``os.fsync`` release the GIL)."""

from __future__ import annotations

import os
import queue
import threading
import zlib
from pathlib import Path

_FSYNC = object()
_STOP = object()


class FileSink:
    """A write-only binary file, created exclusively, with a running CRC32 and asynchronous fsync."""

    def __init__(self, path: Path, *, fsync: bool = True) -> None:
        # Created exclusively, never truncated: a second writer on the same path fails here instead of
        # writing into the inode of the first (which may already be renamed to the finished name).
        try:
            self._file = open(path, "xb")  # noqa: SIM115 (closed by close)
        except FileExistsError as error:
            raise FileExistsError(error.errno, f"{error.strerror} (another writer has it open, or an interrupted "
                                  "one left it: salvage it with `afford recover` or remove it)", str(path)) from None
        self._fsync = fsync
        self._jobs: queue.SimpleQueue[object] = queue.SimpleQueue()
        self._crc = 0
        self._error: OSError | None = None
        self._worker = threading.Thread(target=self._work, name=f"sink {path.name}", daemon=True)
        self._worker.start()

    def write(self, data: bytes | bytearray | memoryview) -> int:
        """Write ``data`` at the end of the file."""
        if not isinstance(data, bytes):
            data = bytes(data)  # the worker must see the bytes as they were written
        self._jobs.put(data)
        return self._file.write(data)

    def tell(self) -> int:
        """Bytes written so far."""
        return self._file.tell()

    def flush(self) -> None:
        """Hand everything written to the OS (it survives the process from here on)."""
        self._file.flush()

    def sync(self) -> None:
        """Flush, and have the worker fsync the file (when enabled)."""
        self._file.flush()
        if self._fsync:
            self._jobs.put(_FSYNC)

    def crc(self) -> int:
        """CRC32 of every byte written so far (waits for the worker to catch up)."""
        done = threading.Event()
        self._jobs.put(done)
        done.wait()
        self._raise()
        return self._crc

    def patch(self, offset: int, data: bytes) -> None:
        """Overwrite bytes already written at ``offset`` (not reflected in :meth:`crc`)."""
        self._file.flush()
        os.pwrite(self._file.fileno(), data, offset)

    def close(self) -> None:
        """Stop the worker, fsync (when enabled) and close."""
        self._jobs.put(_STOP)
        self._worker.join()
        try:
            self._file.flush()
            if self._fsync:
                os.fsync(self._file.fileno())
        finally:
            self._file.close()
        self._raise()

    def _work(self) -> None:
        while (job := self._jobs.get()) is not _STOP:
            if isinstance(job, bytes):
                self._crc = zlib.crc32(job, self._crc)
            elif isinstance(job, threading.Event):
                job.set()
            elif self._error is None:  # _FSYNC
                try:
                    os.fsync(self._file.fileno())
                except OSError as exc:
                    self._error = exc

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error
