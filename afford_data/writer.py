"""The recording writer: one trial → one crash-safe MCAP file in the ``ros2`` profile.

Schemas are ``ros2msg`` text from the message contract, messages are CDR, every channel carries the
``offered_qos_profiles`` YAML that rosbag2 writes (``/tf_static`` latched), chunks are compressed with
zstd (level :data:`ZSTD_LEVEL`), lz4 or nothing and carry CRCs. The file is written as ``<path>.part`` and
renamed to ``<path>`` on a clean close; the open chunk is handed to the OS at least every second of log
time (and fsynced right after, off the recording thread), so a crash loses at most that second and
:func:`afford_data.recover.recover` salvages the rest.
"""

from __future__ import annotations

import os
import signal
import struct
import threading
import weakref
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any, Literal, Self

import mcap.writer
import zstandard
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from afford_data import __version__, messages
from afford_data.sink import FileSink
from afford_data.write_queue import WriteQueue

Compression = Literal["zstd", "lz4", "none"]
COMPRESSIONS: dict[str, CompressionType] = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
PART_SUFFIX = ".part"
DEFAULT_CHUNK_SIZE = 1024 * 1024  # mcap's default; holds one 640×480 RGB-D pair
FLUSH_INTERVAL_NS = 1_000_000_000
LATCHED_TOPICS = frozenset({"/tf_static"})
_DATA_END_CRC_OFFSET = 9  # opcode and record length precede the data end record's CRC
ZSTD_LEVEL = 1
"""zstd level of every chunk: on the recorders' 640×480 video chunks level 1 costs a quarter of the CPU of
zstd's default level 3 for about a fifth more bytes (bench/bench_record.py), and compressing is most of what
recording adds to rendering on a machine whose cores lavapipe already keeps busy."""


class _ChunkZstd:
    """What mcap's writer sees as the ``zstandard`` module: it compresses each chunk with
    ``zstandard.compress(data)`` (zstd's default level) and, unlike mcap's Go writer, takes no level."""

    @staticmethod
    def compress(data: bytes) -> bytes:
        return zstandard.compress(data, level=ZSTD_LEVEL)


mcap.writer.zstandard = _ChunkZstd  # type: ignore[attr-defined]
_OPEN: weakref.WeakSet[RecordingWriter] = weakref.WeakSet()
"""The writers of this process not yet finished, for :func:`finish_on_signals` without a writer."""

# rosbag2's YAML for one offered QoS profile (numeric enums as Humble writes them; durations "infinite").
_QOS_TEMPLATE = """\
- history: 1
  depth: {depth}
  reliability: 1
  durability: {durability}
  deadline:
    sec: 2147483647
    nsec: 4294967295
  lifespan:
    sec: 2147483647
    nsec: 4294967295
  liveliness: 1
  liveliness_lease_duration:
    sec: 2147483647
    nsec: 4294967295
  avoid_ros_namespace_conventions: false
"""


def offered_qos_profiles(topic: str) -> str:
    """The ``offered_qos_profiles`` channel metadata for ``topic``: latched (transient local, depth 1) for
    ``/tf_static``, otherwise reliable, volatile, keep last 10."""
    if topic in LATCHED_TOPICS:
        return _QOS_TEMPLATE.format(depth=1, durability=1)
    return _QOS_TEMPLATE.format(depth=10, durability=2)


def part_path(path: str | os.PathLike[str]) -> Path:
    """Where the writer puts ``path`` while it is being written."""
    path = Path(path)
    return path.with_name(path.name + PART_SUFFIX)


class RecordingWriter:
    """Write one recording; use as a context manager.

    ``metadata`` maps record names to string dictionaries, written as MCAP metadata records up front.
    On a clean exit the file is finished and renamed to ``path``; when the block raises, the file is still
    finished soundly but stays at ``path + ".part"`` and the exception propagates.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        compression: Compression = "zstd",
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        flush_interval_ns: int = FLUSH_INTERVAL_NS,
        fsync: bool = True,
        queue_size: int = 0,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        if chunk_size <= 0 or flush_interval_ns <= 0:
            raise ValueError("chunk_size and flush_interval_ns must be positive")
        for name, data in (metadata or {}).items():
            _check_metadata(name, data)
        self.path = Path(path)
        self.part_path = part_path(self.path)
        self._flush_interval_ns = flush_interval_ns
        self._sink = FileSink(self.part_path, fsync=fsync)
        # The sink computes the data-section CRC off the recording thread; it is patched into the data end
        # record on finish (mcap's own would be computed inline on every write).
        self._mcap = Writer(self._sink, chunk_size=chunk_size,  # type: ignore[arg-type]
                            compression=COMPRESSIONS[compression], enable_crcs=True, enable_data_crcs=False)
        self._mcap.start(profile="ros2", library=f"afford-data/{__version__}; {LIBRARY_IDENTIFIER}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._unflushed_since: int | None = None
        self._closed = False
        self._busy = False
        self._deferred: Callable[[], None] | None = None
        # queue_size > 0: messages are serialised, compressed and written on a thread of their own, at most
        # queue_size waiting (afford_data.write_queue); flush, close and abort drain it first.
        self._queue = WriteQueue(self._add, queue_size, name=f"write {self.path.name}") if queue_size else None
        _OPEN.add(self)  # from here on, finish_on_signals can finish it
        for name, data in (metadata or {}).items():
            self.add_metadata(name, data)

    # --- context manager ---------------------------------------------------------------------------

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    @property
    def closed(self) -> bool:
        """Whether the file has been finished (by :meth:`close` or :meth:`abort`)."""
        return self._closed

    # --- writing -----------------------------------------------------------------------------------

    def write(self, topic: str, message: Any, log_time_ns: int, typename: str | None = None,
              publish_time_ns: int | None = None) -> None:
        """Append ``message`` on ``topic`` at ``log_time_ns`` (its type taken from the message if not given)."""
        typename = typename or message.__msgtype__
        if log_time_ns <= 0:
            raise ValueError(f"log time must be positive nanoseconds, got {log_time_ns}")
        with self._critical():
            if self._queue is not None:
                self._queue.put((topic, message, log_time_ns, typename, publish_time_ns))
            else:
                self._add((topic, message, log_time_ns, typename, publish_time_ns))

    def _add(self, item: tuple[str, Any, int, str, int | None]) -> None:
        topic, message, log_time_ns, typename, publish_time_ns = item
        channel_id = self._channel(topic, typename)
        # serialize_cdr returns a memoryview over one fresh buffer; mcap copies it into the chunk, so
        # there is no second copy (messages.serialize would add one via bytes()).
        try:
            data = messages.typestore().serialize_cdr(message, typename)
        except (struct.error, AttributeError, TypeError, ValueError, KeyError) as exc:
            raise ValueError(f"cannot serialise {typename} for {topic}: {exc}") from None
        self._mcap.add_message(channel_id, log_time_ns, data,
                               publish_time_ns if publish_time_ns is not None else log_time_ns)
        if self._unflushed_since is None:
            self._unflushed_since = log_time_ns
        elif log_time_ns - self._unflushed_since >= self._flush_interval_ns:
            self._flush()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record ``name`` holding string keys and values."""
        _check_metadata(name, data)
        with self._critical():
            if self._queue is not None:
                self._queue.drain()
            self._mcap.add_metadata(name, dict(data))

    def flush(self) -> None:
        """End the open chunk and push everything written so far to disk."""
        with self._critical():
            if self._queue is not None:
                self._queue.drain()
            self._flush()

    def close(self) -> Path:
        """Finish the file and rename it to :attr:`path`; returns that path."""
        with self._critical():
            error = self._finish()
            if error is not None:  # a message the queue could not write: the file stays a .part
                raise error
            os.replace(self.part_path, self.path)
        return self.path

    def abort(self) -> Path:
        """Finish the file soundly but leave it at :attr:`part_path` (idempotent); returns that path."""
        if not self._closed:
            with self._critical():
                self._finish()
        return self.part_path

    # --- internals ---------------------------------------------------------------------------------

    @contextmanager
    def _critical(self) -> Iterator[None]:
        """Run a state change without being cut by a signal handler (see :func:`finish_on_signals`)."""
        if self._closed:
            raise ValueError(f"recording {self.path} is already closed")
        self._busy = True
        try:
            yield
        finally:
            self._busy = False
            deferred, self._deferred = self._deferred, None
            if deferred is not None:
                deferred()

    def _channel(self, topic: str, typename: str) -> int:
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != typename:
                raise ValueError(f"topic {topic} carries {known[1]}, cannot also write {typename}")
            return known[0]
        if not topic.startswith("/"):
            raise ValueError(f"topic names are absolute (start with '/'), got {topic!r}")
        schema_id = self._schemas.get(typename)
        if schema_id is None:
            schema_id = self._mcap.register_schema(typename, "ros2msg", messages.msgdef(typename).encode())
            self._schemas[typename] = schema_id
        channel_id = self._mcap.register_channel(topic, "cdr", schema_id,
                                                 {"offered_qos_profiles": offered_qos_profiles(topic)})
        self._channels[topic] = (channel_id, typename)
        return channel_id

    def _flush(self) -> None:
        self._mcap.flush()
        self._sink.sync()
        self._unflushed_since = None

    def _finish(self) -> BaseException | None:
        """Finish the file (the queue's messages first); returns the error the queue met, if any."""
        self._closed = True
        _OPEN.discard(self)
        try:
            error = self._queue.close() if self._queue is not None else None
            self._mcap.flush()
            data_end, crc = self._sink.tell(), self._sink.crc()
            self._mcap.finish()
            self._sink.patch(data_end + _DATA_END_CRC_OFFSET, struct.pack("<I", crc))
        finally:
            self._sink.close()
        return error


def _check_metadata(name: str, data: Mapping[str, str]) -> None:
    bad = [key for key, value in data.items() if not isinstance(key, str) or not isinstance(value, str)]
    if bad or not isinstance(name, str):
        raise TypeError(f"metadata {name!r} must be named by a str and map str to str; offending keys: {bad}")


@contextmanager
def finish_on_signals(writer: RecordingWriter | None = None,
                      signals: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """While active, SIGINT/SIGTERM finish ``writer`` (None: every writer open in this process), left as
    ``.part``, before the process stops.

    After finishing, the previous handler runs (SIGINT: ``KeyboardInterrupt``); a default disposition
    becomes ``SystemExit(128 + signum)``. A signal arriving while a writer is mid-record is handled as
    soon as that record is complete. Handlers can only be installed on the main thread; elsewhere this is
    a no-op (the one-second flushes still bound the loss).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.getsignal(sig) for sig in signals}
    active = [sig for sig, handler in previous.items() if handler is not signal.SIG_IGN]

    def restore() -> None:
        for sig in active:
            signal.signal(sig, previous[sig])

    def targets() -> list[RecordingWriter]:
        return [writer] if writer is not None else list(_OPEN)

    def stop(signum: int, frame: FrameType | None) -> None:
        for open_writer in targets():
            if not open_writer.closed:
                with suppress(OSError):  # e.g. the disk is full: what reached it stays salvageable
                    open_writer.abort()
        restore()
        handler = previous[signal.Signals(signum)]
        if callable(handler):
            handler(signum, frame)
        raise SystemExit(128 + signum)

    def on_signal(signum: int, frame: FrameType | None) -> None:
        busy = [open_writer for open_writer in targets() if open_writer._busy]
        if busy:
            busy[0]._deferred = lambda: stop(signum, frame)
        else:
            stop(signum, frame)

    for sig in active:
        signal.signal(sig, on_signal)
    try:
        yield
    finally:
        restore()
