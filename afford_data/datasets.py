"""Published datasets: ``<root>/<protocol>/<version>/``, each a Hugging Face dataset folder.

A version holds ``features.parquet`` (the table), ``splits/<name>.json`` (the split manifests), the data
card ``README.md`` (YAML front matter for Hugging Face and the sha256 of every other file), ``stats.json``
and ``stats/<split>.json`` (statistics of the table and of each fold's training rows) and
``data/<split>/part-*.parquet`` (the rows again, partitioned so that each fold is a Hugging Face config).
Its identity is the table and the manifests: ``publish`` refuses to replace them with other contents and
accepts an identical re-publish as a no-op; ``refresh`` regenerates everything else. Reading defaults to
the ``datasets/`` directory of the source checkout (or ``$AFFORD_DATASETS``); publishing defaults to
``out/datasets`` under the current directory, so writing into the checkout is an explicit choice.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import afford_data
from afford_data import columns, dataset_card, registry, stats
from afford_data.checks import Check
from afford_data.dataset_card import CARD_FILE, HFConfig
from afford_data.errors import AffordError, InputError, ValidationFailed
from afford_data.provenance import sha256_bytes, sha256_file, write_atomic
from afford_data.schemas import SCHEMAS
from afford_data.splits import _NAME as SPLIT_NAME
from afford_data.splits import Split, load_split, manifest_bytes, save_split, split_problems
from afford_data.tables import FeatureTable, read_table, validate_table

TABLE_FILE = "features.parquet"
SPLITS_DIR = "splits"
STATS_FILE = "stats.json"
FOLD_STATS_DIR = "stats"
DATA_DIR = "data"
LEGACY_CARD_FILE = "DATACARD.md"
ENV_ROOT = "AFFORD_DATASETS"
PUBLISH_ROOT = Path("out") / "datasets"
# Parts are plain Parquet for Hugging Face: no afford blob and no statistics (94 columns' footers would
# otherwise dominate a 20-row part), but the Arrow schema copy, the only place Parquet keeps field metadata
# (each column's unit and description). Fixed options, so bytes are reproducible.
_PART_WRITER_OPTIONS: dict[str, Any] = {
    "compression": "zstd", "compression_level": 3, "version": "2.6", "data_page_version": "1.0",
    "use_dictionary": False, "write_statistics": False, "store_schema": True,
}
MAX_PARTS = 64  # a split needing more parts (e.g. many shuffled repeats) gets no Hugging Face configs
_VERSION = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_DERIVED = (CARD_FILE, LEGACY_CARD_FILE, STATS_FILE, FOLD_STATS_DIR, DATA_DIR)

PathLike = str | os.PathLike[str]


def default_root() -> Path:
    """Where published datasets are read from: ``$AFFORD_DATASETS`` if set, else the ``datasets/``
    directory beside the installed package (the packaged datasets)."""
    if os.environ.get(ENV_ROOT):
        return Path(os.environ[ENV_ROOT])
    return Path(afford_data.__file__).resolve().parent.parent / "datasets"


def load(protocol: str, split: str, version: str = "v1", root: PathLike | None = None) -> tuple[FeatureTable, Split]:
    """The published table of ``protocol``/``version`` and its split ``split``, checked against each other
    and against the sha256s of the data card (``verify_published``).

    InputError (one line) names what is published when the version or split does not exist, and refuses
    names that are not plain file names (``../x``).
    """
    registry.get(protocol)
    check_name("version", version, _VERSION)
    check_name("split", split, SPLIT_NAME)
    base = Path(root) if root is not None else default_root()
    directory = base / protocol / version
    if not (directory / TABLE_FILE).is_file():
        published = ", ".join(versions(protocol, base)) or "none"
        raise InputError(f"no published dataset {protocol} {version} under {base}; published versions: {published}")
    split_path = directory / SPLITS_DIR / f"{split}.json"
    if not split_path.is_file():
        names = ", ".join(p.stem for p in manifests(directory)) or "none"
        raise InputError(f"{protocol} {version} has no split {split!r}; splits: {names}")
    verify_published(directory)
    table = read_table(directory / TABLE_FILE)
    return table, load_split(split_path, table)


def versions(protocol: str, root: PathLike | None = None) -> list[str]:
    """The published versions of ``protocol`` under ``root``, oldest first (``v2`` before ``v10``)."""
    base = (Path(root) if root is not None else default_root()) / protocol
    names = [p.parent.name for p in base.glob(f"*/{TABLE_FILE}")] if base.is_dir() else []
    return sorted(names, key=lambda name: [int(part) if part.isdigit() else part
                                           for part in re.split(r"(\d+)", name)])


def manifests(directory: PathLike) -> list[Path]:
    """The split manifests of the version at ``directory``, sorted by name."""
    return sorted((Path(directory) / SPLITS_DIR).glob("*.json"))


def check_name(kind: str, name: str, pattern: re.Pattern[str]) -> None:
    """InputError unless ``name`` is a plain file name matching ``pattern`` (no separators, no ``..``)."""
    if not isinstance(name, str) or not pattern.fullmatch(name):
        raise InputError(f"{kind} {name!r} must match {pattern.pattern}")


# --- checking a published version ----------------------------------------------------------------------


def card_hashes(directory: PathLike) -> dict[str, str]:
    """Relative path → sha256 of each file the data card of ``directory`` lists (``README.md``'s front
    matter; a card of the older layout, ``DATACARD.md``, lists the table and the manifests)."""
    directory = Path(directory)
    if (directory / CARD_FILE).is_file():
        files = dataset_card.read_front_matter(directory / CARD_FILE)["afford"].get("files")
        if not isinstance(files, dict) or not all(isinstance(v, str) for v in files.values()):
            raise InputError(f"{directory / CARD_FILE}: the afford section lists no files")
        return {str(name): digest for name, digest in files.items()}
    if (directory / LEGACY_CARD_FILE).is_file():
        text = (directory / LEGACY_CARD_FILE).read_text(encoding="utf-8")
        return dict(re.findall(r"^\| `([^`]+)` \| `([0-9a-f]{64})` \|$", text, flags=re.MULTILINE))
    raise InputError(f"{directory}: no data card ({CARD_FILE})")


def published_problems(directory: PathLike) -> list[str]:
    """What keeps ``directory`` from being the version its data card describes: a missing or unreadable
    card, a listed file missing or with another sha256, a manifest the card does not list. Empty when sound."""
    directory = Path(directory)
    try:
        listed = card_hashes(directory)
    except InputError as error:
        return [str(error)]
    problems = []
    if TABLE_FILE not in listed:
        problems.append(f"the data card lists no sha256 for {TABLE_FILE}")
    for name, digest in listed.items():
        path = directory / name
        if ".." in Path(name).parts or Path(name).is_absolute():
            problems.append(f"the data card lists {name!r}, outside the dataset")
        elif not path.is_file():
            problems.append(f"{name} is listed in the data card but missing")
        elif sha256_file(path) != digest:
            problems.append(f"{name} has sha256 {sha256_file(path)}, the data card says {digest} (edited?)")
    unlisted = [str(p.relative_to(directory)) for p in manifests(directory)
                if str(p.relative_to(directory)) not in listed]
    if unlisted:
        problems.append(f"split manifests not in the data card: {', '.join(unlisted)}")
    return problems


def verify_published(directory: PathLike) -> None:
    """Raise ValidationFailed (one line) unless every file of the published version at ``directory``
    (the table, each split manifest, the statistics and the Hugging Face data files) has the sha256
    its data card lists, and every manifest is listed.

    ``datasets.load`` and ``afford doctor`` call it; ``afford learn --dataset`` calls it before trusting
    a published split.
    """
    problems = published_problems(directory)
    if problems:
        raise ValidationFailed(f"{directory}: not the published version its data card describes: "
                               f"{'; '.join(problems)}")


def check_published(directory: PathLike) -> list[Check]:
    """``afford doctor``'s checks of a version's layout: the data card, every listed sha256, and the
    Hugging Face front matter (configs naming data files outside ``splits/``)."""
    directory = Path(directory)
    problems = published_problems(directory)
    checks = [Check("data card sha256s", not problems,
                    "; ".join(problems) or "the table, every manifest and every derived file match the data card")]
    if not (directory / CARD_FILE).is_file():
        legacy = (directory / LEGACY_CARD_FILE).is_file()
        detail = (f"{LEGACY_CARD_FILE} is the older layout; regenerate the card with "
                  f"{refresh_command(directory)}" if legacy else f"no {CARD_FILE}")
        return [*checks, Check("layout", False, detail)]
    try:
        meta = dataset_card.read_front_matter(directory / CARD_FILE)
    except InputError as error:
        return [*checks, Check("layout", False, str(error))]
    layout = _layout_problems(directory, meta)
    n_configs = len(meta.get("configs") or [])
    return [*checks, Check("layout", not layout, "; ".join(layout) or
                           f"Hugging Face card with {n_configs} configs; {STATS_FILE} and {FOLD_STATS_DIR}/ present")]


def _layout_problems(directory: Path, meta: dict[str, Any]) -> list[str]:
    problems = [f"front matter lacks {key}" for key in
                ("configs", "dataset_info", "license", "task_categories", "tags", "size_categories")
                if not meta.get(key)]
    paths = []
    for config in meta.get("configs") or []:
        for entry in config.get("data_files") or []:
            entry_paths = entry.get("path")
            paths += [entry_paths] if isinstance(entry_paths, str) else list(entry_paths or [])
    problems += [f"config data file {p} is not a Parquet file outside {SPLITS_DIR}/" for p in paths
                 if not str(p).endswith(".parquet") or str(p).startswith(f"{SPLITS_DIR}/")]
    problems += [f"config data file {p} is missing" for p in paths if not (directory / p).is_file()]
    if not (directory / STATS_FILE).is_file():
        problems.append(f"no {STATS_FILE}")
    problems += [f"no {FOLD_STATS_DIR}/{p.name}" for p in manifests(directory)
                 if not (directory / FOLD_STATS_DIR / p.name).is_file()]
    return problems


# --- publishing -----------------------------------------------------------------------------------------


def publish(
    table_path: PathLike,
    protocol: str,
    version: str,
    datasets_root: PathLike,
    splits: Sequence[Split],
    card_extra: Mapping[str, Any] | None = None,
) -> Path:
    """Publish the table at ``table_path`` with ``splits`` as ``<datasets_root>/<protocol>/<version>``.

    The table is copied byte for byte and checked against the protocol's schema; every split must refer
    to it. ``card_extra`` adds to the data card: ``commands`` (a list of command lines that produced the
    table) and any other key as a note. A version that exists with the same table and manifests is left
    as it is (an identical re-publish, whatever the commands); other contents are refused. Returns the
    version directory.
    """
    registry.get(protocol)
    check_name("version", version, _VERSION)
    table = read_table(table_path)
    if table.protocol != protocol:
        raise ValidationFailed(f"{table_path} is a {table.protocol} table, not {protocol}")
    if protocol in SCHEMAS:
        validate_table(table, SCHEMAS[protocol])
    names = [split.name for split in splits]
    if len(set(names)) != len(names):
        raise AffordError(f"split names repeat: {', '.join(names)}")
    for split in splits:
        problems = split_problems(split, table)
        if problems:
            raise ValidationFailed(f"split {split.name} does not fit {table_path}: {'; '.join(problems)}")

    target = Path(datasets_root) / protocol / version
    if target.exists():
        if _identity(target) != (table.sha256, {s.name: sha256_bytes(manifest_bytes(s)) for s in splits}):
            raise AffordError(f"{target} is already published with another table or other splits; a published "
                              "version never changes: publish under a new version")
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{version}.", suffix=".tmp", dir=target.parent))
    try:
        shutil.copyfile(table_path, staging / TABLE_FILE)
        for split in splits:
            save_split(split, staging / SPLITS_DIR / f"{split.name}.json")
        write_derived(staging, table, version, splits, card_extra or {}, _listing(staging))
        staging.chmod(0o755)
        os.rename(staging, target)
        return target
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def refresh(directory: PathLike, card_extra: Mapping[str, Any] | None = None) -> Path:
    """Regenerate the data card, statistics and Hugging Face data files of the published version at
    ``directory`` from its table and manifests, which stay byte for byte as they are (so their sha256s,
    and the splits' ``table_sha256``, stay valid). Migrates the older layout (``DATACARD.md``).

    The card's producing commands and notes are kept unless ``card_extra`` gives new ones. Refused
    (ValidationFailed) when the table or a manifest differs from what the existing card lists.
    """
    directory = Path(directory)
    verify_published(directory)
    table = read_table(directory / TABLE_FILE)
    splits = [load_split(path, table) for path in manifests(directory)]
    extra = dict(card_extra) if card_extra is not None else _card_extra(directory)
    staging = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", suffix=".tmp", dir=directory.parent))
    try:
        write_derived(staging, table, directory.name, splits, extra, _listing(directory))
        for name in _DERIVED:
            old = directory / name
            shutil.rmtree(old) if old.is_dir() else old.unlink(missing_ok=True)
        for path in staging.iterdir():
            os.rename(path, directory / path.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    verify_published(directory)
    return directory


def refresh_command(directory: PathLike) -> str:
    """The shell command that runs ``refresh`` on ``directory``."""
    return f".venv/bin/python -c 'from afford_data import datasets; datasets.refresh(\"{directory}\")'"


def write_derived(directory: Path, table: FeatureTable, version: str, splits: Sequence[Split],
                  card_extra: Mapping[str, Any], identity_files: Mapping[str, str]) -> None:
    """Write the statistics, the Hugging Face parts and the data card of ``table`` and ``splits`` into
    ``directory``; the card also lists ``identity_files`` (the table's and manifests' sha256s)."""
    splits = sorted(splits, key=lambda split: split.name)  # as ``manifests`` lists them, so refresh agrees
    write_atomic(directory / STATS_FILE, stats.stats_bytes(stats.table_stats(table)))
    configs = [HFConfig("default", {"train": [TABLE_FILE]}, {"train": len(table)}, {"train": table.table.nbytes})]
    for split in splits:
        write_atomic(directory / FOLD_STATS_DIR / f"{split.name}.json",
                     stats.stats_bytes(stats.training_stats(table, split.folds)))
        configs += _write_parts(directory, table, split)
    derived = {str(p.relative_to(directory)): sha256_file(p) for p in sorted(directory.rglob("*"))
               if p.is_file() and str(p.relative_to(directory)) not in identity_files}
    files = {**identity_files, **derived}
    meta = dataset_card.front_matter(table, configs, files, card_extra)
    text = dataset_card.body(table, version, files, splits, configs, card_extra,
                             refresh_command(f"datasets/{table.protocol}/{version}"))
    write_atomic(directory / CARD_FILE, dataset_card.render(meta, text).encode())


def _write_parts(directory: Path, table: FeatureTable, split: Split) -> list[HFConfig]:
    """Write ``split``'s rows as the fewest Parquet parts of which every fold's train and test sets are
    unions (a leave-one-group-out split: one part per group), and return one HFConfig per fold.

    Hugging Face configs cannot filter rows, only name files; parts store each row once per split.
    """
    role = np.zeros((len(table), len(split.folds)), dtype=np.int8)  # 0: not in the fold, 1: train, 2: test
    for k, fold in enumerate(split.folds):
        role[table.rows(fold.train), k] = 1
        role[table.rows(fold.test), k] = 2
    signatures, part_of_row = np.unique(role, axis=0, return_inverse=True)
    used = [i for i in range(len(signatures)) if signatures[i].any()]
    if len(used) > MAX_PARTS:
        return []
    used.sort(key=lambda i: int(np.flatnonzero(part_of_row == i)[0]))  # parts in sample_id order
    paths = []
    for number, i in enumerate(used):
        path = directory / DATA_DIR / split.name / f"part-{number:03d}.parquet"
        rows = np.flatnonzero(part_of_row == i)
        part = _part_schema(table.table.take(rows), table.protocol)
        sink = pa.BufferOutputStream()
        pq.write_table(part, sink, **_PART_WRITER_OPTIONS)
        write_atomic(path, sink.getvalue().to_pybytes())
        paths.append(str(path.relative_to(directory)))
    configs = []
    for k, fold in enumerate(split.folds):
        files = {side: [paths[n] for n, i in enumerate(used) if signatures[i][k] == code]
                 for side, code in (("train", 1), ("test", 2))}
        sizes = {side: len(ids) for side, ids in (("train", fold.train), ("test", fold.test))}
        nbytes = {side: table.table.take(table.rows(ids)).nbytes for side, ids in (("train", fold.train),
                                                                                    ("test", fold.test))}
        configs.append(HFConfig(f"{split.name}-fold-{k}", files, sizes, nbytes, fold.name))
    return configs


def _part_schema(rows: pa.Table, protocol: str) -> pa.Table:
    """``rows`` without the afford blob, each field with its unit and description from the protocol's
    current schema (not the table's own, which may predate the unit convention; a protocol without a
    schema keeps the table's)."""
    rows = rows.replace_schema_metadata(None)
    return columns.annotate(rows, SCHEMAS[protocol]) if protocol in SCHEMAS else rows


def _listing(directory: Path) -> dict[str, str]:
    """The table's and each manifest's sha256, by path relative to ``directory``, table first."""
    return {TABLE_FILE: sha256_file(directory / TABLE_FILE),
            **{f"{SPLITS_DIR}/{p.name}": sha256_file(p) for p in manifests(directory)}}


def _identity(directory: Path) -> tuple[str, dict[str, str]]:
    """What a published version is: its table's sha256 and each manifest's sha256, by split name."""
    table = directory / TABLE_FILE
    return (sha256_file(table) if table.is_file() else "",
            {path.stem: sha256_file(path) for path in manifests(directory)})


def card_commands(directory: PathLike) -> list[str]:
    """The commands that produced the published version ``directory``, as its data card lists them."""
    return list(_card_extra(Path(directory)).get("commands", []))


def _card_extra(directory: Path) -> dict[str, Any]:
    """The producing commands and notes of the existing data card (either layout)."""
    if (directory / CARD_FILE).is_file():
        section = dataset_card.read_front_matter(directory / CARD_FILE)["afford"]
        return {"commands": list(section.get("commands") or []), **dict(section.get("notes") or {})}
    text = (directory / LEGACY_CARD_FILE).read_text(encoding="utf-8")
    found = re.search(r"^## Producing commands\n\n```sh\n(.*?)\n```$", text, flags=re.MULTILINE | re.DOTALL)
    return {"commands": found.group(1).splitlines()} if found else {}
