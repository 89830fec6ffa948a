"""Streaming conversion of recordings and bags into one feature table, shared by every protocol.

``run(spec, inputs, out, ...)`` finds the bags among the inputs (session directories, trial MCAP files,
rosbag2 directories or files, ROS 1 bags), splits each into trials by the ``trial_start``/``trial_end``
events on ``/afford/trial``, and converts the trials through an executor, one task per trial, so memory
depends on one trial's data only. Converted rows are cached beside the table, keyed by the input file's
sha256, the trial's position in it, the converter version, its parameters and the topic map, so a rerun
converts only what is missing. A trial that cannot be converted is kept out of the table and listed,
with its reason, in the table's metadata and in the returned :class:`ConversionSummary`.

An input the reader could not read whole (truncated, a damaged chunk) still gives the trials that are
sound in it; what it lost is listed as damage in the summary and the metadata.

Exit semantics for the CLI: ``summary.exit_code`` is 0 when every trial converted from undamaged inputs
(or failures were allowed), 1 otherwise. When no trial at all converts, :class:`ConversionFailed` (an
AffordError, exit 2) is raised with one line, and no table is written.
"""

from __future__ import annotations

import base64
import hashlib
import json
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afford_data import provenance
from afford_data.errors import AffordError, InputError
from afford_data.executors import make_executor
from afford_data.interrupts import sigterm_as_interrupt
from afford_data.locking import exclusive
from afford_data.progress import progress
from afford_data.reader import Bag, open_bag
from afford_data.schemas import TableSchema
from afford_data.tables import read_table, write_table
from afford_data.topicmap import load_topic_map, type_errors

TRIAL_TOPIC = "/afford/trial"
BAG_SUFFIXES = (".mcap", ".bag", ".db3")
PART_SUFFIX = ".part"
LOCK_SUFFIX = ".lock"
NATIVE_THREADS = 1
"""Threads per native thread pool (BLAS, OpenCV, Open3D) in each conversion task: trials run in parallel
across workers, and the libraries' own threads only spin on, or oversubscribe the cores for, one trial's small
arrays. Measured on 48 ridge2009 trials in one process: BLAS and OpenCV capped, the same 14.0 s with 15.3
CPU-seconds instead of 18.9; Open3D's extra thread did 0.9 CPU-s for 0.2 s of wall time. On 160 trials, 2
workers against 1: ratio 1.62–1.68 with BLAS and OpenCV capped, 1.77 with Open3D capped too
(bench/bench_convert.py)."""


class ConversionFailed(AffordError):
    """No trial of the inputs could be converted (exit 2, one line)."""


class TrialError(Exception):
    """A trial that cannot be converted; the message is the reason reported for it."""


@dataclass(frozen=True)
class TrialWindow:
    """One trial inside a bag: its position, its log-time span, and the index its events carry."""

    ordinal: int
    start_ns: int | None
    end_ns: int | None
    trial_index: int | None = None
    complete: bool = True


@dataclass(frozen=True)
class Converter:
    """What a protocol plugs into the pipeline. ``convert_trial(bag, window)`` returns one row (a dict with
    the schema's columns), or a list of rows for a trial of several samples (hermans2011: one per picture), or
    raises TrialError; it must be a module-level function. ``params`` describes
    the converter's tuning (for the cache key and the provenance)."""

    protocol: str
    schema: TableSchema
    version: str
    params: dict[str, Any]
    required_topics: tuple[str, ...]
    convert_trial: Callable[[Bag, TrialWindow], dict[str, Any]]
    topic_types: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """The message types each topic read may carry (``{topic: types}``); topics left out are not checked."""
    auxiliary: tuple[str, ...] = ()
    """Names of the bags in a session directory that hold no trials (ridge2013's ``calibration.mcap``)."""
    requires: Callable[[Bag], tuple[str, ...]] | None = None
    """The topics a given bag must carry, for a protocol whose bags are of several kinds (hermans2011: a
    behaviour attempt carries no pictures); None: ``required_topics``. A module-level function."""
    finalise: Callable[[list[dict[str, Any]]], tuple[list[dict[str, Any]], dict[str, Any]]] | None = None
    """A join across trials after all are converted (hermans2011: pictures labelled by the behaviour attempts):
    every trial's rows, sorted by sample_id, in; the table's rows and what the join did (kept in the table's
    metadata as ``joined`` and reported) out. It raises InputError (one line, exit 2, nothing written) for
    inputs that do not join. A module-level function."""

    def fingerprint(self) -> str:
        """sha256 of the protocol, converter version and parameters."""
        text = json.dumps([self.protocol, self.version, self.params], sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class Failure:
    """A trial (or a whole input) that was not converted, and why."""

    source: str
    reason: str


@dataclass
class ConversionSummary:
    """What a conversion did. ``str()`` is the report the CLI prints."""

    out: Path
    converted: int = 0
    cached: int = 0
    failures: list[Failure] = field(default_factory=list)
    damaged: list[Failure] = field(default_factory=list)
    """Inputs the reader could not read whole (their sound trials are still in the table)."""
    seconds: float = 0.0
    allow_failures: bool = False
    samples: int | None = None
    """Rows written (a trial may give several: hermans2011); None: one a trial converted or cached."""
    joined: dict[str, Any] = field(default_factory=dict)
    """What the converter's ``finalise`` join did (empty without one)."""

    @property
    def ok(self) -> bool:
        """True when every trial converted from undamaged inputs."""
        return not self.failures and not self.damaged

    @property
    def exit_code(self) -> int:
        """0 when every trial converted from undamaged inputs, or failures were allowed; else 1."""
        return 0 if self.ok or self.allow_failures else 1

    @property
    def rows(self) -> int:
        """Rows in the written table."""
        return self.converted + self.cached if self.samples is None else self.samples

    def __str__(self) -> str:
        rate = self.converted / self.seconds if self.seconds > 0 else 0.0
        lines = [f"wrote {self.rows} rows to {self.out} ({self.converted} converted at {rate:.2f} trials/s, "
                 f"{self.cached} from cache); {len(self.failures)} failed"]
        lines += [f"  failed: {failure.source}: {failure.reason}" for failure in self.failures]
        lines += [f"  damaged: {damage.source}: {damage.reason}" for damage in self.damaged]
        lines += [f"  joined: {key}: {value}" for key, value in self.joined.items()]
        return "\n".join(lines)


@dataclass(frozen=True)
class _Input:
    """One bag file, named for the report and for provenance relative to the argument it came from."""

    path: Path
    name: str


@dataclass(frozen=True)
class _Plan:
    """An input's sha256 and trials, or why it cannot be read; and what the reader lost in it."""

    source: _Input
    digest: str = ""
    windows: tuple[TrialWindow, ...] = ()
    error: str | None = None
    damage: str | None = None
    topics: str | None = None
    """Why the bag's topics cannot serve the converter (wrong types, missing topics): each trial fails so."""


@dataclass(frozen=True)
class _Converted:
    """A trial task's result: its row, or why there is none; and what the reader lost, if anything."""

    row: dict[str, Any] | list[dict[str, Any]] | None
    reason: str | None = None
    damage: str | None = None


@dataclass(frozen=True)
class _Task:
    """One trial to convert in a worker."""

    converter: Converter
    source: _Input
    window: TrialWindow
    topic_map: str | None


def run(converter: Converter, inputs: Iterable[Path], out: Path, *, topic_map: Path | None = None,
        workers: int = 1, executor: str = "local", address: str | None = None,
        allow_failures: bool = False, force: bool = False) -> ConversionSummary:
    """Convert the trials of ``inputs`` into the table ``out`` (see the module docstring).

    One run at a time converts into ``out`` (it holds ``<table>.lock`` beside it; a second is refused). An
    existing table at ``out`` made from other inputs (protocol, topic map, or the sources' names and
    sha256) is refused unless ``force``; a rerun on the same inputs replaces it, converting only what its
    row cache lacks.
    """
    started = time.perf_counter()
    out = Path(out)
    _check_request(out, workers, executor, address)
    map_text = _topic_map_text(topic_map)
    found, failures = discover(inputs, converter.auxiliary)
    map_arg = str(topic_map) if topic_map is not None else None
    collector = _Collector(RowCache(out, converter, map_text), failures)
    out.parent.mkdir(parents=True, exist_ok=True)
    with sigterm_as_interrupt(), exclusive(out.with_name(out.name + LOCK_SUFFIX), f"table {out}"), \
            make_executor(executor, workers=workers, address=address, native_threads=NATIVE_THREADS) as pool:
        plans = [outcome.value if outcome.ok else _Plan(found[outcome.index], error=outcome.error)
                 for outcome in pool.imap_unordered(_plan_input, [(s, map_arg, converter) for s in found])]
        digests = {plan.source.name: plan.digest for plan in plans if plan.error is None}
        if not force:
            _refuse_other_table(out, converter.protocol, digests, map_text)
        tasks = [(_Task(converter, source, window, map_arg), key, label)
                 for source, window, key, label in collector.schedule(plans)]
        with progress(len(tasks), f"convert {converter.protocol}") as bar:  # after planning: a refusal is quiet
            for outcome in pool.imap_unordered(_convert_task, [task for task, _, _ in tasks]):
                task, key, label = tasks[outcome.index]
                collector.converted(task.source, key, label,
                                    outcome.value if outcome.ok else _Converted(None, str(outcome.error)))
                bar.update()
        summary = collector.summary(out, allow_failures)
        if not collector.kept:
            first = summary.failures[0] if summary.failures else Failure("inputs", "no trials found")
            raise ConversionFailed(f"no trial converted ({len(summary.failures)} failed); "
                                   f"{first.source}: {first.reason}")
        rows = [collector.kept[sample_id][1] for sample_id in sorted(collector.kept)]
        if converter.finalise is not None:
            rows, summary.joined = converter.finalise(rows)
            summary.samples = len(rows)
        meta = {"converter": {"protocol": converter.protocol, "version": converter.version,
                              "params": converter.params},
                "topic_map": map_text or None, "sources": dict(sorted(collector.digests.items()))}
        extra = {"failures": [{"source": f.source, "reason": f.reason} for f in summary.failures],
                 "damaged": [{"source": d.source, "reason": d.reason} for d in summary.damaged]}
        write_table(rows, out, converter.schema, provenance=provenance.collect(meta),
                    extra_metadata=extra | ({"joined": summary.joined} if converter.finalise is not None else {}))
    summary.seconds = time.perf_counter() - started
    return summary


def _check_request(out: Path, workers: int, executor: str, address: str | None) -> None:
    """Refuse, before any work, what the run could not do right."""
    if out.suffix.lower() != ".parquet":
        raise InputError(f"--out names the Parquet table to write and must end in .parquet, got {out}")
    if out.is_dir():
        raise InputError(f"--out {out} is a directory; name the table file to write")
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if address is not None and executor != "ray":
        raise InputError("--address names a Ray cluster; it needs --executor ray")


def _refuse_other_table(out: Path, protocol: str, digests: dict[str, str], map_text: str) -> None:
    """Raise InputError when ``out`` holds something other than a table converted from these inputs."""
    if not out.exists():
        return
    try:
        meta = read_table(out).schema_meta
        made = meta["provenance"]
        theirs = (meta["protocol"], made["topic_map"] or "", made["sources"])
    except (InputError, KeyError, TypeError):
        raise InputError(f"{out} exists and is not a table converted by afford; pass --force to replace it, "
                         "or choose another --out") from None
    if theirs == (protocol, map_text, digests):
        return
    if theirs[0] != protocol:
        differs = f"protocol {theirs[0]}"
    elif theirs[1] != map_text:
        differs = "another topic map"
    else:
        sources = theirs[2] if isinstance(theirs[2], dict) else {}
        changed = sum(1 for name in digests if name in sources and sources[name] != digests[name])
        differs = (f"{len(digests.keys() - sources.keys())} inputs added, {len(sources.keys() - digests.keys())} "
                   f"missing, {changed} changed")
    raise InputError(f"{out} holds a table made from other inputs ({differs}); pass --force to replace it, "
                     "or choose another --out")


class _Collector:
    """The rows, failures, damaged inputs and source digests of one run, as plans and results come in."""

    def __init__(self, cache: RowCache, failures: list[Failure]) -> None:
        self.cache = cache
        self.failures = failures
        self.kept: dict[str, tuple[str, dict[str, Any]]] = {}
        self.digests: dict[str, str] = {}
        self.damaged: dict[str, str] = {}
        self.counts = {"converted": 0, "cached": 0}

    def schedule(self, plans: list[_Plan]) -> list[tuple[_Input, TrialWindow, str, str]]:
        """(source, window, cache key, label) of the trials to convert; cached rows are taken now."""
        pending = []
        for plan in sorted(plans, key=lambda p: p.source.name):
            if plan.error is not None:
                self.failures.append(Failure(plan.source.name, plan.error))
                continue
            self.digests[plan.source.name] = plan.digest
            if plan.damage:
                self.damaged[plan.source.name] = plan.damage
            for window in plan.windows:
                label = _label(plan.source, window, len(plan.windows))
                key = self.cache.key(plan.digest, window)
                if not window.complete:
                    self.failures.append(Failure(label, "the recording ends before the trial's trial_end event "
                                                        "(truncated or unfinished)"))
                elif plan.topics is not None:
                    self.failures.append(Failure(label, plan.topics))
                elif (row := self.cache.get(key)) is not None:
                    self.counts["cached"] += self._keep(label, row)
                else:
                    pending.append((plan.source, window, key, label))
        return pending

    def converted(self, source: _Input, key: str, label: str, result: _Converted) -> None:
        """Take one trial task's result."""
        if result.damage:
            self.damaged[source.name] = result.damage
        if result.row is None:
            self.failures.append(Failure(label, result.reason or "unknown error"))
            return
        if not result.damage:  # a row read from a damaged file is converted again next time
            self.cache.put(key, result.row)
        self.counts["converted"] += self._keep(label, result.row)

    def summary(self, out: Path, allow_failures: bool) -> ConversionSummary:
        """What the run did so far."""
        return ConversionSummary(out=out, converted=self.counts["converted"], cached=self.counts["cached"],
                                 failures=sorted(self.failures, key=lambda f: f.source),
                                 damaged=[Failure(s, r) for s, r in sorted(self.damaged.items())],
                                 allow_failures=allow_failures,
                                 samples=len(self.kept))

    def _keep(self, label: str, row: dict[str, Any] | list[dict[str, Any]]) -> int:
        """Add ``row`` (1), or each of a trial's rows, unless its sample_id is taken: then the later trial fails
        as a duplicate (0)."""
        rows = row if isinstance(row, list) else [row]
        if taken := [r["sample_id"] for r in rows if r["sample_id"] in self.kept]:
            self.failures.append(Failure(label, f"duplicate of {self.kept[taken[0]][0]} (sample_id {taken[0]})"))
            return 0
        self.kept |= {r["sample_id"]: (label, r) for r in rows}
        return 1


def discover(inputs: Iterable[Path], auxiliary: tuple[str, ...] = ()) -> tuple[list[_Input], list[Failure]]:
    """The bags among ``inputs`` (sorted within each directory, those named in ``auxiliary`` left out, also
    when given by name: the converter reads them beside the trials) and the unfinished ``*.part`` recordings.

    A directory with ``metadata.yaml`` is one rosbag2 bag; any other directory is a session whose bag
    files and rosbag2 subdirectories are taken. A path that does not exist, a directory without any
    recording, or inputs that are all auxiliary bags raise InputError.
    """
    found: list[_Input] = []
    failures: list[Failure] = []
    skipped: list[Path] = []
    for given in inputs:
        path = Path(given)
        if not path.exists():
            raise InputError(f"{path} does not exist")
        if path.is_file() or (path / "metadata.yaml").is_file():
            if path.name in auxiliary:
                skipped.append(path)
            else:
                found.append(_Input(path, path.name))
            continue
        before = len(found) + len(failures)
        for member in sorted(m for m in path.iterdir() if m.name not in auxiliary):
            name = f"{path.name}/{member.name}"
            if (member.is_file() and member.suffix in BAG_SUFFIXES) or (member / "metadata.yaml").is_file():
                found.append(_Input(member, name))
            elif member.is_file() and member.name.endswith(PART_SUFFIX):
                failures.append(Failure(name, "unfinished recording (a crash interrupted it); "
                                              "salvage it with `afford recover`"))
        if len(found) + len(failures) == before:
            raise InputError(f"{path} holds no recordings or bags ({', '.join(BAG_SUFFIXES)} files or "
                             "rosbag2 directories)")
    if skipped and not found and not failures:
        raise InputError(f"{skipped[0]} holds no trials (it is read beside them, as {skipped[0].name}); "
                         "give the trials or their session directory")
    return found, failures


def trial_windows(bag: Bag) -> list[TrialWindow]:
    """The trials of a bag from its ``/afford/trial`` events; the whole bag when it has none."""
    if TRIAL_TOPIC not in bag.topics:
        return [TrialWindow(0, None, None)]
    windows: list[TrialWindow] = []
    start: tuple[int, int] | None = None
    for _, log_time, event in bag.messages([TRIAL_TOPIC]):
        if event.phase == "trial_start":
            if start is not None:
                windows.append(TrialWindow(len(windows), start[0], log_time, start[1], complete=False))
            start = (log_time, int(event.trial_index))
        elif event.phase == "trial_end" and start is not None:
            windows.append(TrialWindow(len(windows), start[0], log_time + 1, start[1]))
            start = None
    if start is not None:
        windows.append(TrialWindow(len(windows), start[0], None, start[1], complete=False))
    return windows or [TrialWindow(0, None, None)]


class RowCache:
    """Converted rows as JSON files in ``<table>.cache/`` beside the table (floats round-trip exactly; bytes
    values, such as hermans2011's pictures, as ``{"$base64": ...}``)."""

    def __init__(self, out: Path, converter: Converter, topic_map_text: str) -> None:
        self.directory = out.parent / f"{out.name}.cache"
        self._salt = f"{converter.fingerprint()}:{hashlib.sha256(topic_map_text.encode()).hexdigest()}"

    def key(self, digest: str, window: TrialWindow) -> str:
        """The cache key of one trial of a file."""
        return hashlib.sha256(f"{self._salt}:{digest}:{window.ordinal}".encode()).hexdigest()

    def get(self, key: str) -> dict[str, Any] | list[dict[str, Any]] | None:
        """The cached row (or a trial's rows), or None (also for an unreadable entry, which is then converted
        again)."""
        try:
            return json.loads((self.directory / f"{key}.json").read_text(encoding="utf-8"),
                              object_hook=_from_json)["row"]
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def put(self, key: str, row: dict[str, Any] | list[dict[str, Any]]) -> None:
        """Store a row, or a trial's rows (atomically)."""
        data = json.dumps({"row": row}, sort_keys=True, default=_to_json).encode()
        provenance.write_atomic(self.directory / f"{key}.json", data)


def _to_json(value: Any) -> dict[str, str]:
    if isinstance(value, bytes):
        return {"$base64": base64.b64encode(value).decode("ascii")}
    raise TypeError(f"a row value of type {type(value).__name__} cannot be cached")


def _from_json(value: dict[str, Any]) -> Any:
    return base64.b64decode(value["$base64"]) if value.keys() == {"$base64"} else value


def _topic_map_text(topic_map: Path | None) -> str:
    if topic_map is None:
        return ""
    load_topic_map(topic_map)  # a bad map is one error line before any work starts
    return Path(topic_map).read_text(encoding="utf-8")


def _label(source: _Input, window: TrialWindow, trials: int) -> str:
    """How a trial is named in reports: its file, with the trial's index when the file holds several."""
    if trials == 1:
        return source.name
    index = window.trial_index if window.trial_index is not None else window.ordinal
    return f"{source.name}#trial{index}"


def _plan_input(item: tuple[_Input, str | None, Converter]) -> _Plan:
    """Executor task: hash one input, list its trials and check its topics against the converter's."""
    source, topic_map, converter = item
    try:
        digest = provenance.sha256_file(source.path) if source.path.is_file() else _directory_digest(source.path)
        with open_bag(source.path, topic_map) as bag:
            windows = tuple(trial_windows(bag))
            return _Plan(source, digest, windows, damage=_damage(bag), topics=_topic_problem(bag, converter))
    except (InputError, OSError) as error:
        return _Plan(source, error=str(error))


def _directory_digest(path: Path) -> str:
    digest = hashlib.sha256()
    for member in sorted(p for p in path.rglob("*") if p.is_file()):
        digest.update(f"{member.relative_to(path)}:{provenance.sha256_file(member)}\n".encode())
    return digest.hexdigest()


def _topic_problem(bag: Bag, converter: Converter) -> str | None:
    """Why ``bag``'s topics cannot serve ``converter`` (types first, then missing topics), or None."""
    if wrong := type_errors(bag.topics, converter.topic_types):
        return f"{'; '.join(wrong)} (check the types of the topics --topic-map renames)"
    required = converter.required_topics if converter.requires is None else converter.requires(bag)
    if missing := [t for t in required if t not in bag.topics]:
        return (f"missing required topic{'s' * (len(missing) > 1)} {', '.join(missing)} "
                f"(has {', '.join(sorted(bag.topics)) or 'none'}; map other names with --topic-map)")
    return None


def _convert_task(task: _Task) -> _Converted:
    """Executor task: one trial's row, or the reason it could not be converted (its topics were checked when
    its input was planned)."""
    converter = task.converter
    try:
        with open_bag(task.source.path, task.topic_map) as bag:
            try:
                row = converter.convert_trial(bag, task.window)
                if lost := bag.losses(converter.required_topics, task.window.start_ns, task.window.end_ns):
                    raise TrialError(f"required topics lost messages to damage: {'; '.join(lost)}")
                return _Converted(row, damage=_damage(bag))
            except (TrialError, InputError) as error:
                return _Converted(None, str(error), damage=_damage(bag))
    except (InputError, OSError) as error:
        return _Converted(None, str(error))


def _damage(bag: Bag) -> str | None:
    """What the reader skipped in ``bag`` so far, or None."""
    report = bag.report
    if report.complete:
        return None
    return report.reason or f"{report.skipped_chunks} damaged chunks skipped"
