"""One reader for every bag the toolkit meets: our MCAP recordings (and any ``ros2``-profile MCAP file),
rosbag2 bags (a directory with ``metadata.yaml``, a bare ``.db3``) and ROS 1 ``.bag`` files.

MCAP files are read by :mod:`afford_data.salvage`, so a truncated or corrupt file yields everything up to
its last sound chunk, skipping only damaged chunks, and :attr:`Bag.report` says what was lost. rosbag2
directories, ``.db3`` and ROS 1 files go through ``rosbags.highlevel.AnyReader``. Messages come out as the
contract's message classes (ROS 1 types are migrated field by field, e.g. ``CameraInfo.K`` → ``k``) in
log-time order. Anything that cannot be read as a bag raises :class:`afford_data.errors.InputError`.
"""

from __future__ import annotations

import heapq
import itertools
import struct
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO, Self

import numpy as np
from rosbags.convert.converter import migrate_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces.typing import Typesdict
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

from afford_data import messages, salvage
from afford_data.errors import InputError
from afford_data.topicmap import TopicMap, load_topic_map

ROS1_MAGIC = b"#ROSBAG V2.0\n"
SQLITE_MAGIC = b"SQLite format 3\x00"
BAG_SUFFIXES = (".mcap", ".db3", ".bag")
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
_DECODE_ERRORS = (SerdeError, struct.error, IndexError, ValueError, KeyError, UnicodeDecodeError,
                  AssertionError)

Decoder = Callable[[memoryview | bytes], Any]


@dataclass(frozen=True)
class ReadReport:
    """What reading a bag lost: ``complete`` is False when anything was skipped or the file is unfinished."""

    complete: bool = True
    skipped_chunks: int = 0
    skipped_bytes: int = 0
    reason: str = ""
    undecoded: dict[str, tuple[int, str]] = field(default_factory=dict)
    """``{topic: (messages skipped because they do not decode, the first one's reason)}`` (the file is
    sound; ``complete`` is about the file)."""

    def undecoded_lines(self, topics: Iterable[str] | None = None) -> list[str]:
        """One ``"topic: N messages do not decode (first: why)"`` per topic of ``topics`` (default all)."""
        wanted = set(self.undecoded) if topics is None else set(topics)
        return [f"{topic}: {count} message{'s' * (count > 1)} do{'es' * (count == 1)} not decode (first: {why})"
                for topic, (count, why) in sorted(self.undecoded.items()) if topic in wanted]


class Bag(ABC):
    """An open bag. Use as a context manager; topic names are after the topic map."""

    path: Path
    kind: str

    def __init__(self, path: Path, raw_topics: dict[str, str], topic_map: TopicMap | None) -> None:
        self.path = path
        self._names = topic_map.apply(raw_topics) if topic_map else {name: name for name in raw_topics}
        self._raw = {name: raw for raw, name in self._names.items()}
        self.topics: dict[str, str] = {self._names[raw]: typename for raw, typename in raw_topics.items()}
        """``{topic: typename}`` of every topic in the bag."""
        self._undecoded: dict[str, tuple[int, str]] = {}

    @property
    @abstractmethod
    def message_counts(self) -> dict[str, int]:
        """``{topic: number of messages}`` (as far as the bag could be read)."""

    @property
    @abstractmethod
    def time_span(self) -> tuple[int, int] | None:
        """``(first, last)`` log time in nanoseconds, None for a bag without messages."""

    @property
    def report(self) -> ReadReport:
        """What was skipped so far (final once a full pass over :meth:`messages` is done)."""
        return ReadReport(undecoded=dict(self._undecoded))

    def undecodable(self, topic: str) -> str:
        """Why messages on ``topic`` cannot be decoded, or ``""`` when they can."""
        return ""

    def losses(self, topics: Iterable[str], start_ns: int | None = None, end_ns: int | None = None) -> list[str]:
        """``"topics: why"`` for each damaged part of the bag that may have held messages on ``topics``
        logged in ``[start_ns, end_ns)``, then one line per topic of ``topics`` whose messages read so far
        did not all decode; empty when none. (rosbags raises on damage instead.)"""
        return self.report.undecoded_lines(topics)

    def _skip_undecodable(self, raw_topic: str, log_time: int, exc: BaseException) -> None:
        """Count a message that does not decode (it is skipped, not the whole read)."""
        topic = self._names[raw_topic]
        count, why = self._undecoded.get(topic, (0, f"at {log_time} ns: {_first_line(exc)}"))
        self._undecoded[topic] = (count + 1, why)

    @property
    def metadata(self) -> list[tuple[str, dict[str, str]]]:
        """MCAP metadata records ``(name, data)``; empty for other formats."""
        return []

    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[tuple[str, int, Any]]:
        """``(topic, log_time_ns, message)`` in log-time order, for ``topics`` (default all) with
        ``start_ns <= log_time_ns < end_ns``."""
        if topics is None:
            raw = list(self._names)
        else:
            wanted = [topics] if isinstance(topics, str) else list(topics)
            if missing := [name for name in wanted if name not in self._raw]:
                raise InputError(f"{self.path} has no topic {', '.join(missing)} "
                                 f"(topics: {', '.join(sorted(self.topics)) or 'none'})")
            raw = [self._raw[name] for name in wanted]
        for topic, log_time, message in self._messages(raw, start_ns, end_ns):
            yield self._names[topic], log_time, message

    def images(self, topic: str, start_ns: int | None = None,
               end_ns: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        """``(log_time_ns, pixels)`` of an ``Image`` or ``CompressedImage`` topic, as numpy arrays
        ((H, W) or (H, W, C), RGB channel order for decoded colour)."""
        typename = self.topics.get(topic)
        if typename is not None and typename not in IMAGE_TYPES:
            raise InputError(f"{self.path}: {topic} carries {typename}, not an image")
        for _, log_time, message in self.messages([topic], start_ns, end_ns):
            yield log_time, image_pixels(message, topic, log_time)

    @abstractmethod
    def _messages(self, raw_topics: list[str], start_ns: int | None,
                  end_ns: int | None) -> Iterator[tuple[str, int, Any]]: ...

    @abstractmethod
    def close(self) -> None:
        """Release the file."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def open_bag(path: str | Path, topic_map: TopicMap | str | Path | None = None) -> Bag:
    """Open the bag at ``path`` (format detected from content); ``topic_map`` a :class:`TopicMap` or the
    path of a topic map YAML file."""
    if topic_map is not None and not isinstance(topic_map, TopicMap):
        topic_map = load_topic_map(topic_map)
    kind, target = detect(Path(path))
    if kind == "mcap":
        return McapBag(target, topic_map)
    return RosbagsBag(target, kind, topic_map)


def detect(path: Path) -> tuple[str, Path]:
    """``(kind, file or directory to open)`` with kind ``mcap``, ``rosbag2`` or ``rosbag1``; raises
    :class:`InputError` for anything that is not a bag or is named as another format."""
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag2", path
        inside = sorted(p for p in path.iterdir() if p.suffix in BAG_SUFFIXES and p.is_file())
        if not inside:
            raise InputError(f"{path} is a directory without a bag (no metadata.yaml and no "
                             f"{', '.join(BAG_SUFFIXES)} file)")
        if len(inside) > 1:
            raise InputError(f"{path} has no metadata.yaml and several bag files; open one of: "
                             f"{', '.join(p.name for p in inside)}")
        path = inside[0]
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(SQLITE_MAGIC))
    except FileNotFoundError:
        raise InputError(f"{path} does not exist") from None
    except OSError as exc:
        raise InputError(f"cannot open {path}: {exc.strerror or exc}") from None
    if not head:
        raise InputError(f"{path} is empty")
    if head.startswith(salvage.MAGIC) or salvage.MAGIC.startswith(head):
        return "mcap", path
    if head.startswith(ROS1_MAGIC[: len(head)]):
        if path.suffix != ".bag":
            raise InputError(f"{path} is a ROS 1 bag, not a ROS 2 {path.suffix or 'bag'} file; "
                             "rename it to *.bag")
        return "rosbag1", path
    if head == SQLITE_MAGIC:
        if path.suffix != ".db3":
            raise InputError(f"{path} is a rosbag2 SQLite file named {path.suffix or 'without suffix'}; "
                             "rename it to *.db3")
        return "rosbag2", path
    expected = {".mcap": "an MCAP file (wrong magic)", ".db3": "a rosbag2 SQLite file",
                ".bag": "a ROS 1 bag (no #ROSBAG V2.0 header)"}
    raise InputError(f"{path} is not {expected.get(path.suffix, 'a bag (unrecognised content)')}")


# --- MCAP ------------------------------------------------------------------------------------------


class McapBag(Bag):
    """An MCAP file read through the salvage scanner."""

    kind = "mcap"

    def __init__(self, path: Path, topic_map: TopicMap | None) -> None:
        self._scan = salvage.scan(path)
        self._stream: BinaryIO = open(path, "rb")  # noqa: SIM115 (closed by close)
        self._bad: dict[int, tuple[int, str]] = {}  # chunk offset -> (record size, reason)
        self._sound: set[int] = set()  # offsets of the chunks that loaded and passed their CRC
        self._counts: dict[int, int] = dict(self._scan.summary_message_counts or {})
        if not self._scan.summary_ok:
            self._harvest()  # channels may be defined only inside chunks
        self._decoders: dict[int, Decoder | str] = {}
        self._channel_topics: dict[int, str] = {}
        raw_topics: dict[str, str] = {}
        for channel in self._scan.channels.values():
            schema = self._scan.schemas.get(channel.schema_id)
            raw_topics.setdefault(channel.topic, schema.name if schema else "")
            self._channel_topics[channel.id] = channel.topic
        try:
            super().__init__(path, raw_topics, topic_map)
        except InputError:
            self._stream.close()
            raise

    @property
    def scan(self) -> salvage.McapScan:
        """The file's index (schemas, channels, chunks, damage)."""
        return self._scan

    @property
    def metadata(self) -> list[tuple[str, dict[str, str]]]:
        return list(self._scan.metadata)

    @property
    def message_counts(self) -> dict[str, int]:
        counts = dict.fromkeys(self.topics, 0)
        for channel_id, count in self._counts.items():
            if channel_id in self._channel_topics:
                counts[self._names[self._channel_topics[channel_id]]] += count
        return counts

    @property
    def time_span(self) -> tuple[int, int] | None:
        bounds = [(c.start_ns, c.end_ns) for c in self._scan.chunks if c.offset not in self._bad]
        bounds += [(m.log_time, m.log_time) for m in self._scan.loose_messages]
        if not bounds:
            return None
        return min(b[0] for b in bounds), max(b[1] for b in bounds)

    def undecodable(self, topic: str) -> str:
        raw = self._raw.get(topic)
        reasons = [self._decoder(cid) for cid, name in self._channel_topics.items() if name == raw]
        return "; ".join(sorted({r for r in reasons if isinstance(r, str)}))

    def schema_problems(self) -> list[str]:
        """Why each schema of the file that does not parse fails, as ``name: reason``."""
        problems = []
        for schema in self._scan.schemas.values():
            parsed = _parse_schema(schema)
            if isinstance(parsed, str):
                problems.append(f"{schema.name}: {parsed}")
        return problems

    @property
    def message_counts_by_channel(self) -> dict[int, int]:
        """``{channel id: number of messages}``, from the summary or, without one, from the sound chunks."""
        return dict(self._counts)

    @property
    def damaged_chunks(self) -> dict[int, str]:
        """``{chunk offset: why it was skipped}`` for the chunks found damaged so far."""
        return {offset: why for offset, (_, why) in self._bad.items()}

    @property
    def report(self) -> ReadReport:
        scan = self._scan
        reasons = [damage.reason for damage in scan.damage]
        reasons += [f"chunk at byte {offset}: {why}" for offset, (_, why) in sorted(self._bad.items())]
        if scan.data_end_offset is None:
            reasons.append("the file has no data end record: the writer did not finish")
        elif not scan.summary_ok:
            reasons.append("the file has no sound summary")
        skipped = sum(1 for damage in scan.damage if damage.record == "chunk")
        return ReadReport(
            complete=scan.complete and not self._bad,
            skipped_chunks=skipped + len(self._bad),
            skipped_bytes=sum(d.length for d in scan.damage) + sum(n for n, _ in self._bad.values()),
            reason="; ".join(reasons),
            undecoded=dict(self._undecoded),
        )

    def close(self) -> None:
        self._stream.close()

    def verify(self) -> None:
        """Load every chunk not read yet, so that :attr:`report` covers each chunk's CRC."""
        self._verify(self._scan.chunks)

    def losses(self, topics: Iterable[str], start_ns: int | None = None, end_ns: int | None = None) -> list[str]:
        """See :meth:`Bag.losses`. The chunks of the span not read yet are verified first. A damaged chunk's
        times and channels come from the summary's chunk index, else from its header and message indexes;
        a region that did not parse, without a summary, lies between the sound chunks around it (the writer
        writes in log-time order) and may have held any topic."""
        topics = list(topics)
        raws = {self._raw[topic] for topic in topics if topic in self._raw}
        wanted = {cid for cid, raw in self._channel_topics.items() if raw in raws}
        low = start_ns if start_ns is not None else 0
        high = end_ns if end_ns is not None else 1 << 64
        self._verify(chunk for chunk in self._scan.chunks
                     if chunk.end_ns >= low and chunk.start_ns < high and self._may_hold(chunk.channel_ids, wanted))
        lines = []
        for first, last, channels, why in self._damaged_spans():
            hit = sorted({self._names[self._channel_topics[cid]] for cid in wanted
                          if channels is None or cid in channels})
            if hit and last >= low and first < high:
                lines.append(f"{', '.join(hit)}: {why}")
        return lines + self.report.undecoded_lines(topics)

    def _verify(self, chunks: Iterable[salvage.ChunkInfo]) -> None:
        """Load (and split into records) each of ``chunks`` not yet known sound or damaged."""
        pending = [chunk for chunk in chunks if chunk.offset not in self._sound and chunk.offset not in self._bad]
        for chunk, data in self.chunks_data(pending):
            if data is not None:
                try:
                    for _ in salvage.chunk_records(data):
                        pass
                except salvage.ChunkDamaged as exc:
                    self._bad[chunk.offset] = (chunk.end - chunk.offset, str(exc))

    def _may_hold(self, channel_ids: set[int] | frozenset[int], wanted: set[int]) -> bool:
        """Whether a chunk indexed as holding ``channel_ids`` may hold a message on ``wanted`` (message indexes
        naming unknown channels, or none, are no evidence)."""
        return not channel_ids or not channel_ids <= self._scan.channels.keys() or bool(channel_ids & wanted)

    def _damaged_spans(self) -> Iterator[tuple[int, int, set[int] | frozenset[int] | None, str]]:
        """``(first, last log time, channels or None for any, why)`` of each damaged part found so far."""
        scan = self._scan
        chunks = {chunk.offset: chunk for chunk in scan.chunks}
        for offset in sorted(self._bad.keys() | (scan.indexed_chunks.keys() - chunks.keys())):
            index, chunk = scan.indexed_chunks.get(offset), chunks.get(offset)
            why = f"chunk at byte {offset}: " + (self._bad[offset][1] if offset in self._bad else
                                                 "its record does not parse")
            if index is not None:
                yield index.start_ns, index.end_ns, index.channel_ids or None, why
            elif chunk is not None:
                known = chunk.channel_ids and chunk.channel_ids <= scan.channels.keys()
                yield chunk.start_ns, chunk.end_ns, chunk.channel_ids if known else None, why
        if scan.summary_ok:
            return  # the summary indexes every chunk; what else a damaged region held is no message
        sound = [chunk for chunk in scan.chunks if chunk.offset not in self._bad]
        for damage in scan.damage:
            if damage.offset in chunks or (scan.data_end_offset is not None and damage.offset > scan.data_end_offset):
                continue
            before = [chunk.end_ns for chunk in sound if chunk.offset < damage.offset]
            after = [chunk.start_ns for chunk in sound if chunk.offset >= damage.offset + damage.length]
            yield (max(before) if before else 0, min(after) if after else 1 << 64, None,
                   f"{damage.reason} ({damage.length} bytes)")

    def chunks_data(self, chunks: Iterable[salvage.ChunkInfo]) -> Iterator[tuple[salvage.ChunkInfo, bytes | None]]:
        """``(chunk, decompressed records)`` in order, None (noted in :attr:`report`) for a damaged chunk."""
        loaded = salvage.load_chunks(self._stream.fileno(), chunks)
        try:
            for chunk, data in loaded:
                if isinstance(data, salvage.ChunkDamaged):
                    self._bad[chunk.offset] = (chunk.end - chunk.offset, str(data))
                    yield chunk, None
                else:
                    self._sound.add(chunk.offset)
                    yield chunk, data
        finally:
            loaded.close()

    def _harvest(self) -> None:
        """Without a summary, read every chunk once for its schemas, channels and message counts."""
        for chunk, data in self.chunks_data(self._scan.chunks):
            if data is None:
                continue
            times = []
            try:
                for opcode, body in salvage.chunk_records(data):
                    if opcode == salvage.OP_MESSAGE:
                        channel_id, _, log_time, _ = salvage.message_header(body)
                        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
                        times.append(log_time)
                    elif opcode == salvage.OP_SCHEMA:
                        schema = salvage.parse_schema(body)
                        self._scan.schemas.setdefault(schema.id, schema)
                    elif opcode == salvage.OP_CHANNEL:
                        channel = salvage.parse_channel(body)
                        self._scan.channels.setdefault(channel.id, channel)
            except (salvage.ChunkDamaged, ValueError, struct.error) as exc:
                self._bad[chunk.offset] = (chunk.end - chunk.offset, str(exc))
                continue
            if times:  # the header's times are not CRC-protected; the messages' are
                chunk.start_ns, chunk.end_ns = min(times), max(times)
        for message in self._scan.loose_messages:
            self._counts[message.channel_id] = self._counts.get(message.channel_id, 0) + 1

    def _decoder(self, channel_id: int) -> Decoder | str:
        """The decode function of a channel, or why it cannot be decoded."""
        if channel_id not in self._decoders:
            self._decoders[channel_id] = self._make_decoder(self._scan.channels[channel_id])
        return self._decoders[channel_id]

    def _make_decoder(self, channel: salvage.ChannelInfo) -> Decoder | str:
        if channel.message_encoding != "cdr":
            return f"message encoding {channel.message_encoding!r} is not cdr"
        schema = self._scan.schemas.get(channel.schema_id)
        if schema is None:
            return ("no schema" if channel.schema_id == 0
                    else f"schema {channel.schema_id} is missing (lost with a damaged chunk)")
        ours = messages.typestore()
        if schema.encoding == "" or not schema.data:
            if schema.name in ours.types:
                return _cdr_decoder(ours, schema.name)
            return f"unknown message type {schema.name} (the file embeds no definition)"
        types = _parse_schema(schema)
        if isinstance(types, str):
            return types
        if all(ours.fielddefs.get(name) == definition for name, definition in types.items()):
            return _cdr_decoder(ours, schema.name)
        store = get_typestore(Stores.EMPTY)
        try:
            store.register(types)
            store.generate_msgdef(schema.name)
        except (TypesysError, KeyError) as exc:
            return f"the definition of {schema.name} is incomplete or conflicting: {_first_line(exc)}"
        return _cdr_decoder(store, schema.name)

    def _messages(self, raw_topics: list[str], start_ns: int | None,
                  end_ns: int | None) -> Iterator[tuple[str, int, Any]]:
        wanted = set(raw_topics)
        channel_ids = {cid for cid, topic in self._channel_topics.items() if topic in wanted}
        decoders: dict[int, Decoder] = {}
        for channel_id in sorted(channel_ids):
            decoder = self._decoder(channel_id)
            if isinstance(decoder, str):
                raise InputError(f"{self.path}: cannot decode {self._channel_topics[channel_id]}: {decoder}")
            decoders[channel_id] = decoder
        for channel_id, _, log_time, _, data in self.raw_messages(channel_ids, start_ns, end_ns):
            topic = self._channel_topics[channel_id]
            try:
                message = decoders[channel_id](data)
            except _DECODE_ERRORS as exc:
                self._skip_undecodable(topic, log_time, exc)
                continue
            yield topic, log_time, message

    def raw_messages(self, channel_ids: set[int] | None = None, start_ns: int | None = None,
                     end_ns: int | None = None) -> Iterator[tuple[int, int, int, int, memoryview]]:
        """``(channel_id, sequence, log_time, publish_time, data)`` of every sound message on
        ``channel_ids`` (default: every known channel), merged across chunks in log-time order."""
        if channel_ids is None:
            channel_ids = set(self._scan.channels)
        low = start_ns if start_ns is not None else 0
        high = end_ns if end_ns is not None else 1 << 64
        known = set(self._scan.channels)
        sources: list[tuple[int, int, salvage.ChunkInfo | salvage.LooseMessage]] = []
        for chunk in self._scan.chunks:
            if chunk.end_ns < low or chunk.start_ns >= high or chunk.offset in self._bad:
                continue
            if chunk.channel_ids and chunk.channel_ids <= known and not chunk.channel_ids & channel_ids:
                continue  # its message indexes (trusted only when they name known channels) exclude it
            sources.append((chunk.start_ns, chunk.offset, chunk))
        for loose in self._scan.loose_messages:
            if loose.channel_id in channel_ids and low <= loose.log_time < high:
                sources.append((loose.log_time, loose.offset, loose))
        sources.sort(key=lambda source: (source[0], source[1]))
        loaded = self.chunks_data(source for _, _, source in sources if isinstance(source, salvage.ChunkInfo))
        heap: list[tuple[int, int, memoryview]] = []
        order = itertools.count()
        index = 0
        try:
            while index < len(sources) or heap:
                while index < len(sources) and (not heap or sources[index][0] <= heap[0][0]):
                    for log_time, body in self._source_messages(sources[index][2], loaded, channel_ids):
                        if low <= log_time < high:
                            heapq.heappush(heap, (log_time, next(order), body))
                    index += 1
                if heap:
                    body = heapq.heappop(heap)[2]
                    yield (*salvage.message_header(body), salvage.message_data(body))
        finally:
            loaded.close()

    def _source_messages(self, source: salvage.ChunkInfo | salvage.LooseMessage,
                         loaded: Iterator[tuple[salvage.ChunkInfo, bytes | None]],
                         channel_ids: set[int]) -> Iterator[tuple[int, memoryview]]:
        """``(log_time, message record body)`` of the messages on ``channel_ids`` in one chunk (the next of
        ``loaded``) or unchunked record."""
        if isinstance(source, salvage.LooseMessage):
            self._stream.seek(source.offset + 9)
            yield source.log_time, memoryview(self._stream.read(source.length))
            return
        chunk, data = next(loaded)
        assert chunk is source, "chunks are loaded in merge order"
        if data is None:
            return
        try:
            bodies = [body for opcode, body in salvage.chunk_records(data) if opcode == salvage.OP_MESSAGE]
        except salvage.ChunkDamaged as exc:
            self._bad[source.offset] = (source.end - source.offset, str(exc))
            return
        for body in bodies:
            channel_id, _, log_time, _ = salvage.message_header(body)
            if channel_id in channel_ids:
                yield log_time, body


def _parse_schema(schema: salvage.SchemaInfo) -> Typesdict | str:
    """The types a ``ros2msg``/``ros2idl`` schema defines, or why it does not parse."""
    try:
        text = schema.data.decode("utf-8")
        if schema.encoding == "ros2msg":
            return get_types_from_msg(text, schema.name)
        if schema.encoding in ("ros2idl", "omgidl"):
            return get_types_from_idl(text)
    except (UnicodeDecodeError, TypesysError) as exc:
        return f"the definition of {schema.name} does not parse: {_first_line(exc)}"
    return f"schema encoding {schema.encoding!r} is not ros2msg or ros2idl"


def _cdr_decoder(store: Typestore, typename: str) -> Decoder:
    return lambda data: store.deserialize_cdr(data, typename)


# --- rosbag2 and ROS 1 through rosbags --------------------------------------------------------------


class RosbagsBag(Bag):
    """A rosbag2 directory or ``.db3`` file, or a ROS 1 bag, read through ``rosbags.highlevel.AnyReader``."""

    def __init__(self, path: Path, kind: str, topic_map: TopicMap | None) -> None:
        self.kind = kind
        try:
            self._reader = AnyReader([path], default_typestore=messages.typestore())
            self._reader.open()
        except Exception as exc:  # rosbags raises many types for broken bags; report them as one line
            raise InputError(f"cannot read {path} as a {_KIND_NAMES[kind]}: {_first_line(exc)}") from None
        connections = self._reader.connections
        self._decoders = {connection.id: self._make_decoder(connection.msgtype) for connection in connections}
        try:
            super().__init__(path, {c.topic: c.msgtype for c in connections}, topic_map)
        except InputError:
            self.close()
            raise

    @property
    def time_span(self) -> tuple[int, int] | None:
        if not self._reader.message_count:
            return None
        return self._reader.start_time, self._reader.end_time - 1

    @property
    def message_counts(self) -> dict[str, int]:
        counts = dict.fromkeys(self.topics, 0)
        for connection in self._reader.connections:
            counts[self._names[connection.topic]] += connection.msgcount
        return counts

    def close(self) -> None:
        if self._reader.stack is not None:
            self._reader.close()

    def _make_decoder(self, typename: str) -> Decoder:
        theirs, ours = self._reader.typestore, messages.typestore()
        known = typename in ours.types
        if self._reader.is2:
            if known and _same_definition(theirs, ours, typename):
                return lambda data: ours.deserialize_cdr(data, typename)
            return lambda data: theirs.deserialize_cdr(data, typename)
        if known:
            cache: dict[str, object] = {}
            return lambda data: migrate_message(theirs, ours, typename, typename, cache,
                                                theirs.deserialize_ros1(data, typename))
        return lambda data: theirs.deserialize_ros1(data, typename)

    def _messages(self, raw_topics: list[str], start_ns: int | None,
                  end_ns: int | None) -> Iterator[tuple[str, int, Any]]:
        wanted = set(raw_topics)
        connections = [c for c in self._reader.connections if c.topic in wanted]
        if not connections:
            return
        stream = self._reader.messages(connections=connections, start=start_ns, stop=end_ns)
        while True:
            try:
                connection, log_time, data = next(stream)
            except StopIteration:
                return
            except Exception as exc:  # see __init__
                raise InputError(f"{self.path}: reading failed: {_first_line(exc)}") from None
            try:
                message = self._decoders[connection.id](data)
            except _DECODE_ERRORS as exc:
                self._skip_undecodable(connection.topic, log_time, exc)
                continue
            yield connection.topic, log_time, message


_KIND_NAMES = {"rosbag2": "rosbag2 bag", "rosbag1": "ROS 1 bag"}


def _same_definition(theirs: Typestore, ours: Typestore, typename: str) -> bool:
    """Whether ``typename`` and every type it nests are defined field for field alike in both stores."""
    pending, seen = [typename], set()
    while pending:
        name = pending.pop()
        if name in seen:
            continue
        seen.add(name)
        mine, other = ours.fielddefs.get(name), theirs.fielddefs.get(name)
        if mine is None or other is None or mine[1] != other[1]:
            return False
        for _, (node, detail) in mine[1]:
            inner = detail[0] if node in (Nodetype.SEQUENCE, Nodetype.ARRAY) else (node, detail)
            if inner[0] == Nodetype.NAME:
                pending.append(inner[1])
    return True


# --- images ----------------------------------------------------------------------------------------


def image_pixels(message: Any, topic: str = "", log_time: int = 0) -> np.ndarray:
    """The pixels of an ``Image`` or ``CompressedImage`` message (see :meth:`Bag.images`); ``topic`` and
    ``log_time`` name the message in the InputError raised when it does not decode."""
    import cv2  # here, not at the top: OpenCV's import is a third of `afford info`'s start-up

    try:
        if message.__msgtype__ == "sensor_msgs/msg/Image":
            return messages.array_from_image(message)
        pixels = cv2.imdecode(np.asarray(message.data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    except messages.MessageError as exc:
        raise InputError(f"image on {topic} at {log_time} ns: {exc}") from None
    if pixels is None:
        raise InputError(f"compressed image on {topic} at {log_time} ns ({message.format!r}) does not decode")
    if pixels.ndim == 3 and pixels.shape[2] == 3:
        return cv2.cvtColor(pixels, cv2.COLOR_BGR2RGB)
    return pixels


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
