"""What ``afford info`` and ``afford doctor`` say about feature tables and split manifests."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from afford_data.checks import Check
from afford_data.errors import InputError
from afford_data.provenance import sha256_file
from afford_data.schemas import SCHEMAS, TableSchema
from afford_data.splits import fold_problems, missing_sample_ids, read_split
from afford_data.tables import FeatureTable, class_balance, read_table, table_problems

PathLike = str | os.PathLike[str]


def describe_table(path: PathLike) -> dict[str, Any]:
    """A JSON-ready summary of the feature table at ``path`` (InputError when unreadable)."""
    table = read_table(path)
    return {
        "kind": "table",
        "path": str(path),
        "sha256": table.sha256,
        "format": table.schema_meta.get("format"),
        "protocol": table.protocol,
        "rows": len(table),
        "columns": table.table.num_columns,
        "factors": table.factors,
        "labels": table.labels,
        "views": {name: len(columns) for name, columns in table.views.items()},
        "non_finite": {name: int((~np.isfinite(table.view(name))).sum()) for name in table.views},
        "class_balance": class_balance(table),
        "provenance": table.provenance,
    }


def describe_split(path: PathLike) -> dict[str, Any]:
    """A JSON-ready summary of the split manifest at ``path`` (InputError when unreadable)."""
    split = read_split(path)
    train = [len(fold.train) for fold in split.folds]
    test = [len(fold.test) for fold in split.folds]
    return {
        "kind": "split",
        "path": str(path),
        "sha256": sha256_file(path),
        "name": split.name,
        "protocol": split.protocol,
        "table_sha256": split.table_sha256,
        "generator": split.generator,
        "params": split.params,
        "seed": split.seed,
        "folds": len(split.folds),
        "train_sizes": [min(train), max(train)] if train else [],
        "test_sizes": [min(test), max(test)] if test else [],
        "samples": len({sid for fold in split.folds for sid in (*fold.train, *fold.test)}),
    }


def check_table(path: PathLike, schema: TableSchema | None = None) -> list[Check]:
    """Checks of the table at ``path``: readable, matches ``schema`` (default: the protocol's registered
    schema), sample_ids unique and sorted, protocol column consistent, views float64, provenance recorded."""
    try:
        table = read_table(path)
    except InputError as error:
        return [Check("readable", False, str(error))]
    checks = [Check("readable", True, f"{len(table)} rows, sha256 {table.sha256}")]
    schema = schema or SCHEMAS.get(table.protocol)
    if schema is None:
        checks.append(Check("schema", False, f"no schema registered for protocol {table.protocol!r}"))
    else:
        problems = table_problems(table.table, schema)
        checks.append(Check("schema", not problems, "; ".join(problems) or f"matches the {schema.protocol} schema"))
    checks += [_sample_ids(table), _protocol_column(table), _views(table), _provenance(table)]
    return checks


def check_split(split_path: PathLike, table_path: PathLike | None = None) -> list[Check]:
    """Checks of the manifest at ``split_path``: readable, folds sound, and against its table (``table_path``,
    or the published ``../features.parquet`` beside ``splits/``) the sha256 and the sample_ids."""
    try:
        split = read_split(split_path)
    except InputError as error:
        return [Check("readable", False, str(error))]
    problems = fold_problems(split)
    checks = [
        Check("readable", True, f"{split.name}: {len(split.folds)} folds from {split.generator}"),
        Check("folds", not problems, "; ".join(problems) or "train and test disjoint and non-empty in every fold"),
    ]
    split_path = Path(split_path)
    if table_path is None and split_path.parent.name == "splits":
        beside = split_path.parent.parent / "features.parquet"
        table_path = beside if beside.is_file() else None
    if table_path is None:
        return [*checks, Check("table", True, "not checked: no table given and none published beside the split")]
    try:
        table = read_table(table_path)
    except InputError as error:
        return [*checks, Check("table", False, str(error))]
    same = table.sha256 == split.table_sha256
    missing = missing_sample_ids(split, table)
    return [
        *checks,
        Check("table_sha256", same, f"{table_path} has sha256 {table.sha256}" if same else
              f"split expects table sha256 {split.table_sha256}, {table_path} has {table.sha256}"),
        Check("sample_ids", not missing, f"{len(missing)} sample_ids not in the table, first {missing[0]!r}"
              if missing else "every sample_id is in the table"),
    ]


def _sample_ids(table: FeatureTable) -> Check:
    ids = table.table.column("sample_id")
    if ids.null_count:
        return Check("sample_ids", False, f"{ids.null_count} null sample_ids")
    distinct = pc.count_distinct(ids).as_py()
    if distinct != len(table):
        return Check("sample_ids", False, f"{len(table) - distinct} repeated sample_ids")
    ordered = len(table) < 2 or pc.all(pc.less(ids[:-1], ids[1:])).as_py()
    return Check("sample_ids", bool(ordered), "unique and sorted" if ordered else "not sorted by sample_id")


def _protocol_column(table: FeatureTable) -> Check:
    if "protocol" not in table.table.column_names:
        return Check("protocol", False, "no protocol column")
    values = set(pc.unique(table.table.column("protocol")).to_pylist()) - {table.protocol}
    detail = f"every row is {table.protocol}" if not values else \
        f"rows of {', '.join(map(str, sorted(values, key=str)))} in a {table.protocol} table"
    return Check("protocol", not values, detail)


def _views(table: FeatureTable) -> Check:
    bad = [column for columns in table.views.values() for column in columns
           if table.table.schema.field(column).type != pa.float64()]
    if bad:
        return Check("views", False, f"view columns not float64: {', '.join(bad)}")
    widths = ", ".join(f"{name} ({len(columns)})" for name, columns in table.views.items())
    return Check("views", True, widths or "no views")


def _provenance(table: FeatureTable) -> Check:
    provenance = table.provenance
    if not isinstance(provenance, dict) or not provenance:
        return Check("provenance", False, "no provenance recorded in the table metadata")
    return Check("provenance", True, f"records {', '.join(sorted(provenance))}")
