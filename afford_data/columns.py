"""What each column of a feature table means, carried where every Arrow reader sees it.

The ``afford`` schema blob is only read by this package; pandas, polars, DuckDB and Hugging Face
``datasets`` show Arrow *field* metadata. ``annotate`` puts each column's ``unit`` and ``description``
there. Units follow one convention: SI symbols, ``px`` for image lengths and ``px²`` for image areas,
``1`` for dimensionless ratios and counts.
"""

from __future__ import annotations

import pyarrow as pa

from afford_data.schemas import IDENTITY_COLUMNS, TableSchema

UNIT_KEY = b"unit"
DESCRIPTION_KEY = b"description"

IDENTITY_DESCRIPTIONS: dict[str, str] = {
    "sample_id": "unique id of the trial: `<protocol>/<session>/<trial index>`; rows are sorted by it",
    "protocol": "protocol id of the rig and paper the trial belongs to",
    "session": "recording session the trial comes from",
    "trial_index": "index of the trial in its session",
}
assert IDENTITY_DESCRIPTIONS.keys() == IDENTITY_COLUMNS.keys()


def descriptions(schema: TableSchema) -> dict[str, str]:
    """Column → description, identity columns included."""
    return {**IDENTITY_DESCRIPTIONS, **schema.descriptions}


def annotate(table: pa.Table, schema: TableSchema) -> pa.Table:
    """``table`` with each field's metadata holding its ``unit`` and ``description`` from ``schema``
    (fields with neither keep no metadata); schema-level metadata is kept."""
    described = descriptions(schema)
    fields = []
    for field in table.schema:
        metadata = {}
        if field.name in schema.units:
            metadata[UNIT_KEY] = schema.units[field.name].encode()
        if field.name in described:
            metadata[DESCRIPTION_KEY] = described[field.name].encode()
        fields.append(field.with_metadata(metadata) if metadata else field.remove_metadata())
    return pa.Table.from_arrays(table.columns, schema=pa.schema(fields, metadata=table.schema.metadata))


def field_metadata(field: pa.Field) -> dict[str, str]:
    """The ``unit`` and ``description`` a field carries (empty for tables written before they did)."""
    metadata = field.metadata or {}
    return {key.decode(): metadata[key].decode() for key in (UNIT_KEY, DESCRIPTION_KEY) if key in metadata}
