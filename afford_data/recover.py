"""Salvage a truncated or corrupt MCAP recording into a sound one (``afford recover``).

Every message of every chunk (and unchunked message record) that passes its CRC is copied byte for byte,
in log-time order, with its schemas, channels and metadata, into a new file with a full summary. Messages
whose channel definition was lost with a damaged chunk cannot be written and are counted as orphaned.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

from afford_data import __version__
from afford_data.errors import InputError
from afford_data.reader import McapBag, ReadReport, detect
from afford_data.writer import part_path

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}


@dataclass(frozen=True)
class RecoverReport:
    """What :func:`recover` salvaged from ``source`` into ``dest``."""

    source: Path
    dest: Path
    messages: int
    channels: int
    chunks_read: int
    orphaned_messages: int
    source_report: ReadReport

    @property
    def skipped_chunks(self) -> int:
        """Chunks of the source that could not be used."""
        return self.source_report.skipped_chunks

    def __str__(self) -> str:
        line = (f"recovered {self.messages} messages on {self.channels} channels from "
                f"{self.chunks_read} chunks of {self.source} into {self.dest}")
        if self.orphaned_messages:
            line += f"; {self.orphaned_messages} messages lost their channel definition"
        if self.source_report.complete:
            return line + "; the source was complete"
        return (f"{line}; skipped {self.skipped_chunks} chunks, {self.source_report.skipped_bytes} bytes "
                f"({self.source_report.reason})")


def recover(src: str | Path, dst: str | Path, *, force: bool = False) -> RecoverReport:
    """Write the salvageable part of the MCAP file ``src`` to ``dst`` (via ``dst.part``, then renamed). An
    existing ``dst`` is refused unless ``force``; on any failure nothing is left at ``dst`` or ``dst.part``."""
    src, dst = Path(src), Path(dst)
    kind, _ = detect(src)
    if kind != "mcap" or src.is_dir():
        raise InputError(f"recover works on MCAP files; {src} is a {kind} bag")
    if dst.exists() and dst.resolve() == src.resolve():
        raise InputError(f"recover would overwrite its source {src}; choose another output path")
    if dst.exists() and not force:
        raise InputError(f"{dst} exists; pass --force to replace it")
    temporary = part_path(dst)
    with McapBag(src, None) as bag:
        if force:
            temporary.unlink(missing_ok=True)
        try:
            stream = open(temporary, "xb")  # noqa: SIM115 (closed by _write)
        except FileExistsError:
            raise InputError(f"{temporary} exists: another recover into {dst} is running, or one was killed "
                             "(pass --force to replace it)") from None
        try:
            written = _write(bag, stream)
            os.replace(temporary, dst)
        except BaseException:
            temporary.unlink(missing_ok=True)
            raise
        scan = bag.scan
        counts = bag.message_counts_by_channel
        orphaned = sum(n for cid, n in counts.items() if cid not in scan.channels)
        report = bag.report
        chunks_read = len(scan.chunks) - len(bag.damaged_chunks)
    return RecoverReport(source=src, dest=dst, messages=written, channels=len(scan.channels),
                         chunks_read=chunks_read, orphaned_messages=orphaned, source_report=report)


def _write(bag: McapBag, stream: BinaryIO) -> int:
    """Copy every sound message of ``bag`` into a new MCAP file written to ``stream`` (closed after); returns
    how many."""
    scan = bag.scan
    compressions = {chunk.compression for chunk in scan.chunks}
    compression = _COMPRESSION[compressions.pop()] if len(compressions) == 1 else CompressionType.ZSTD
    with stream:
        writer = Writer(stream, compression=compression, enable_crcs=True, enable_data_crcs=True)
        writer.start(profile=scan.profile, library=f"afford-data/{__version__} recover; {scan.library}")
        for name, data in scan.metadata:
            writer.add_metadata(name, data)
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in scan.schemas.items()}
        channel_ids = {
            cid: writer.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata)
            for cid, c in scan.channels.items()
        }
        written = 0
        for channel_id, sequence, log_time, publish_time, data in bag.raw_messages():
            writer.add_message(channel_ids[channel_id], log_time, data, publish_time, sequence)
            written += 1
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    return written
