"""What `afford info` and `afford doctor` report for tables and splits."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from afford_data.errors import InputError
from afford_data.splits import leave_one_group_out, save_split
from afford_data.table_checks import check_split, check_table, describe_split, describe_table
from afford_data.tables import write_table

from .helpers import TOY, toy_rows, toy_table


def by_name(checks: list) -> dict:
    return {check.name: check for check in checks}


def test_describe_table_and_split(tmp_path: Path) -> None:
    table = toy_table(tmp_path)
    info = describe_table(tmp_path / "toy.parquet")
    assert info["rows"] == 40 and info["protocol"] == "toy" and info["sha256"] == table.sha256
    assert info["views"] == {"object": 2, "effect": 3}
    assert info["class_balance"] == {"affordance": {"roll": 16, "slide": 24}}
    assert info["non_finite"] == {"object": 0, "effect": 0}
    save_split(leave_one_group_out(table, "object"), tmp_path / "s.json")
    split = describe_split(tmp_path / "s.json")
    assert split["folds"] == 5 and split["train_sizes"] == [32, 32] and split["test_sizes"] == [8, 8]
    assert split["table_sha256"] == table.sha256 and split["samples"] == 40


def test_a_sound_table_passes_every_check(tmp_path: Path) -> None:
    toy_table(tmp_path)
    checks = check_table(tmp_path / "toy.parquet", TOY)
    assert [c.name for c in checks] == ["readable", "schema", "sample_ids", "protocol", "views", "provenance"]
    assert all(c.ok for c in checks), checks


def test_table_checks_name_what_is_wrong(tmp_path: Path) -> None:
    path = tmp_path / "t.parquet"
    write_table(toy_rows(10), path, TOY, provenance={})
    extra = pq.read_table(path)
    pq.write_table(extra.append_column("colour", pa.array(["red"] * extra.num_rows)), path)
    checks = by_name(check_table(path, TOY))
    assert not checks["schema"].ok and checks["schema"].detail == "extra columns colour"
    assert not checks["provenance"].ok
    unknown = by_name(check_table(path))
    assert unknown["schema"].detail == "no schema registered for protocol 'toy'"
    path.write_text("not parquet")
    (readable,) = check_table(path)
    assert not readable.ok and "not a readable Parquet file" in readable.detail


@pytest.mark.parametrize(("damage", "detail"), [
    ("view column", "columns named by its metadata are missing: effect_dy"),
    ("sample_id", "columns named by its metadata are missing: sample_id"),
    ("views a list", "views must map each view name to a list of column names"),
])
def test_a_table_its_metadata_does_not_describe_is_unreadable(tmp_path: Path, damage: str, detail: str) -> None:
    path = tmp_path / "t.parquet"
    write_table(toy_rows(10), path, TOY, provenance={})
    table = pq.read_table(path)
    if damage == "views a list":
        meta = json.loads(table.schema.metadata[b"afford"])
        table = table.replace_schema_metadata({b"afford": json.dumps({**meta, "views": list(meta["views"])})})
    else:
        table = table.drop_columns(["effect_dy" if damage == "view column" else "sample_id"])
    pq.write_table(table, path)
    (readable,) = check_table(path, TOY)
    assert not readable.ok and readable.detail.endswith(detail)
    with pytest.raises(InputError, match=detail):
        describe_table(path)


def test_split_checks_find_the_published_table_and_a_changed_one(tmp_path: Path) -> None:
    table = toy_table(tmp_path / "v1", name="features.parquet")
    split_path = tmp_path / "v1" / "splits" / "logo.json"
    save_split(leave_one_group_out(table, "object", name="logo"), split_path)
    checks = check_split(split_path)
    assert [c.name for c in checks] == ["readable", "folds", "table_sha256", "sample_ids"]
    assert all(c.ok for c in checks), checks
    other = toy_table(tmp_path, n=30, seed=1, name="other.parquet")
    checks = by_name(check_split(split_path, tmp_path / "other.parquet"))
    assert not checks["table_sha256"].ok and other.sha256 in checks["table_sha256"].detail
    assert not checks["sample_ids"].ok and checks["sample_ids"].detail.startswith("10 sample_ids not in the table")
    alone = tmp_path / "alone.json"
    alone.write_bytes(split_path.read_bytes())
    assert by_name(check_split(alone))["table"].detail.startswith("not checked")
    alone.write_text("[]")
    (readable,) = check_split(alone)
    assert not readable.ok
