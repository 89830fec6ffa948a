"""Publishing a dataset version and loading it back."""

from __future__ import annotations

from pathlib import Path

import pytest

import afford_data
from afford_data import datasets
from afford_data.errors import AffordError, InputError, ProtocolUnavailable, ValidationFailed
from afford_data.provenance import sha256_file
from afford_data.schemas import RIDGE2009
from afford_data.splits import leave_one_group_out, repeated_kfold
from afford_data.tables import read_table, write_table

COMMANDS = ["afford record ridge2009 --out recordings/ridge2009 --seed 0",
            "afford convert recordings/ridge2009/s0 --protocol ridge2009 --out ridge2009.parquet"]


def ridge_rows(n: int = 32) -> list[dict]:
    objects = ["ball", "cylinder", "box", "book"]
    rows = []
    for i in range(n):
        row = {"sample_id": f"ridge2009/s0/{i:05d}", "protocol": "ridge2009", "session": "s0", "trial_index": i,
               "object": objects[i % 4], "push_index": i // 4, "seed": i,
               "affordance": "roll" if i % 4 < 2 else "slide"}
        for view in RIDGE2009.views:
            row |= {column: float(i + j) for j, column in enumerate(RIDGE2009.view_columns(view))}
        rows.append(row)
    return rows


@pytest.fixture
def published(tmp_path: Path) -> tuple[Path, Path]:
    table_path = tmp_path / "ridge2009.parquet"
    write_table(ridge_rows(), table_path, RIDGE2009, provenance={"converter": "ridge2009", "sources": {}})
    table = read_table(table_path)
    splits = [leave_one_group_out(table, "object"), repeated_kfold(table, 4, 2, seed=0, stratify_column="affordance")]
    root = tmp_path / "datasets"
    directory = datasets.publish(table_path, "ridge2009", "v1", root, splits, {"commands": COMMANDS, "seed": 0})
    return table_path, directory


def test_publish_writes_the_layout_and_load_gives_table_and_split(published: tuple[Path, Path]) -> None:
    table_path, directory = published
    assert directory == table_path.parent / "datasets" / "ridge2009" / "v1"
    assert sorted(str(p.relative_to(directory)) for p in directory.rglob("*") if p.is_file()) == [
        "DATACARD.md", "features.parquet", "splits/kfold4x2.json", "splits/leave-one-object-out.json"]
    assert (directory / "features.parquet").read_bytes() == table_path.read_bytes()
    table, split = datasets.load("ridge2009", "leave-one-object-out", root=directory.parent.parent)
    assert table.sha256 == sha256_file(table_path)
    assert len(split.folds) == 4 and split.table_sha256 == table.sha256
    assert not list(directory.parent.glob(".*"))


def test_data_card_lists_hashes_units_balance_provenance_and_commands(published: tuple[Path, Path]) -> None:
    table_path, directory = published
    card = (directory / "DATACARD.md").read_text()
    assert card.startswith("# ridge2009 v1\n\nArm pushes 8 household objects;")
    assert f"| `features.parquet` | `{sha256_file(table_path)}` |" in card
    assert f"| `splits/kfold4x2.json` | `{sha256_file(directory / 'splits/kfold4x2.json')}` |" in card
    assert "| `effect_mean_velocity_x` | view `effect` | double | m/s |" in card
    assert "| `affordance` | label | string |" in card
    assert "| roll | 16 | 0.500 |" in card and "| slide | 16 | 0.500 |" in card
    assert '"converter": "ridge2009"' in card
    assert "```sh\n" + "\n".join(COMMANDS) + "\n```" in card
    assert "- **seed**: 0" in card
    logo = '| `leave-one-object-out` | leave_one_group_out | `{"group_column": "object"}` | – | 4 | 24 | 8 |'
    assert logo in card


def test_a_published_version_never_changes(published: tuple[Path, Path], tmp_path: Path) -> None:
    table_path, directory = published
    root = directory.parent.parent
    table = read_table(table_path)
    splits = [leave_one_group_out(table, "object"), repeated_kfold(table, 4, 2, seed=0, stratify_column="affordance")]
    before = (directory / "DATACARD.md").read_bytes()
    again = datasets.publish(table_path, "ridge2009", "v1", root, splits, {"commands": COMMANDS, "seed": 0})
    assert again == directory
    with pytest.raises(AffordError, match="already published with other contents"):
        datasets.publish(table_path, "ridge2009", "v1", root, splits[:1], {"commands": COMMANDS, "seed": 0})
    assert (directory / "splits" / "kfold4x2.json").exists()
    assert (directory / "DATACARD.md").read_bytes() == before
    assert not list(directory.parent.glob(".*"))
    assert datasets.versions("ridge2009", root) == ["v1"]


def test_publish_refuses_splits_of_another_table_and_wrong_protocols(published: tuple[Path, Path],
                                                                      tmp_path: Path) -> None:
    table_path, _ = published
    other = tmp_path / "other.parquet"
    write_table(ridge_rows(24), other, RIDGE2009, provenance={})
    split = leave_one_group_out(read_table(other), "object")
    with pytest.raises(ValidationFailed, match=r"split leave-one-object-out does not fit .*sha256 mismatch"):
        datasets.publish(table_path, "ridge2009", "v2", tmp_path / "datasets", [split])
    with pytest.raises(ValidationFailed, match="is a ridge2009 table, not mar2015"):
        datasets.publish(table_path, "mar2015", "v1", tmp_path / "datasets", [])
    with pytest.raises(ProtocolUnavailable):
        datasets.publish(table_path, "nope", "v1", tmp_path / "datasets", [])
    with pytest.raises(AffordError, match=r"version '\.\./x' must match"):
        datasets.publish(table_path, "ridge2009", "../x", tmp_path / "datasets", [])
    assert datasets.versions("ridge2009", tmp_path / "datasets") == ["v1"]


def test_load_explains_what_is_published(published: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    _, directory = published
    root = directory.parent.parent
    with pytest.raises(InputError, match=r"no published dataset ridge2009 v9 under .*; published versions: v1"):
        datasets.load("ridge2009", "kfold4x2", version="v9", root=root)
    with pytest.raises(InputError, match="has no split 'nope'; splits: kfold4x2, leave-one-object-out"):
        datasets.load("ridge2009", "nope", root=root)
    monkeypatch.setenv("AFFORD_DATASETS", str(root))
    table, split = datasets.load("ridge2009", "kfold4x2")
    assert split.name == "kfold4x2" and len(table) == 32


def test_default_root_is_the_checkout_datasets_directory(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("AFFORD_DATASETS", raising=False)
    assert datasets.default_root() == Path(afford_data.__file__).resolve().parent.parent / "datasets"
