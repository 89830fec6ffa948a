"""The data card of a published dataset: ``README.md`` with Hugging Face YAML front matter.

The front matter makes the version directory a Hugging Face dataset folder (``configs`` naming the data
files, ``dataset_info`` with the features and split sizes, licence, task categories, tags, size
category) and holds, under the ``afford`` key, the sha256 of every other file of the version, which
``datasets.verify_published`` checks. The Markdown body is for people: loading, files, columns with
units, class balance, splits and their Hugging Face configs, statistics, provenance, the producing
commands and the paper's full citation.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import yaml

from afford_data import columns, registry
from afford_data.errors import InputError
from afford_data.schemas import IDENTITY_COLUMNS, SCHEMAS
from afford_data.tables import FeatureTable, class_balance

CARD_FILE = "README.md"
FORMAT = "afford-dataset/1"
LICENSE = "apache-2.0"  # the project's licence (pyproject.toml); the data are produced by its code
TAGS = ("affordances", "robotics", "simulation", "sapien", "mcap")
TASKS: dict[str, list[str]] = {"ridge2009": ["robotics", "tabular-classification"],
                               "mar2015": ["robotics", "tabular-classification"]}
CITATIONS: dict[str, str] = {
    "ridge2009": "Barry Ridge, Danijel Skočaj and Aleš Leonardis. \"Unsupervised Learning of Basic Object "
                 "Affordances from Object Properties.\" In *Proceedings of the Computer Vision Winter Workshop "
                 "(CVWW 2009)*, Eibiswald, Austria, 2009. No DOI.",
    "mar2015": "Tanis Mar, Vadim Tikhanoff, Giorgio Metta and Lorenzo Natale. \"Self-supervised learning of "
               "grasp dependent tool affordances on the iCub Humanoid robot.\" In *2015 IEEE International "
               "Conference on Robotics and Automation (ICRA)*, Seattle, WA, USA, 2015, pp. 3200–3206. "
               "DOI: [10.1109/ICRA.2015.7139640](https://doi.org/10.1109/ICRA.2015.7139640).",
    "ridge2013": "Barry Ridge and Aleš Ude. \"Action-Grounded Push Affordance Bootstrapping of Unknown "
                 "Objects.\" In *2013 IEEE/RSJ International Conference on Intelligent Robots and Systems "
                 "(IROS)*, Tokyo, Japan, 2013.",
    "hermans2011": "Tucker Hermans, James M. Rehg and Aaron Bobick. \"Affordance Prediction via Learned "
                   "Object Attributes.\" In *IEEE International Conference on Robotics and Automation (ICRA "
                   "2011), Workshop on Semantic Perception, Mapping and Exploration*, Shanghai, China, 2011.",
}
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's: 40× faster on a 23-config card
_HF_DTYPES = {pa.string(): "string", pa.large_string(): "large_string", pa.bool_(): "bool",
              pa.binary(): "binary", pa.large_binary(): "large_binary",  # e.g. hermans2011's image_jpeg
              pa.float32(): "float32", pa.float64(): "float64", **{t: str(t) for t in (
                  pa.int8(), pa.int16(), pa.int32(), pa.int64(), pa.uint8(), pa.uint16(), pa.uint32(),
                  pa.uint64())}}


@dataclass(frozen=True)
class HFConfig:
    """One Hugging Face config: its name, each HF split's data files (paths relative to the version),
    and each split's row count and Arrow size in bytes."""

    name: str
    data_files: dict[str, list[str]]
    num_examples: dict[str, int]
    num_bytes: dict[str, int]
    fold: str = ""  # the afford fold it exports ("" for the whole table)


def front_matter(table: FeatureTable, configs: Sequence[HFConfig], files: Mapping[str, str],
                 card_extra: Mapping[str, Any]) -> dict[str, Any]:
    """The YAML front matter as a dict (see the module docstring)."""
    features = [{"name": f.name, "dtype": hf_dtype(f.type)} for f in table.table.schema]
    return {
        "pretty_name": f"{table.protocol} affordance trials",
        "license": LICENSE,
        "task_categories": TASKS.get(table.protocol, ["robotics"]),
        "tags": [*TAGS, table.protocol],
        "size_categories": [size_category(len(table))],
        "configs": [{"config_name": c.name, **({"default": True} if i == 0 else {}),
                     "data_files": [{"split": s, "path": p if len(p) > 1 else p[0]} for s, p in c.data_files.items()]}
                    for i, c in enumerate(configs)],
        "dataset_info": [{"config_name": c.name, "features": features,
                          "splits": [{"name": s, "num_bytes": c.num_bytes[s], "num_examples": n}
                                     for s, n in c.num_examples.items()]}
                         for c in configs],
        "afford": {"format": FORMAT, "protocol": table.protocol, "files": dict(files),
                   "commands": _commands(card_extra),
                   "notes": {k: v for k, v in card_extra.items() if k != "commands"}},
    }


def render(meta: dict[str, Any], body: str) -> str:
    """The card's text: ``---``, the YAML, ``---``, the Markdown body."""
    text = yaml.safe_dump(meta, sort_keys=False, allow_unicode=True, width=120, default_flow_style=False)
    return f"---\n{text}---\n\n{body}"


def read_front_matter(path: Path) -> dict[str, Any]:
    """The YAML front matter of the card at ``path``; InputError (one line) when missing or malformed."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(f"{path}: cannot read the data card ({error.strerror or error})") from None
    if not text.startswith("---\n") or "\n---\n" not in text[3:]:
        raise InputError(f"{path}: no YAML front matter")
    try:
        meta = yaml.load(text[4:text.index("\n---\n", 3)], Loader=_SAFE_LOADER)
    except yaml.YAMLError as error:
        raise InputError(f"{path}: malformed YAML front matter ({' '.join(str(error).split())})") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("afford"), dict):
        raise InputError(f"{path}: the front matter has no afford section")
    return meta


def body(table: FeatureTable, version: str, files: Mapping[str, str], splits: Sequence[Any],
         configs: Sequence[HFConfig], card_extra: Mapping[str, Any], refresh_command: str) -> str:
    """The Markdown body of the card."""
    protocol = registry.get(table.protocol)
    path = f"datasets/{table.protocol}/{version}"
    lines = [
        f"# {protocol.id} {version}", "",
        f"{protocol.summary[:1].upper()}{protocol.summary[1:]}; simulated in SAPIEN, rebuilding the study of:", "",
        f"> {CITATIONS.get(protocol.id, protocol.id)}", "",
        f"{len(table)} rows, one per trial; {table.table.num_columns} columns.", "",
        "## Loading", "",
        "```python",
        "from datasets import load_dataset  # Hugging Face",
        f'whole = load_dataset("{path}")["train"]  # every row',
    ]
    if len(configs) > 1:
        lines.append(f'fold = load_dataset("{path}", "{configs[1].name}")  # fold["train"], fold["test"]')
    if splits:
        lines += ["", "from afford_data import datasets  # this toolkit: the table and a split, their sha256s checked",
                  f'table, split = datasets.load("{table.protocol}", "{splits[0].name}", version="{version}")']
    lines += [
        "```", "",
        "The table is plain Parquet (pandas, polars, DuckDB read `features.parquet`); each column's unit and "
        "description are in the card below and in each Arrow field's metadata (keys `unit` and `description`) "
        "of the `data/` parts, e.g. `pyarrow.parquet.read_schema(part).field(name).metadata` (Hugging Face "
        "`datasets` casts to its own features on loading, which drops field metadata). "
        + ("`features.parquet` carries them there too." if any(columns.field_metadata(f) for f in table.table.schema)
           else "This `features.parquet` predates field metadata: its own units are in its `afford` schema "
                "metadata only."), "",
        "## Files", "", "| file | sha256 |", "|---|---|",
        *(f"| `{name}` | `{digest}` |" for name, digest in files.items()), "",
        "`splits/*.json` are the split manifests (`afford-split/1`: each fold's train and test sample_ids). "
        "`stats.json` holds each numeric column's count, mean, std, min, max and q01/q10/q50/q90/q99 over the "
        "whole table, as LeRobot's `stats.json` does; `stats/<split>.json` the count, mean, std, min and max of "
        "each fold's training rows, per feature view as vectors in the view's column order (`columns`), what "
        "the learners normalise with "
        "(`range`: min and max; `zscore`: mean and population std). `data/<split>/part-*.parquet` hold the "
        "rows of `features.parquet` again, partitioned so that each fold's train and test sets are unions of "
        "parts: the Hugging Face configs below read them. `afford doctor` and `datasets.load` check every "
        "sha256 listed here (the YAML front matter holds the same list).", "",
        "## Columns", "", "| column | role | type | unit | description |", "|---|---|---|---|---|",
    ]
    schema = SCHEMAS.get(table.protocol)
    units = {**table.units, **(schema.units if schema else {})}
    described = columns.descriptions(schema) if schema else dict(columns.IDENTITY_DESCRIPTIONS)
    roles = {**dict.fromkeys(IDENTITY_COLUMNS, "identity"), **dict.fromkeys(table.factors, "factor"),
             **dict.fromkeys(table.labels, "label")}
    roles |= {column: f"view `{view}`" for view, cols in table.views.items() for column in cols}
    for field in table.table.schema:
        cells = (roles.get(field.name, ""), str(field.type), units.get(field.name, ""), described.get(field.name, ""))
        lines.append(f"| `{field.name}` | " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    stale = {name: unit for name, unit in table.units.items() if units.get(name) != unit}
    if stale:
        lines += ["", "Units follow one convention (SI; `px` for image lengths, `px²` for image areas, `1` for "
                  "ratios and counts). The table's own metadata predates it and says "
                  + ", ".join(f"`{unit}` for `{name}`" for name, unit in stale.items())
                  + "; the table is kept byte for byte so that its sha256 (and the splits made for it) stay valid. "
                  "This card and the `data/` parts' field metadata give the convention's units."]
    lines += ["", "## Class balance", ""]
    for label, counts in class_balance(table).items():
        total = sum(counts.values())
        lines += [f"`{label}`:", "", "| value | count | fraction |", "|---|---|---|"]
        lines += [f"| {value} | {count} | {count / total:.3f} |" for value, count in counts.items()]
        lines.append("")
    if not table.labels:
        lines += ["No label columns: the protocol discovers its categories from the effects.", ""]
    lines += ["## Splits", "", "| split | generator | params | seed | folds | train | test |",
              "|---|---|---|---|---|---|---|"]
    for split in splits:
        params = json.dumps(split.params, sort_keys=True, ensure_ascii=False)
        seed = "–" if split.seed is None else split.seed
        lines.append(f"| `{split.name}` | {split.generator} | `{params}` | {seed} | {len(split.folds)} | "
                     f"{_span(len(f.train) for f in split.folds)} | {_span(len(f.test) for f in split.folds)} |")
    lines += ["", "## Hugging Face configs", "",
              "`load_dataset(path)` gives the config `default`: the whole table as one `train` split. Each fold "
              "of each split is a config `<split>-fold-<k>` (k from 0, in the manifest's fold order, as "
              "`split.folds[k]` in this toolkit) with a `train` and a `test` split.", "",
              "| config | afford fold | train rows | test rows |", "|---|---|---|---|"]
    lines += [f"| `{c.name}` | `{c.fold}` | {c.num_examples.get('train', 0)} | {c.num_examples.get('test', 0)} |"
              for c in configs[1:]]
    lines += ["", "## Provenance", "", "```json",
              json.dumps(table.provenance, indent=2, sort_keys=True, ensure_ascii=False), "```"]
    commands = _commands(card_extra)
    if commands:
        lines += ["", "## Producing commands", "", "```sh", *commands, "```"]
    notes = {key: value for key, value in card_extra.items() if key != "commands"}
    if notes:
        lines += ["", "## Notes", ""]
        lines += [f"- **{key}**: {value if isinstance(value, str) else json.dumps(value, sort_keys=True)}"
                  for key, value in notes.items()]
    lines += ["", "## This card", "",
              "`README.md`, `stats.json`, `stats/` and `data/` are generated from `features.parquet` and "
              "`splits/` by `afford_data.datasets.publish`; for a version already published they are "
              f"regenerated, the table and manifests untouched, by `{refresh_command}`.",
              "", "## Citation", "", CITATIONS.get(protocol.id, protocol.id)]
    return "\n".join(lines) + "\n"


def hf_dtype(kind: pa.DataType) -> str:
    """The Hugging Face ``Value`` dtype of an Arrow type (the ones feature tables use)."""
    try:
        return _HF_DTYPES[kind]
    except KeyError:
        raise ValueError(f"no Hugging Face dtype for Arrow type {kind}") from None


def size_category(rows: int) -> str:
    """Hugging Face's ``size_categories`` value for ``rows`` rows."""
    bounds = [(1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K"), (1_000_000, "100K<n<1M")]
    return next((name for bound, name in bounds if rows < bound), "n>1M")


def _commands(card_extra: Mapping[str, Any]) -> list[str]:
    commands = card_extra.get("commands", [])
    return [commands] if isinstance(commands, str) else list(commands)


def _span(sizes: Any) -> str:
    sizes = list(sizes)
    low, high = min(sizes), max(sizes)
    return str(low) if low == high else f"{low}–{high}"
