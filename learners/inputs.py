"""What every learner reads: a feature table and its published splits, from a dataset version or a bare table.

A dataset directory (``datasets/<protocol>/<version>``) gives ``features.parquet`` and the split manifests
under ``splits/``; a bare table gets the splits its protocol publishes, generated as ``published_splits``
would (the same seeds). Either way each split comes with a line saying where it came from, for the report.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from afford_data.errors import InputError
from afford_data.splits import Split, load_split
from afford_data.tables import read_table


def load_table_and_splits(protocol: str, dataset: Path | None, table: Path | None, *,
                          check_table: Callable[[Any], None], split_names: Mapping[str, str],
                          published_splits: Callable[[Any], Sequence[Split]],
                          generated: str | Mapping[str, str] = "generated"
                          ) -> tuple[Any, dict[str, tuple[Split, str]]]:
    """The checked feature table and its splits keyed as ``split_names`` (key -> manifest name, in the order
    ``published_splits`` returns them), each with its source: ``published (<manifest>.json)`` from a dataset,
    ``generated`` from a bare table (or ``generated[key]``: e.g. which seed a random split was drawn with);
    ``table`` wins over the dataset's own table when both are given."""
    if dataset is None and table is None:
        raise InputError(f"{protocol} learn needs a dataset directory or a feature table")
    feature_table = read_table(Path(table) if table is not None else Path(dataset) / "features.parquet")
    check_table(feature_table)
    if dataset is not None:
        paths = {key: Path(dataset) / "splits" / f"{name}.json" for key, name in split_names.items()}
        return feature_table, {key: (load_split(path, feature_table), f"published ({path.name})")
                               for key, path in paths.items()}
    splits = published_splits(feature_table)
    sources = generated if isinstance(generated, Mapping) else dict.fromkeys(split_names, generated)
    return feature_table, {key: (split, sources[key]) for key, split in zip(split_names, splits, strict=True)}
