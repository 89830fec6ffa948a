"""Published datasets: ``<root>/<protocol>/<version>/{features.parquet, splits/*.json, DATACARD.md}``.

A published version never changes: ``publish`` refuses to replace one with different contents. The root is
the ``datasets/`` directory of the source checkout, or ``$AFFORD_DATASETS``, or an explicit ``root``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import afford_data
from afford_data import registry
from afford_data.errors import AffordError, InputError, ValidationFailed
from afford_data.provenance import sha256_file
from afford_data.schemas import IDENTITY_COLUMNS, SCHEMAS
from afford_data.splits import Split, load_split, save_split, split_problems
from afford_data.tables import FeatureTable, class_balance, read_table, validate_table

TABLE_FILE = "features.parquet"
CARD_FILE = "DATACARD.md"
SPLITS_DIR = "splits"
ENV_ROOT = "AFFORD_DATASETS"
_VERSION = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")

PathLike = str | os.PathLike[str]


def default_root() -> Path:
    """``$AFFORD_DATASETS`` if set, else the ``datasets/`` directory beside the installed package."""
    if os.environ.get(ENV_ROOT):
        return Path(os.environ[ENV_ROOT])
    return Path(afford_data.__file__).resolve().parent.parent / "datasets"


def load(protocol: str, split: str, version: str = "v1", root: PathLike | None = None) -> tuple[FeatureTable, Split]:
    """The published table of ``protocol``/``version`` and its split ``split``, checked against each other.

    InputError (one line) names what is published when the version or split does not exist.
    """
    registry.get(protocol)
    base = Path(root) if root is not None else default_root()
    directory = base / protocol / version
    if not (directory / TABLE_FILE).is_file():
        published = ", ".join(versions(protocol, base)) or "none"
        raise InputError(f"no published dataset {protocol} {version} under {base}; published versions: {published}")
    split_path = directory / SPLITS_DIR / f"{split}.json"
    if not split_path.is_file():
        names = ", ".join(sorted(p.stem for p in (directory / SPLITS_DIR).glob("*.json"))) or "none"
        raise InputError(f"{protocol} {version} has no split {split!r}; splits: {names}")
    table = read_table(directory / TABLE_FILE)
    return table, load_split(split_path, table)


def versions(protocol: str, root: PathLike | None = None) -> list[str]:
    """The published versions of ``protocol`` under ``root``, sorted."""
    base = (Path(root) if root is not None else default_root()) / protocol
    return sorted(p.parent.name for p in base.glob(f"*/{TABLE_FILE}")) if base.is_dir() else []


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
    table) and any other key as a note. Publishing again with identical contents is a no-op; different
    contents are refused. Returns the version directory.
    """
    registry.get(protocol)
    if not _VERSION.fullmatch(version):
        raise AffordError(f"version {version!r} must match {_VERSION.pattern}")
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
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{version}.", suffix=".tmp", dir=target.parent))
    try:
        shutil.copyfile(table_path, staging / TABLE_FILE)
        split_hashes = {split.name: save_split(split, staging / SPLITS_DIR / f"{split.name}.json")
                        for split in splits}
        card = data_card(table, version, split_hashes, splits, card_extra or {})
        (staging / CARD_FILE).write_text(card, encoding="utf-8")
        if target.exists():
            if _contents(target) != _contents(staging):
                raise AffordError(
                    f"{target} is already published with other contents; a published version never "
                    "changes: publish under a new version"
                )
            return target
        staging.chmod(0o755)
        os.rename(staging, target)
        return target
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def data_card(table: FeatureTable, version: str, split_hashes: Mapping[str, str], splits: Sequence[Split],
              card_extra: Mapping[str, Any]) -> str:
    """The Markdown data card: files and hashes, columns with units, class balance, splits, provenance,
    the producing commands and notes."""
    protocol = registry.get(table.protocol)
    schema = SCHEMAS.get(table.protocol)
    descriptions = schema.descriptions if schema else {}
    lines = [
        f"# {protocol.id} {version}", "",
        f"{protocol.summary[:1].upper()}{protocol.summary[1:]}. Paper: `{protocol.paper}`.", "",
        f"{len(table)} rows, one per trial; {table.table.num_columns} columns.", "",
        "## Files", "", "| file | sha256 |", "|---|---|", f"| `{TABLE_FILE}` | `{table.sha256}` |",
    ]
    lines += [f"| `{SPLITS_DIR}/{name}.json` | `{digest}` |" for name, digest in split_hashes.items()]
    lines += ["", "## Columns", "", "| column | role | type | unit | description |", "|---|---|---|---|---|"]
    roles = {**dict.fromkeys(IDENTITY_COLUMNS, "identity"), **dict.fromkeys(table.factors, "factor"),
             **dict.fromkeys(table.labels, "label")}
    roles |= {column: f"view `{view}`" for view, columns in table.views.items() for column in columns}
    for field in table.table.schema:
        cells = (roles.get(field.name, ""), str(field.type), table.units.get(field.name, ""),
                 descriptions.get(field.name, ""))
        lines.append(f"| `{field.name}` | " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines += ["", "## Class balance", ""]
    for label, counts in class_balance(table).items():
        total = sum(counts.values())
        lines += [f"`{label}`:", "", "| value | count | fraction |", "|---|---|---|"]
        lines += [f"| {value} | {count} | {count / total:.3f} |" for value, count in counts.items()]
        lines.append("")
    lines += ["## Splits", "", "| split | generator | params | seed | folds | train | test |",
              "|---|---|---|---|---|---|---|"]
    for split in splits:
        params = json.dumps(split.params, sort_keys=True, ensure_ascii=False)
        seed = "–" if split.seed is None else split.seed
        lines.append(f"| `{split.name}` | {split.generator} | `{params}` | {seed} | {len(split.folds)} | "
                     f"{_span(len(f.train) for f in split.folds)} | {_span(len(f.test) for f in split.folds)} |")
    lines += ["", "## Provenance", "", "```json", json.dumps(table.provenance, indent=2, sort_keys=True,
                                                           ensure_ascii=False), "```"]
    commands = card_extra.get("commands", [])
    commands = [commands] if isinstance(commands, str) else list(commands)
    if commands:
        lines += ["", "## Producing commands", "", "```sh", *commands, "```"]
    notes = {key: value for key, value in card_extra.items() if key != "commands"}
    if notes:
        lines += ["", "## Notes", ""]
        lines += [f"- **{key}**: {value if isinstance(value, str) else json.dumps(value, sort_keys=True)}"
                  for key, value in notes.items()]
    return "\n".join(lines) + "\n"


def _span(sizes: Any) -> str:
    sizes = list(sizes)
    low, high = min(sizes), max(sizes)
    return str(low) if low == high else f"{low}–{high}"


def _contents(directory: Path) -> dict[str, str]:
    """Relative path → sha256 of every file under ``directory``."""
    return {str(p.relative_to(directory)): sha256_file(p) for p in sorted(directory.rglob("*")) if p.is_file()}
