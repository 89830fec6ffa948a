"""A cheap soundness check of a finished recording, for trusting files a crashed or concurrent run left.

:func:`verify_recording` says why a finished MCAP cannot be trusted, or None: it needs its summary and data
end record, no damaged region, every chunk decompressing to its CRC, the statistics' message counts equal
to what the chunks hold, and the data-section CRC the writer recorded. It decodes no message (a quick
ridge2009 trial verifies in milliseconds); ``afford doctor`` checks the content.
"""

from __future__ import annotations

import os
import zlib
from collections import Counter

from afford_data import salvage
from afford_data.errors import InputError

_CRC_BLOCK = 1 << 22


def verify_recording(path: str | os.PathLike[str]) -> str | None:
    """Why the MCAP file at ``path`` is not a sound finished recording (one line), or None when it is."""
    try:
        scan = salvage.scan(path)
    except InputError as error:
        return str(error)
    if scan.damage:
        return scan.damage[0].reason
    if scan.data_end_offset is None or not scan.summary_ok:
        return "no sound summary (the writer did not finish)"
    if scan.summary_message_counts is None:
        return "no statistics record"
    counts: Counter[int] = Counter(message.channel_id for message in scan.loose_messages)
    with open(path, "rb") as stream:
        for chunk, data in salvage.load_chunks(stream.fileno(), scan.chunks):
            if isinstance(data, salvage.ChunkDamaged):
                return f"chunk at byte {chunk.offset}: {data}"
            try:
                counts.update(salvage.message_header(body)[0] for opcode, body in salvage.chunk_records(data)
                              if opcode == salvage.OP_MESSAGE)
            except salvage.ChunkDamaged as error:
                return f"chunk at byte {chunk.offset}: {error}"
        stated = {channel: n for channel, n in scan.summary_message_counts.items() if n}
        if stated != dict(counts):
            return f"statistics count {sum(stated.values())} messages, chunks hold {counts.total()}"
        if scan.data_section_crc and file_crc(stream.fileno(), scan.data_end_offset) != scan.data_section_crc:
            return "data section CRC mismatch"
    return None


def file_crc(descriptor: int, length: int) -> int:
    """CRC32 of the first ``length`` bytes of the file open at ``descriptor`` (an MCAP data section's CRC)."""
    crc, offset = 0, 0
    while offset < length:
        block = os.pread(descriptor, min(_CRC_BLOCK, length - offset), offset)
        if not block:
            break
        crc = zlib.crc32(block, crc)
        offset += len(block)
    return crc
