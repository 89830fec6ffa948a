"""Feature tables: round trips, determinism, validation, damaged files, and readers without project code."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from afford_data.errors import InputError, ValidationFailed
from afford_data.provenance import sha256_file
from afford_data.schemas import RIDGE2009
from afford_data.tables import read_table, validate_table, write_table

from .helpers import PROVENANCE, TOY, toy_rows, toy_table

finite = st.floats(allow_nan=False, width=64)
text = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12)


@st.composite
def row_lists(draw: st.DrawFn) -> list[dict]:
    ids = draw(st.lists(text, min_size=0, max_size=25, unique=True))
    rows = []
    for i, sample_id in enumerate(ids):
        row = {
            "sample_id": sample_id, "protocol": "toy", "session": draw(text),
            "trial_index": draw(st.integers(-(2**31), 2**31 - 1)),
            "object": draw(st.none() | text), "pose": draw(st.none() | st.integers(-(2**31), 2**31 - 1)),
            "seed": draw(st.integers(0, 2**64 - 1)), "affordance": draw(st.sampled_from(["roll", "slide"])),
        }
        for view in TOY.views:
            for column in TOY.view_columns(view):
                row[column] = draw(finite | st.none()) if i % 2 else draw(finite)
        rows.append(row)
    return rows


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rows=row_lists())
def test_round_trip_keeps_every_value(rows: list[dict]) -> None:
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "t.parquet"
        digest = write_table(rows, path, TOY, provenance=PROVENANCE, extra_metadata={"note": "ü"})
        table = read_table(path)
    expected = sorted(rows, key=lambda row: row["sample_id"].encode())
    assert table.sha256 == digest
    assert table.table.column_names == TOY.arrow_schema().names
    assert list(table.sample_ids) == [row["sample_id"] for row in expected]
    assert table.table.to_pylist() == [{name: row[name] for name in TOY.arrow_schema().names} for row in expected]
    for view in TOY.views:
        matrix = table.view(view)
        assert matrix.dtype == np.float64
        assert matrix.shape == (len(rows), len(TOY.views[view]))
        wanted = np.array([[math.nan if row[c] is None else row[c] for c in TOY.view_columns(view)]
                           for row in expected], dtype=np.float64).reshape(matrix.shape)
        np.testing.assert_array_equal(matrix, wanted)
    assert table.provenance == PROVENANCE
    assert table.schema_meta["extra"] == {"note": "ü"}


def test_columns_in_declared_order_rows_sorted_and_metadata(tmp_path: Path) -> None:
    table = toy_table(tmp_path)
    assert table.table.column_names == [
        "sample_id", "protocol", "session", "trial_index", "object", "pose", "seed", "affordance",
        "object_size", "object_mass", "effect_dx", "effect_dy", "effect_speed",
    ]
    assert list(table.sample_ids) == sorted(table.sample_ids)
    meta = json.loads(pq.read_schema(tmp_path / "toy.parquet").metadata[b"afford"])
    assert meta["protocol"] == "toy"
    assert meta["views"] == {"object": ["object_size", "object_mass"],
                             "effect": ["effect_dx", "effect_dy", "effect_speed"]}
    assert meta["units"]["effect_speed"] == "m/s"
    assert meta["provenance"] == PROVENANCE
    assert table.labels == ["affordance"] and table.factors == ["object", "pose", "seed"]


def test_view_and_column_select_rows_in_the_given_order(tmp_path: Path) -> None:
    table = toy_table(tmp_path)
    ids = [table.sample_ids[5], table.sample_ids[2]]
    np.testing.assert_array_equal(table.view("effect", ids), table.view("effect")[[5, 2]])
    assert list(table.column("object", ids)) == [table.column("object")[5], table.column("object")[2]]
    table.view("effect")[:] = 0.0
    table.column("object")[:] = "changed"
    assert (table.view("effect") != 0.0).all() and "changed" not in set(table.column("object"))
    with pytest.raises(ValueError, match="1 sample_ids not in the table"):
        table.view("effect", ["nope"])
    with pytest.raises(ValueError, match="no view 'shape'"):
        table.view("shape")


def test_same_input_gives_identical_bytes(tmp_path: Path) -> None:
    rows = toy_rows(60)
    first = write_table(rows, tmp_path / "a.parquet", TOY, provenance=PROVENANCE)
    second = write_table(list(reversed(rows)), tmp_path / "b.parquet", TOY, provenance=PROVENANCE)
    arrow = pa.Table.from_pylist(rows)
    third = write_table(arrow, tmp_path / "c.parquet", TOY, provenance=PROVENANCE)
    assert first == second == third == sha256_file(tmp_path / "a.parquet")
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "c.parquet").read_bytes()


def test_write_leaves_no_temporary_files(tmp_path: Path) -> None:
    write_table(toy_rows(5), tmp_path / "t.parquet", TOY, provenance={})
    assert [p.name for p in tmp_path.iterdir()] == ["t.parquet"]


def test_rows_with_a_missing_or_extra_column_are_refused(tmp_path: Path) -> None:
    rows = toy_rows(5)
    for row in rows:
        del row["effect_dy"]
        row["colour"] = "red"
    with pytest.raises(ValidationFailed, match="missing columns effect_dy; extra columns colour"):
        write_table(rows, tmp_path / "t.parquet", TOY, provenance={})
    assert not (tmp_path / "t.parquet").exists()


def test_rows_with_duplicate_ids_wrong_protocol_or_bad_types_are_refused(tmp_path: Path) -> None:
    rows = toy_rows(5)
    with pytest.raises(ValidationFailed, match="1 repeated sample_ids, first 'toy/s0/"):
        write_table([*rows, rows[0]], tmp_path / "t.parquet", TOY, provenance={})
    with pytest.raises(ValidationFailed, match="protocol column holds other"):
        write_table([*rows[1:], {**rows[0], "protocol": "other"}], tmp_path / "t.parquet", TOY, provenance={})
    with pytest.raises(ValidationFailed, match="column effect_dx: cannot store as double"):
        write_table([*rows[1:], {**rows[0], "effect_dx": "fast"}], tmp_path / "t.parquet", TOY, provenance={})
    with pytest.raises(ValidationFailed, match="column sample_id: 1 null values"):
        write_table([*rows[1:], {**rows[0], "sample_id": None}], tmp_path / "t.parquet", TOY, provenance={})


def test_validate_table_names_missing_extra_and_mistyped_columns(tmp_path: Path) -> None:
    table = toy_table(tmp_path)
    validate_table(table, TOY)
    validate_table(tmp_path / "toy.parquet", TOY)
    broken = table.table.drop_columns(["effect_dy"])
    with pytest.raises(ValidationFailed) as caught:
        validate_table(broken, TOY)
    assert str(caught.value) == "table does not match the toy schema: missing columns effect_dy"
    retyped = table.table.set_column(5, "pose", table.table.column("pose").cast(pa.int64()))
    with pytest.raises(ValidationFailed, match=r"mistyped columns pose \(int64, expected int32\)"):
        validate_table(retyped.append_column("colour", pa.array(["red"] * len(table))), TOY)
    expected = r"missing columns push_index, object_curvature_1, .*, … \(25 in all\); extra columns pose,"
    with pytest.raises(ValidationFailed, match=expected):
        validate_table(table, RIDGE2009)
    for problem in (broken, retyped):
        with pytest.raises(ValidationFailed) as caught:
            validate_table(problem, TOY)
        assert "\n" not in str(caught.value)


@pytest.mark.parametrize("damage", ["text", "truncated", "empty", "no_metadata"])
def test_damaged_or_foreign_files_give_one_input_error_line(tmp_path: Path, damage: str) -> None:
    path = tmp_path / "t.parquet"
    write_table(toy_rows(20), path, TOY, provenance={})
    data = path.read_bytes()
    if damage == "text":
        path.write_text("sample_id,protocol\n1,toy\n")
    elif damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        pq.write_table(pa.table({"x": [1, 2]}), path)
    with pytest.raises(InputError) as caught:
        read_table(path)
    message = str(caught.value)
    assert message.startswith(str(path)) and "\n" not in message
    with pytest.raises(InputError, match="cannot read"):
        read_table(tmp_path / "missing.parquet")


def test_pandas_duckdb_and_hf_datasets_read_the_table(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    table = toy_table(tmp_path)
    path = tmp_path / "toy.parquet"
    expected = table.table.to_pylist()

    import pandas as pd

    frame = pd.read_parquet(path)
    assert list(frame.columns) == table.table.column_names
    assert frame["sample_id"].tolist() == list(table.sample_ids)
    np.testing.assert_array_equal(frame[["effect_dx", "effect_dy", "effect_speed"]].to_numpy(), table.view("effect"))

    import duckdb

    with duckdb.connect() as connection:
        counts = connection.execute(
            "SELECT affordance, count(*) FROM read_parquet(?) GROUP BY affordance ORDER BY affordance", [str(path)]
        ).fetchall()
        first = connection.execute(
            "SELECT sample_id, object_mass FROM read_parquet(?) ORDER BY sample_id LIMIT 1", [str(path)]
        ).fetchone()
    assert counts == [("roll", 16), ("slide", 24)]
    assert first == (expected[0]["sample_id"], expected[0]["object_mass"])

    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    import datasets

    loaded = datasets.load_dataset("parquet", data_files=str(path), split="train",
                                   cache_dir=str(tmp_path / "hf-cache"))
    assert loaded.column_names == table.table.column_names
    assert loaded.to_list() == expected
