"""Tolerant MCAP scanning: index whatever of a possibly damaged MCAP file is sound.

:func:`scan` walks the record headers of the data section (seeking past chunk bodies), reads the summary
through the footer when one is present and its CRC holds, and notes every region it could not use as a
:class:`Damage`. After a region that does not parse (a flipped length, garbage) it resynchronises on the
next plausible chunk header, and chunks the summary indexes are added even when the walk missed them.
:func:`load_chunk` decompresses one chunk, never past the size its header claims nor past
:func:`max_chunk_bytes` (a decompression bomb is one damaged chunk), and checks its CRC (:func:`load_chunks`
many, on worker threads); :func:`chunk_records` splits a chunk into records.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import BinaryIO

import lz4.frame
import zstandard

from afford_data.errors import InputError

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_ATTACHMENT = 0x09
OP_ATTACHMENT_INDEX = 0x0A
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

_RECORD_HEADER = struct.Struct("<BQ")
_CHUNK_FIXED = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
_MESSAGE_FIXED = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offset start, summary crc
_FOOTER_SIZE = _FOOTER.size + len(MAGIC)
_COMPRESSIONS = ("", "lz4", "zstd")
_RESYNC_WINDOW = 1 << 20
_MAX_CHUNK_HEAD = _RECORD_HEADER.size + _CHUNK_FIXED.size + 4 + 8  # compression names are at most 4 bytes
LOAD_THREADS = 2
LOOKAHEAD = 2
MAX_CHUNK_BYTES_ENV = "AFFORD_MAX_CHUNK_BYTES"
DEFAULT_MAX_CHUNK_BYTES = 256 << 20
"""Larger than any chunk a recorder writes (mcap's default is 1 MiB; one message makes one chunk at most)."""


class ChunkDamaged(Exception):
    """A chunk whose body cannot be used (CRC mismatch, bad compression, broken records)."""


@dataclass(frozen=True)
class SchemaInfo:
    """An MCAP schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelInfo:
    """An MCAP channel record."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass
class ChunkInfo:
    """Where one chunk lies and what its header says; ``channel_ids`` from its message indexes if any."""

    offset: int
    length: int
    start_ns: int
    end_ns: int
    uncompressed_size: int
    crc: int
    compression: str
    data_offset: int
    data_length: int
    channel_ids: set[int] = field(default_factory=set)

    @property
    def end(self) -> int:
        """Offset just after the chunk record."""
        return self.offset + _RECORD_HEADER.size + self.length


@dataclass(frozen=True)
class IndexedChunk:
    """What a sound summary's chunk index says of one chunk (CRC-protected, unlike the chunk's header)."""

    start_ns: int
    end_ns: int
    channel_ids: frozenset[int]
    """The channels its message indexes cover (empty when the writer wrote none)."""


@dataclass(frozen=True)
class LooseMessage:
    """A message record outside any chunk."""

    offset: int
    length: int
    channel_id: int
    log_time: int


@dataclass(frozen=True)
class Damage:
    """A region of the file that could not be used, and why."""

    offset: int
    length: int
    reason: str
    record: str = ""
    """The kind of record found at ``offset`` (``chunk``, ``message``, ...), empty for garbage."""


@dataclass
class McapScan:
    """The sound parts of one MCAP file."""

    path: Path
    size: int
    profile: str = ""
    library: str = ""
    schemas: dict[int, SchemaInfo] = field(default_factory=dict)
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    chunks: list[ChunkInfo] = field(default_factory=list)
    loose_messages: list[LooseMessage] = field(default_factory=list)
    attachments: int = 0
    data_end_offset: int | None = None
    data_section_crc: int | None = None
    summary_ok: bool = False
    summary_message_counts: dict[int, int] | None = None
    indexed_chunks: dict[int, IndexedChunk] = field(default_factory=dict)
    """The sound summary's chunk indexes by chunk offset, also of chunks whose header no longer parses."""
    damage: list[Damage] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        """Whether the file was finished (data end, sound summary) and nothing was found damaged."""
        return self.summary_ok and self.data_end_offset is not None and not self.damage


def scan(path: str | Path) -> McapScan:
    """Index the sound records of the MCAP file at ``path``; raises :class:`InputError` when it is not an
    MCAP file at all (missing, empty, wrong or cut magic)."""
    path = Path(path)
    try:
        stream = open(path, "rb")  # noqa: SIM115 (closed below)
    except OSError as exc:
        raise InputError(f"cannot open {path}: {exc.strerror or exc}") from None
    with stream:
        size = stream.seek(0, 2)
        stream.seek(0)
        head = stream.read(len(MAGIC))
        if size == 0:
            raise InputError(f"{path} is empty")
        if head != MAGIC:
            if MAGIC.startswith(head):
                raise InputError(f"{path} is cut inside the MCAP magic ({size} bytes): nothing to read")
            raise InputError(f"{path} is not an MCAP file (wrong magic)")
        result = McapScan(path=path, size=size)
        _read_summary(stream, result)
        _walk(stream, result)
        _add_summary_chunks(stream, result)
        return result


def max_chunk_bytes() -> int:
    """The most bytes one chunk may take, compressed or decompressed: ``$AFFORD_MAX_CHUNK_BYTES``, else
    :data:`DEFAULT_MAX_CHUNK_BYTES`. A chunk claiming more is damaged, so no header costs more memory."""
    text = os.environ.get(MAX_CHUNK_BYTES_ENV, "")
    if not text:
        return DEFAULT_MAX_CHUNK_BYTES
    if not text.isdigit() or int(text) == 0:
        raise InputError(f"{MAX_CHUNK_BYTES_ENV} must be a positive number of bytes, got {text!r}")
    return int(text)


def load_chunk(fd: int, chunk: ChunkInfo, max_bytes: int | None = None) -> bytes:
    """The decompressed records of ``chunk`` read from file descriptor ``fd``, CRC-checked; raises
    :class:`ChunkDamaged`, also for a chunk over ``max_bytes`` (default :func:`max_chunk_bytes`) or one
    that decompresses to more than its header says. Memory is bounded by what the header claims, whatever
    the compressed frame says of itself. Thread-safe (positioned reads)."""
    limit = max_chunk_bytes() if max_bytes is None else max_bytes
    if chunk.uncompressed_size > limit or chunk.data_length > limit:
        raise ChunkDamaged(f"chunk claims {max(chunk.uncompressed_size, chunk.data_length)} bytes, over the "
                           f"limit of {limit} (set {MAX_CHUNK_BYTES_ENV} to read larger chunks)")
    data = os.pread(fd, chunk.data_length, chunk.data_offset)
    if len(data) != chunk.data_length:
        raise ChunkDamaged("chunk body is cut short")
    if chunk.compression:
        data = _decompress(chunk.compression, data, chunk.uncompressed_size + 1)
        if len(data) > chunk.uncompressed_size:
            raise ChunkDamaged(f"chunk decompresses to more than the {chunk.uncompressed_size} bytes its header "
                               "says")
    if len(data) != chunk.uncompressed_size:
        raise ChunkDamaged(f"chunk decompresses to {len(data)} bytes, header says {chunk.uncompressed_size}")
    if chunk.crc and zlib.crc32(data) != chunk.crc:
        raise ChunkDamaged("chunk CRC mismatch")
    return data


def _decompress(compression: str, data: bytes, cap: int) -> bytes:
    """At most ``cap`` bytes of the decompressed ``data``, by the streaming decompressors (the one-shot
    functions trust the frame's own content size: a bomb's claim). Raises :class:`ChunkDamaged`."""
    parts: list[bytes] = []
    wanted = cap
    try:
        if compression == "zstd":
            reader = zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True)
            while wanted and (part := reader.read(wanted)):
                parts.append(part)
                wanted -= len(part)
        else:
            decompressor = lz4.frame.LZ4FrameDecompressor()
            part = decompressor.decompress(data, max_length=wanted)
            while part:
                parts.append(part)
                wanted -= len(part)
                if not wanted or decompressor.eof or decompressor.needs_input:
                    break
                part = decompressor.decompress(b"", max_length=wanted)
    except (zstandard.ZstdError, RuntimeError, ValueError) as exc:
        raise ChunkDamaged(f"{compression} decompression failed: {exc}") from None
    return parts[0] if len(parts) == 1 else b"".join(parts)


def load_chunks(fd: int, chunks: Iterable[ChunkInfo],
                lookahead: int = LOOKAHEAD) -> Iterator[tuple[ChunkInfo, bytes | ChunkDamaged]]:
    """``(chunk, records or why it is damaged)`` for ``chunks`` in order, loaded ``lookahead`` chunks ahead
    on worker threads (decompression and CRC release the GIL, so they overlap with the consumer)."""
    limit = max_chunk_bytes()
    pool = ThreadPoolExecutor(max_workers=LOAD_THREADS, thread_name_prefix="mcap-chunks")
    pending: deque[tuple[ChunkInfo, Future[bytes]]] = deque()
    try:
        for chunk in chunks:
            pending.append((chunk, pool.submit(load_chunk, fd, chunk, limit)))
            if len(pending) > lookahead:
                yield _result(*pending.popleft())
        while pending:
            yield _result(*pending.popleft())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _result(chunk: ChunkInfo, future: Future[bytes]) -> tuple[ChunkInfo, bytes | ChunkDamaged]:
    try:
        return chunk, future.result()
    except ChunkDamaged as exc:
        return chunk, exc


def chunk_records(data: bytes) -> Iterator[tuple[int, memoryview]]:
    """``(opcode, body)`` of each record in decompressed chunk data; raises :class:`ChunkDamaged`."""
    view = memoryview(data)
    pos, total = 0, len(data)
    while pos < total:
        if pos + _RECORD_HEADER.size > total:
            raise ChunkDamaged("chunk ends inside a record header")
        opcode, length = _RECORD_HEADER.unpack_from(view, pos)
        start = pos + _RECORD_HEADER.size
        pos = start + length
        if pos > total:
            raise ChunkDamaged("chunk ends inside a record")
        yield opcode, view[start:pos]


def message_header(body: memoryview) -> tuple[int, int, int, int]:
    """``(channel_id, sequence, log_time, publish_time)`` of a message record body."""
    return _MESSAGE_FIXED.unpack_from(body, 0)


def message_data(body: memoryview) -> memoryview:
    """The payload of a message record body."""
    return body[_MESSAGE_FIXED.size:]


def parse_schema(body: memoryview) -> SchemaInfo:
    """A schema record body; raises ``ValueError`` (or ``struct.error``) when malformed."""
    (schema_id,) = struct.unpack_from("<H", body, 0)
    name, pos = _string(body, 2)
    encoding, pos = _string(body, pos)
    data, pos = _bytes(body, pos)
    return SchemaInfo(schema_id, name, encoding, data)


def parse_channel(body: memoryview) -> ChannelInfo:
    """A channel record body; raises ``ValueError`` (or ``struct.error``) when malformed."""
    channel_id, schema_id = struct.unpack_from("<HH", body, 0)
    topic, pos = _string(body, 4)
    encoding, pos = _string(body, pos)
    metadata, pos = _map(body, pos)
    return ChannelInfo(channel_id, schema_id, topic, encoding, metadata)


def parse_metadata(body: memoryview) -> tuple[str, dict[str, str]]:
    """A metadata record body as ``(name, data)``."""
    name, pos = _string(body, 0)
    data, _ = _map(body, pos)
    return name, data


# --- summary ---------------------------------------------------------------------------------------


def _read_summary(stream: BinaryIO, result: McapScan) -> None:
    """Read the summary through the footer into ``result`` when it is there and sound."""
    if result.size < len(MAGIC) * 2 + _FOOTER.size:
        return
    stream.seek(result.size - _FOOTER_SIZE)
    tail = stream.read(_FOOTER_SIZE)
    if tail[-len(MAGIC):] != MAGIC:
        return
    opcode, length, summary_start, _, summary_crc = _FOOTER.unpack_from(tail, 0)
    footer_offset = result.size - _FOOTER_SIZE
    if opcode != OP_FOOTER or length != 20 or not 0 < summary_start <= footer_offset:
        return
    stream.seek(summary_start)
    summary = stream.read(footer_offset - summary_start)
    if summary_crc and zlib.crc32(tail[:_FOOTER.size - 4], zlib.crc32(summary)) != summary_crc:
        result.damage.append(Damage(summary_start, len(summary), "summary CRC mismatch"))
        return
    schemas: dict[int, SchemaInfo] = {}
    channels: dict[int, ChannelInfo] = {}
    counts: dict[int, int] | None = None
    indexed: dict[int, IndexedChunk] = {}
    try:
        for opcode, body in chunk_records(summary):
            if opcode == OP_SCHEMA:
                schema = parse_schema(body)
                schemas[schema.id] = schema
            elif opcode == OP_CHANNEL:
                channel = parse_channel(body)
                channels[channel.id] = channel
            elif opcode == OP_CHUNK_INDEX:
                start, end, offset, _, map_length = struct.unpack_from("<QQQQI", body, 0)
                entries = struct.iter_unpack("<HQ", body[36:36 + map_length])
                indexed[offset] = IndexedChunk(start, end, frozenset(channel for channel, _ in entries))
            elif opcode == OP_STATISTICS:
                counts = _statistics_counts(body)
    except (ChunkDamaged, ValueError, struct.error):
        result.damage.append(Damage(summary_start, len(summary), "summary records do not parse"))
        return
    result.schemas.update(schemas)
    result.channels.update(channels)
    result.summary_message_counts = counts
    result.indexed_chunks = indexed
    result.summary_ok = True


def _statistics_counts(body: memoryview) -> dict[int, int]:
    # message count Q, schema H, channel I, attachment I, metadata I, chunk I, start Q, end Q, then the map
    (map_length,) = struct.unpack_from("<I", body, 42)
    entries = struct.iter_unpack("<HQ", body[46:46 + map_length])
    return dict(entries)


def _add_summary_chunks(stream: BinaryIO, result: McapScan) -> None:
    """Add the chunks the summary indexes that the walk did not reach (it lost sync before them), and take
    every indexed chunk's time range and channels from the summary."""
    known = {chunk.offset for chunk in result.chunks}
    missing = [offset for offset in result.indexed_chunks if offset not in known]
    for offset in missing:
        chunk = _chunk_at(stream, offset, result.size)
        if chunk is not None:
            result.chunks.append(chunk)
    if missing:
        result.chunks.sort(key=lambda chunk: chunk.offset)
    for chunk in result.chunks:
        if (index := result.indexed_chunks.get(chunk.offset)) is not None:
            chunk.start_ns, chunk.end_ns = index.start_ns, index.end_ns
            chunk.channel_ids = set(index.channel_ids) or chunk.channel_ids


# --- data section walk ----------------------------------------------------------------------------


def _walk(stream: BinaryIO, result: McapScan) -> None:
    pos = len(MAGIC)
    size = result.size
    while pos < size:
        stream.seek(pos)
        head = stream.read(_RECORD_HEADER.size)
        if len(head) < _RECORD_HEADER.size:
            result.damage.append(Damage(pos, size - pos, f"file ends inside a record header at byte {pos}"))
            return
        opcode, length = _RECORD_HEADER.unpack(head)
        end = pos + _RECORD_HEADER.size + length
        if not _known_opcode(opcode):
            pos = _resync(stream, result, Damage(pos, 0, f"unknown record opcode 0x{opcode:02x} at byte {pos}"))
            continue
        if end > size:
            pos = _resync(stream, result, Damage(pos, 0, f"{_NAMES[opcode]} record at byte {pos} runs past "
                                                         f"the end of the file ({size} bytes)", _NAMES[opcode]))
            continue
        if opcode == OP_DATA_END and length == 4:
            result.data_end_offset = pos
            result.data_section_crc = struct.unpack("<I", stream.read(4))[0]
            return
        if opcode == OP_FOOTER and end + len(MAGIC) == size:
            return
        if opcode in (OP_DATA_END, OP_FOOTER) or not _take_record(stream, result, opcode, pos, length):
            pos = _resync(stream, result, Damage(pos, 0, f"malformed {_NAMES[opcode]} record at byte {pos}",
                                                 _NAMES[opcode]))
            continue
        pos = end


def _take_record(stream: BinaryIO, result: McapScan, opcode: int, pos: int, length: int) -> bool:
    """Index one data-section record whose header was just read; False when it does not parse."""
    if opcode == OP_CHUNK:
        chunk = _chunk_at(stream, pos, result.size)
        if chunk is None:
            return False
        result.chunks.append(chunk)
        return True
    if opcode == OP_MESSAGE_INDEX:
        if result.chunks and length >= 2:
            result.chunks[-1].channel_ids.add(struct.unpack("<H", stream.read(2))[0])
        return True
    if opcode == OP_MESSAGE:
        if length < _MESSAGE_FIXED.size:
            return False
        channel_id, _, log_time, _ = _MESSAGE_FIXED.unpack(stream.read(_MESSAGE_FIXED.size))
        result.loose_messages.append(LooseMessage(pos, length, channel_id, log_time))
        return True
    if opcode == OP_ATTACHMENT:
        result.attachments += 1
        return True
    if opcode in (OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_METADATA):
        body = memoryview(stream.read(length))
        try:
            if opcode == OP_HEADER:
                result.profile, offset = _string(body, 0)
                result.library, _ = _string(body, offset)
            elif opcode == OP_SCHEMA:
                schema = parse_schema(body)
                result.schemas.setdefault(schema.id, schema)
            elif opcode == OP_CHANNEL:
                channel = parse_channel(body)
                result.channels.setdefault(channel.id, channel)
            else:
                result.metadata.append(parse_metadata(body))
        except (ValueError, struct.error):
            return False
        return True
    return True  # index and summary records, private opcodes: nothing to take


def _chunk_at(stream: BinaryIO, pos: int, size: int) -> ChunkInfo | None:
    """The chunk whose record starts at ``pos`` if its header is self-consistent and it ends inside the
    file."""
    stream.seek(pos)
    head = stream.read(_MAX_CHUNK_HEAD)
    return _parse_chunk_head(head, pos, size)


def _parse_chunk_head(head: bytes | memoryview, pos: int, size: int) -> ChunkInfo | None:
    if len(head) < _RECORD_HEADER.size + _CHUNK_FIXED.size:
        return None
    opcode, length = _RECORD_HEADER.unpack_from(head, 0)
    start, end, uncompressed, crc, name_length = _CHUNK_FIXED.unpack_from(head, _RECORD_HEADER.size)
    if opcode != OP_CHUNK or name_length > 4 or start > end:
        return None
    offset = _RECORD_HEADER.size + _CHUNK_FIXED.size
    if len(head) < offset + name_length + 8:
        return None
    try:
        compression = bytes(head[offset:offset + name_length]).decode("ascii")
    except UnicodeDecodeError:
        return None
    (data_length,) = struct.unpack_from("<Q", head, offset + name_length)
    data_offset = offset + name_length + 8
    if compression not in _COMPRESSIONS or data_offset - _RECORD_HEADER.size + data_length != length:
        return None
    if compression == "" and data_length != uncompressed:
        return None
    chunk = ChunkInfo(pos, length, start, end, uncompressed, crc, compression, pos + data_offset,
                      data_length)
    return chunk if chunk.end <= size else None


def _resync(stream: BinaryIO, result: McapScan, damage: Damage) -> int:
    """Skip from ``damage.offset`` to the next plausible chunk header, recording the skipped bytes."""
    pos = damage.offset
    candidate = pos + 1
    while candidate < result.size:
        stream.seek(candidate)
        window = stream.read(_RESYNC_WINDOW + _MAX_CHUNK_HEAD)
        hit = window.find(bytes([OP_CHUNK]))
        while 0 <= hit < _RESYNC_WINDOW:
            head = window[hit:hit + _MAX_CHUNK_HEAD]
            if _parse_chunk_head(head, candidate + hit, result.size) is not None:
                found = candidate + hit
                result.damage.append(replace(damage, length=found - pos))
                return found
            hit = window.find(bytes([OP_CHUNK]), hit + 1)
        candidate += _RESYNC_WINDOW
    result.damage.append(replace(damage, length=result.size - pos))
    return result.size


def _known_opcode(opcode: int) -> bool:
    return OP_HEADER <= opcode <= OP_DATA_END or opcode >= 0x80


_NAMES = {
    OP_HEADER: "header", OP_FOOTER: "footer", OP_SCHEMA: "schema", OP_CHANNEL: "channel",
    OP_MESSAGE: "message", OP_CHUNK: "chunk", OP_MESSAGE_INDEX: "message index",
    OP_CHUNK_INDEX: "chunk index", OP_ATTACHMENT: "attachment", OP_ATTACHMENT_INDEX: "attachment index",
    OP_STATISTICS: "statistics", OP_METADATA: "metadata", OP_METADATA_INDEX: "metadata index",
    OP_SUMMARY_OFFSET: "summary offset", OP_DATA_END: "data end",
    **{code: "private" for code in range(0x80, 0x100)},
}


# --- primitive fields ------------------------------------------------------------------------------


def _bytes(body: memoryview, pos: int) -> tuple[bytes, int]:
    (length,) = struct.unpack_from("<I", body, pos)
    start = pos + 4
    if start + length > len(body):
        raise ValueError("field runs past the end of its record")
    return bytes(body[start:start + length]), start + length


def _string(body: memoryview, pos: int) -> tuple[str, int]:
    raw, pos = _bytes(body, pos)
    return raw.decode("utf-8"), pos


def _map(body: memoryview, pos: int) -> tuple[dict[str, str], int]:
    (length,) = struct.unpack_from("<I", body, pos)
    pos += 4
    end = pos + length
    if end > len(body):
        raise ValueError("map runs past the end of its record")
    entries: dict[str, str] = {}
    while pos < end:
        key, pos = _string(body, pos)
        value, pos = _string(body, pos)
        entries[key] = value
    return entries, pos
