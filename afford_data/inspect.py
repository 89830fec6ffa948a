"""What ``afford info`` and ``afford doctor`` say about a recording or bag.

:func:`describe_bag` summarises any bag :func:`afford_data.reader.open_bag` reads. :func:`check_recording`
validates one against the recording contract: file structure (magic, chunk and data-section CRCs, summary)
for MCAP files, then for every format the schemas, log-time order, rate gaps, depth images and header
stamps. A path that is not a bag at all raises :class:`afford_data.errors.InputError`; a damaged recording
gives failing checks.
"""

from __future__ import annotations

import struct
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from afford_data import messages, salvage
from afford_data.checks import Check
from afford_data.integrity import file_crc
from afford_data.reader import Bag, McapBag, open_bag

GAP_FACTOR = 1.5
"""A gap is an interval between consecutive messages longer than this many nominal periods."""
DEPTH_RANGE_M = (0.05, 20.0)
"""Plausible depth in metres for a valid pixel; values outside suggest wrong units or garbage."""


def describe_bag(path: str | Path) -> dict[str, Any]:
    """A JSON-able summary: format, time span, topics with types and counts, metadata, damage. ``complete``
    is checked for MCAP files (every chunk decompressed and CRC-checked, no message decoded); for other
    formats it says that it was not verified."""
    with open_bag(path) as bag:
        counts = bag.message_counts
        description: dict[str, Any] = {"path": str(path), "format": bag.kind}
        if isinstance(bag, McapBag):
            bag.verify()  # decompress and CRC-check every chunk: cheap next to decoding, and what complete means
            scan = bag.scan
            description.update(profile=scan.profile, library=scan.library, size_bytes=scan.size,
                               chunks=len(scan.chunks),
                               compression=sorted({c.compression or "none" for c in scan.chunks}))
            if unchecked := sum(1 for chunk in scan.chunks if not chunk.crc):
                description["chunks_without_crc"] = unchecked
        start, end = bag.time_span or (None, None)
        description.update(
            start_ns=start, end_ns=end,
            duration_s=round((end - start) / messages.NANOSECONDS, 6) if start is not None else 0.0,
            messages=sum(counts.values()),
            topics=[{"topic": topic, "type": typename, "messages": counts.get(topic, 0)}
                    for topic, typename in sorted(bag.topics.items())],
            metadata={name: data for name, data in bag.metadata},
            messages_decoded="not checked (afford doctor decodes every message)",  # info decodes none
        )
        if not isinstance(bag, McapBag):
            description["complete"] = "not verified; run afford doctor"
            return description
        report = bag.report
        description["complete"] = report.complete
        if not report.complete:
            description["damage"] = {"skipped_chunks": report.skipped_chunks,
                                     "skipped_bytes": report.skipped_bytes, "reason": report.reason}
        return description


def check_recording(path: str | Path, nominal_rates: dict[str, float] | None = None) -> list[Check]:
    """Validate a recording; ``nominal_rates`` (``{topic: Hz}``) enables the gap check for those topics."""
    path = Path(path)
    with open_bag(path) as bag:
        checks = _structure_checks(bag) if isinstance(bag, McapBag) else []
        checks.append(_schema_check(bag))
        checks += _message_checks(bag, nominal_rates or {})
        report = bag.report
        checks.append(Check("messages decode", not report.undecoded,
                            "; ".join(report.undecoded_lines()) or "every message read decodes"))
        checks.append(Check("readable", report.complete,
                            "every record is sound" if report.complete else
                            f"skipped {report.skipped_chunks} chunks, {report.skipped_bytes} bytes: {report.reason}"))
    return checks


# --- MCAP structure ----------------------------------------------------------------------------------


def _structure_checks(bag: McapBag) -> list[Check]:
    scan = bag.scan
    with open(scan.path, "rb") as stream:
        stream.seek(max(0, scan.size - len(salvage.MAGIC)))
        tail = stream.read()
    checks = [Check("magic", tail == salvage.MAGIC and scan.profile == "ros2",
                    f"profile {scan.profile!r}, " + ("closing magic present" if tail == salvage.MAGIC
                                                     else "closing magic missing (file not finished)"))]
    counts: dict[int, int] = defaultdict(int)
    for _, data in bag.chunks_data(scan.chunks):
        if data is None:
            continue
        for opcode, body in salvage.chunk_records(data):
            if opcode == salvage.OP_MESSAGE:
                counts[struct.unpack_from("<H", body, 0)[0]] += 1
    for message in scan.loose_messages:
        counts[message.channel_id] += 1
    bad = len(bag.damaged_chunks)
    unchecked = sum(1 for chunk in scan.chunks if chunk.crc == 0)
    checks.append(Check("chunk CRCs", bad == 0 and not (unchecked and _ours(scan)),
                        f"{len(scan.chunks) - bad} of {len(scan.chunks)} chunks sound"
                        + (f", {unchecked} without a CRC" if unchecked else "")))
    checks.append(_data_crc_check(scan))
    checks.append(_summary_check(bag, dict(counts)))
    return checks


def _data_crc_check(scan: salvage.McapScan) -> Check:
    if scan.data_end_offset is None:
        return Check("data section CRC", False, "no data end record (file not finished)")
    if not scan.data_section_crc:
        return Check("data section CRC", not _ours(scan), "the writer recorded no data section CRC")
    with open(scan.path, "rb") as stream:
        crc = file_crc(stream.fileno(), scan.data_end_offset)
    ok = crc == scan.data_section_crc
    return Check("data section CRC", ok, "matches" if ok else f"expected {scan.data_section_crc:08x}, got {crc:08x}")


def _ours(scan: salvage.McapScan) -> bool:
    """Whether this toolkit wrote the file (and so promised CRCs everywhere)."""
    return scan.library.startswith("afford-data/")


def _summary_check(bag: McapBag, counts: dict[int, int]) -> Check:
    scan = bag.scan
    if not scan.summary_ok:
        return Check("summary", False, "no sound summary (file not finished, or its summary is damaged)")
    problems = []
    if scan.summary_message_counts is None:
        problems.append("no statistics record")
    elif {k: v for k, v in scan.summary_message_counts.items() if v} != counts:
        problems.append(f"statistics count {sum(scan.summary_message_counts.values())} messages, "
                        f"chunks hold {sum(counts.values())}")
    if unindexed := [c.offset for c in scan.chunks if not c.channel_ids and c.uncompressed_size]:
        problems.append(f"{len(unindexed)} chunks without message indexes")
    missing = sorted({c.schema_id for c in scan.channels.values() if c.schema_id and c.schema_id not in scan.schemas})
    if missing:
        problems.append(f"channels refer to missing schemas {missing}")
    return Check("summary", not problems, "; ".join(problems) or
                 f"{len(scan.channels)} channels, {len(scan.schemas)} schemas, {sum(counts.values())} messages")


# --- content -----------------------------------------------------------------------------------------


def _schema_check(bag: Bag) -> Check:
    problems = bag.schema_problems() if isinstance(bag, McapBag) else []
    problems += [f"{topic}: {reason}" for topic in sorted(bag.topics) if (reason := bag.undecodable(topic))]
    return Check("schemas", not problems, "; ".join(problems) or f"all {len(bag.topics)} topics decode")


def _message_checks(bag: Bag, nominal_rates: dict[str, float]) -> list[Check]:
    decodable = [topic for topic in bag.topics if not bag.undecodable(topic)]
    times: dict[str, list[int]] = defaultdict(list)
    stamp_problems: dict[str, int] = defaultdict(int)
    stamps_equal = True
    depth_topics: set[str] = set()
    encoding_problems: list[str] = []
    range_problems: list[str] = []
    last_stamp: dict[str, int] = {}
    for topic, log_time, message in bag.messages(decodable):
        times[topic].append(log_time)
        stamp_header = getattr(message, "header", None)
        if stamp_header is not None and hasattr(stamp_header, "stamp"):
            stamp = messages.stamp_ns(stamp_header.stamp)
            if stamp < last_stamp.get(topic, 0) or stamp == 0:
                stamp_problems[topic] += 1
            stamps_equal &= stamp == log_time
            last_stamp[topic] = stamp
        if getattr(message, "__msgtype__", "") == "sensor_msgs/msg/Image":
            is_depth_name = "depth" in topic.split("/")
            if message.encoding in messages.DEPTH_ENCODINGS:
                depth_topics.add(topic)
                if problem := _depth_range_problem(message):
                    range_problems.append(f"{topic} at {log_time}: {problem}")
            elif is_depth_name:
                encoding_problems.append(f"{topic} at {log_time}: encoding {message.encoding}")
    checks = [_order_check(bag, times)]
    if nominal_rates:
        checks.append(_gap_check(times, nominal_rates))
    if depth_topics or encoding_problems:
        checks.append(Check("depth encoding", not encoding_problems, _summarise(encoding_problems) or
                            f"{len(depth_topics)} depth topics, all 16UC1/32FC1"))
    else:
        checks.append(Check("depth encoding", True, "no depth image to check", skipped=True))
    checks.append(Check("depth range", not range_problems, _summarise(range_problems) or
                        f"valid depth within {DEPTH_RANGE_M[0]}-{DEPTH_RANGE_M[1]} m") if depth_topics else
                  Check("depth range", True, "no depth image to check", skipped=True))
    bad_stamps = {t: n for t, n in stamp_problems.items() if n}
    detail = ", ".join(f"{t}: {n} stamps zero or out of log-time order" for t, n in sorted(bad_stamps.items()))
    checks.append(Check("header stamps", not bad_stamps,
                        detail or ("equal to log time" if stamps_equal else "in log-time order")) if last_stamp else
                  Check("header stamps", True, "no message with a header stamp to check", skipped=True))
    return checks


def _order_check(bag: Bag, times: dict[str, list[int]]) -> Check:
    """Per topic, log times positive and non-decreasing in write order (file order for MCAP)."""
    problems = {topic: "log time 0" for topic, values in times.items() if values and values[0] <= 0}
    if isinstance(bag, McapBag):
        last: dict[int, int] = {}
        backwards: dict[int, int] = defaultdict(int)
        for _, data in bag.chunks_data(bag.scan.chunks):
            if data is None:
                continue
            for opcode, body in salvage.chunk_records(data):
                if opcode == salvage.OP_MESSAGE:
                    channel_id, _, log_time, _ = salvage.message_header(body)
                    if log_time < last.get(channel_id, 0):
                        backwards[channel_id] += 1
                    last[channel_id] = log_time
        for channel_id, count in backwards.items():
            channel = bag.scan.channels.get(channel_id)
            problems[channel.topic if channel else f"channel {channel_id}"] = f"{count} times backwards"
    return Check("log time order", not problems,
                 ", ".join(f"{t}: {p}" for t, p in sorted(problems.items())) or "monotonic on every topic")


def _gap_check(times: dict[str, list[int]], nominal_rates: dict[str, float]) -> Check:
    problems = []
    for topic, rate in sorted(nominal_rates.items()):
        values = times.get(topic, [])
        if len(values) < 2:
            problems.append(f"{topic}: {len(values)} messages")
            continue
        period = messages.NANOSECONDS / rate
        intervals = np.diff(np.asarray(values, dtype=np.int64))
        gaps = int(np.count_nonzero(intervals > GAP_FACTOR * period))
        if gaps:
            problems.append(f"{topic}: {gaps} gaps, longest {intervals.max() / 1e6:.1f} ms at {rate:g} Hz")
    return Check("rate gaps", not problems, "; ".join(problems) or
                 f"no gap over {GAP_FACTOR} periods on {len(nominal_rates)} topics")


def _depth_range_problem(message: Any) -> str:
    try:
        metres = messages.depth_to_metres(message)
    except messages.MessageError as exc:
        return str(exc)
    valid = metres[np.isfinite(metres)]
    if valid.size == 0:
        return "no valid pixel"
    low, high = float(valid.min()), float(valid.max())
    if low < DEPTH_RANGE_M[0] or high > DEPTH_RANGE_M[1]:
        return f"depth {low:.3f}-{high:.3f} m outside {DEPTH_RANGE_M[0]}-{DEPTH_RANGE_M[1]} m"
    return ""


def _summarise(problems: list[str], shown: int = 3) -> str:
    more = f" (and {len(problems) - shown} more)" if len(problems) > shown else ""
    return "; ".join(problems[:shown]) + more
