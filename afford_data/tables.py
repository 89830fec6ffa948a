"""Feature tables: one Parquet row per trial, columns in the order a protocol's TableSchema declares.

The file's schema metadata key ``afford`` holds JSON with the protocol, the feature views, units and
provenance, so the table stays self-describing for pyarrow, pandas, DuckDB or Hugging Face ``datasets``.
Writing is deterministic (same rows and provenance → same bytes) and atomic.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from afford_data import columns
from afford_data.errors import InputError, ValidationFailed
from afford_data.provenance import sha256_bytes, write_atomic
from afford_data.schemas import IDENTITY_COLUMNS, TableSchema

FORMAT = "afford-table/1"
METADATA_KEY = b"afford"
# Fixed writer options: nothing in them depends on the time or the machine, so bytes are reproducible.
_WRITER_OPTIONS: dict[str, Any] = {
    "compression": "zstd",
    "compression_level": 3,
    "version": "2.6",
    "data_page_version": "1.0",
    "use_dictionary": True,
    "write_statistics": True,
    "write_page_index": False,
    "store_schema": True,
}

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class FeatureTable:
    """A feature table read from Parquet: the Arrow table, its ``afford`` metadata and its file hash."""

    table: pa.Table
    schema_meta: dict[str, Any]
    sha256: str
    path: Path | None = field(default=None, compare=False)
    _arrays: dict[tuple[str, str], np.ndarray] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __len__(self) -> int:
        return self.table.num_rows

    @property
    def protocol(self) -> str:
        """The protocol id the table belongs to."""
        return self.schema_meta["protocol"]

    @property
    def provenance(self) -> dict[str, Any]:
        """What produced the table (source hashes, converter version and parameters, ...)."""
        return self.schema_meta.get("provenance", {})

    @property
    def views(self) -> dict[str, list[str]]:
        """Feature views: name → column names, in declared order."""
        return self.schema_meta["views"]

    @property
    def units(self) -> dict[str, str]:
        """Units of the columns that have one."""
        return self.schema_meta.get("units", {})

    @property
    def factors(self) -> list[str]:
        """Experimental factor columns."""
        return self.schema_meta.get("factors", [])

    @property
    def labels(self) -> list[str]:
        """Ground-truth label columns."""
        return self.schema_meta.get("labels", [])

    @cached_property
    def sample_ids(self) -> np.ndarray:
        """The ``sample_id`` column (sorted, unique) as an object array of str."""
        return self.column("sample_id")

    @cached_property
    def _row_of(self) -> dict[str, int]:
        return {sample_id: row for row, sample_id in enumerate(self.sample_ids)}

    def rows(self, sample_ids: Sequence[str]) -> np.ndarray:
        """Row indices of ``sample_ids``, in the given order; ValueError names ids not in the table."""
        row_of = self._row_of
        missing = [sid for sid in sample_ids if sid not in row_of]
        if missing:
            raise ValueError(f"{len(missing)} sample_ids not in the table, first {missing[0]!r}")
        return np.fromiter((row_of[sid] for sid in sample_ids), dtype=np.int64, count=len(sample_ids))

    def column(self, name: str, sample_ids: Sequence[str] | None = None) -> np.ndarray:
        """One column as a numpy array (strings as an object array), optionally for ``sample_ids`` only."""
        if name not in self.table.column_names:
            raise ValueError(f"no column {name!r} in the table; columns: {', '.join(self.table.column_names)}")
        key = ("column", name)
        if key not in self._arrays:
            self._arrays[key] = self.table.column(name).to_numpy()
        values = self._arrays[key]
        return values.copy() if sample_ids is None else values[self.rows(sample_ids)]

    def view(self, name: str, sample_ids: Sequence[str] | None = None) -> np.ndarray:
        """Feature view ``name`` as a float64 array (n, d); nulls are NaN; rows follow ``sample_ids``."""
        if name not in self.views:
            raise ValueError(f"no view {name!r} in the table; views: {', '.join(self.views) or 'none'}")
        key = ("view", name)
        if key not in self._arrays:
            columns = self.views[name]
            matrix = np.empty((self.table.num_rows, len(columns)), dtype=np.float64)
            for j, column in enumerate(columns):
                matrix[:, j] = self.table.column(column).to_numpy()
            self._arrays[key] = matrix
        matrix = self._arrays[key]
        return matrix.copy() if sample_ids is None else matrix[self.rows(sample_ids)]


def class_balance(table: FeatureTable) -> dict[str, dict[str, int]]:
    """Counts of each value of each label column (nulls under ``"null"``), values sorted."""
    balance = {}
    for label in table.labels:
        counts = pc.value_counts(table.table.column(label)).to_pylist()
        pairs = (("null" if c["values"] is None else str(c["values"]), c["counts"]) for c in counts)
        balance[label] = dict(sorted(pairs))
    return balance


def write_table(
    rows: list[dict[str, Any]] | pa.Table,
    path: PathLike,
    schema: TableSchema,
    *,
    provenance: dict[str, Any],
    extra_metadata: dict[str, Any] | None = None,
) -> str:
    """Write ``rows`` as a feature table of ``schema`` at ``path``, atomically; return the file's sha256.

    Columns are stored in declared order (identity, factors, labels, views) and rows sorted by sample_id.
    Values are cast to the declared types; ValidationFailed names missing, extra or uncastable columns.
    """
    table = columns.annotate(_conform(rows, schema), schema)  # unit and description in each field
    meta = _metadata(schema, provenance, extra_metadata or {})
    table = table.replace_schema_metadata({METADATA_KEY: meta})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, **_WRITER_OPTIONS)
    return write_atomic(path, sink.getvalue().to_pybytes())


def read_table(path: PathLike) -> FeatureTable:
    """Read the feature table at ``path``; InputError (one line) when it is not a readable afford table."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise InputError(f"{path}: cannot read ({error.strerror or error})") from None
    table = _parse_parquet(data, path)
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise InputError(f"{path}: a Parquet file without afford metadata, not a feature table")
    try:
        schema_meta = json.loads(raw)
    except ValueError as error:
        raise InputError(f"{path}: malformed afford metadata ({error})") from None
    if not isinstance(schema_meta, dict) or not {"protocol", "views"} <= schema_meta.keys():
        raise InputError(f"{path}: afford metadata lacks protocol or views")
    problem = _metadata_problem(schema_meta, table.column_names)
    if problem:
        raise InputError(f"{path}: not a feature table: {problem}")
    return FeatureTable(table=table, schema_meta=schema_meta, sha256=sha256_bytes(data), path=path)


def table_problems(table: pa.Table, schema: TableSchema) -> list[str]:
    """What keeps ``table`` from matching ``schema``: missing, extra, mistyped and misordered columns."""
    expected = schema.arrow_schema()
    names = table.column_names
    problems = []
    missing = [name for name in expected.names if name not in names]
    extra = [name for name in names if name not in expected.names]
    mistyped = [
        f"{f.name} ({table.schema.field(f.name).type}, expected {f.type})"
        for f in expected
        if f.name in names and table.schema.field(f.name).type != f.type
    ]
    if missing:
        problems.append(f"missing columns {_listing(missing)}")
    if extra:
        problems.append(f"extra columns {_listing(extra)}")
    if mistyped:
        problems.append(f"mistyped columns {_listing(mistyped)}")
    if not (missing or extra) and names != expected.names:
        problems.append("columns out of declared order")
    return problems


def identity_problems(table: pa.Table, protocol: str) -> list[str]:
    """What breaks the identity of ``table``'s rows: null or repeated sample_ids, rows of another protocol."""
    problems = []
    if "sample_id" in table.column_names:
        sample_ids = table.column("sample_id")
        if sample_ids.null_count:
            problems.append(f"{sample_ids.null_count} null sample_ids")
        repeated = [c["values"] for c in pc.value_counts(sample_ids.drop_null()).to_pylist() if c["counts"] > 1]
        if repeated:
            problems.append(f"{len(repeated)} repeated sample_ids, first {repeated[0]!r}")
    if "protocol" in table.column_names:
        others = sorted(set(pc.unique(table.column("protocol")).to_pylist()) - {protocol}, key=str)
        if others:
            problems.append(f"protocol column holds {', '.join(map(str, others))}, expected only {protocol}")
    return problems


def validate_table(table_or_path: FeatureTable | pa.Table | PathLike, schema: TableSchema) -> None:
    """Raise ValidationFailed (one line) unless the table has exactly ``schema``'s columns and types and
    its rows are identified uniquely (``identity_problems``)."""
    path = None
    if isinstance(table_or_path, FeatureTable):
        table, path = table_or_path.table, table_or_path.path
    elif isinstance(table_or_path, pa.Table):
        table = table_or_path
    else:
        path = Path(table_or_path)
        try:
            table = _parse_parquet(path.read_bytes(), path)
        except OSError as error:
            raise InputError(f"{path}: cannot read ({error.strerror or error})") from None
    problems = table_problems(table, schema) + identity_problems(table, schema.protocol)
    if problems:
        where = f"{path}: " if path is not None else ""
        raise ValidationFailed(f"{where}table does not match the {schema.protocol} schema: {'; '.join(problems)}")


def _listing(names: list[str], limit: int = 8) -> str:
    """``a, b, c`` — the first ``limit`` names and a count when there are more."""
    shown = ", ".join(names[:limit])
    return shown if len(names) <= limit else f"{shown}, … ({len(names)} in all)"


def _parse_parquet(data: bytes, path: Path) -> pa.Table:
    try:
        return pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError) as error:
        detail = " ".join(str(error).split())
        raise InputError(f"{path}: not a readable Parquet file ({detail})") from None


def _conform(rows: list[dict[str, Any]] | pa.Table, schema: TableSchema) -> pa.Table:
    """``rows`` as a table with exactly the declared columns and types, sorted by sample_id."""
    expected = schema.arrow_schema()
    if isinstance(rows, pa.Table):
        table, names, everywhere = rows, rows.column_names, set(rows.column_names)
    else:
        table, names = None, list(dict.fromkeys(key for row in rows for key in row))
        everywhere = set(names).intersection(*rows) if rows else set(expected.names)
    missing = [name for name in expected.names if name not in everywhere]
    extra = [name for name in names if name not in expected.names]
    if missing or extra:
        parts = [f"missing columns {_listing(missing)}"] * bool(missing)
        parts += [f"extra columns {_listing(extra)}"] * bool(extra)
        raise ValidationFailed(f"rows do not match the {schema.protocol} schema: {'; '.join(parts)}")
    columns = []
    for f in expected:
        try:
            if table is None:
                column = pa.array([row[f.name] for row in rows], type=f.type)
            else:
                column = table.column(f.name).cast(f.type, safe=True)
        except (pa.ArrowException, TypeError, ValueError, OverflowError) as error:
            detail = " ".join(str(error).split())
            raise ValidationFailed(f"column {f.name}: cannot store as {f.type} ({detail})") from None
        if not f.nullable and column.null_count:
            raise ValidationFailed(f"column {f.name}: {column.null_count} null values in a required column")
        columns.append(column)
    table = pa.Table.from_arrays(columns, schema=expected)
    _check_identity(table, schema)
    return table.sort_by("sample_id").combine_chunks()


def _check_identity(table: pa.Table, schema: TableSchema) -> None:
    problems = identity_problems(table, schema.protocol)
    if problems:
        raise ValidationFailed(f"rows do not match the {schema.protocol} schema: {'; '.join(problems)}")


def _metadata_problem(meta: dict[str, Any], names: list[str]) -> str | None:
    """Why the ``afford`` metadata ``meta`` cannot describe a table with columns ``names``, or None.

    Checked on reading so that every FeatureTable accessor (views, factors, labels, sample_ids) holds.
    """
    views = meta["views"]
    if not isinstance(views, dict) or not all(
            isinstance(columns, list) and all(isinstance(c, str) for c in columns) for columns in views.values()):
        return "the afford metadata's views must map each view name to a list of column names"
    for key in ("factors", "labels"):
        value = meta.get(key, [])
        if not isinstance(value, list) or not all(isinstance(c, str) for c in value):
            return f"the afford metadata's {key} must be a list of column names"
    if not isinstance(meta.get("units", {}), dict):
        return "the afford metadata's units must map column names to units"
    named = [*IDENTITY_COLUMNS, *meta.get("factors", []), *meta.get("labels", []),
             *(column for columns in views.values() for column in columns)]
    missing = [name for name in dict.fromkeys(named) if name not in names]
    return f"columns named by its metadata are missing: {_listing(missing)}" if missing else None


def _metadata(schema: TableSchema, provenance: dict[str, Any], extra: dict[str, Any]) -> bytes:
    declared = set(schema.arrow_schema().names)
    meta = {
        "format": FORMAT,
        "protocol": schema.protocol,
        "identity": list(IDENTITY_COLUMNS),
        "factors": list(schema.factors),
        "labels": list(schema.labels),
        "views": {view: schema.view_columns(view) for view in schema.views},
        "units": {name: unit for name, unit in schema.units.items() if name in declared},
        "provenance": provenance,
        "extra": extra,
    }
    try:
        return json.dumps(meta, sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode()
    except (TypeError, ValueError) as error:
        raise ValueError(f"provenance and extra metadata must be JSON-serialisable: {error}") from None
