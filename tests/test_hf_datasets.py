"""The published versions load with Hugging Face ``datasets`` alone, offline: the whole table as the
default config, and each fold of each split as a config with the manifest's train and test rows."""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq
import pytest

import datasets as hf
from afford_data import columns, dataset_card
from afford_data import datasets as afford_datasets
from afford_data.schemas import SCHEMAS

ROOT = Path(__file__).resolve().parent.parent / "datasets"


@pytest.fixture(autouse=True)
def offline(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """No network and a cache of the test's own (``datasets`` reads the variables at import, so the
    flags it already read are set too)."""
    import huggingface_hub.constants

    for name in ("HF_DATASETS_OFFLINE", "HF_HUB_OFFLINE"):
        monkeypatch.setenv(name, "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    monkeypatch.setattr(hf.config, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)


def _load(path: Path, *config: str, tmp_path: Path):
    return hf.load_dataset(str(path), *config, cache_dir=str(tmp_path / "cache"))


def test_ridge2009_v1_default_config_is_the_whole_table(tmp_path: Path) -> None:
    loaded = _load(ROOT / "ridge2009" / "v1", tmp_path=tmp_path)
    assert list(loaded) == ["train"]
    table, _ = afford_datasets.load("ridge2009", "leave-one-object-out", root=ROOT)
    assert loaded["train"].num_rows == len(table)
    assert loaded["train"]["sample_id"] == list(table.sample_ids)
    assert loaded["train"].features["seed"].dtype == "uint64"
    assert loaded["train"].features["object_area"].dtype == "float64"


def test_ridge2009_v1_fold_configs_hold_the_manifests_train_and_test_rows(tmp_path: Path) -> None:
    path = ROOT / "ridge2009" / "v1"
    names = hf.get_dataset_config_names(str(path))
    assert names[0] == "default" and names[1:] == [f"leave-one-object-out-fold-{k}" for k in range(8)]
    _, split = afford_datasets.load("ridge2009", "leave-one-object-out", root=ROOT)
    fold = _load(path, "leave-one-object-out-fold-3", tmp_path=tmp_path)
    assert sorted(fold) == ["test", "train"]
    assert sorted(fold["train"]["sample_id"]) == list(split.folds[3].train)
    assert sorted(fold["test"]["sample_id"]) == list(split.folds[3].test)
    assert set(fold["test"]["object"]) == {split.folds[3].name.removeprefix("object=")}


def test_mar2015_v1_loads_without_reading_the_split_manifests_as_data(tmp_path: Path) -> None:
    path = ROOT / "mar2015" / "v1"
    whole = _load(path, tmp_path=tmp_path)
    assert whole["train"].num_rows == 420
    _, prediction = afford_datasets.load("mar2015", "prediction", root=ROOT)
    fold = _load(path, "prediction-fold-0", tmp_path=tmp_path)
    assert (fold["train"].num_rows, fold["test"].num_rows) == (315, 105)
    assert sorted(fold["test"]["sample_id"]) == list(prediction.folds[0].test)
    loo = _load(path, "leave-one-tool-pose-out-fold-20", tmp_path=tmp_path)
    assert (loo["train"].num_rows, loo["test"].num_rows) == (400, 20)


@pytest.mark.parametrize("protocol", ["ridge2009", "mar2015"])
def test_every_config_data_file_carries_each_feature_columns_unit_and_description(protocol: str) -> None:
    """Hugging Face drops field metadata on loading; pyarrow, polars and DuckDB readers of the parts see
    the protocol's current units (ridge2009 v1's table itself still says ``px`` for its areas)."""
    path = ROOT / protocol / "v1"
    schema = SCHEMAS[protocol]
    feature_columns = [column for view in schema.views for column in schema.view_columns(view)]
    configs = dataset_card.read_front_matter(path / "README.md")["configs"]
    paths = [entry["path"] for config in configs[1:] for entry in config["data_files"]]
    parts = sorted({p for path_or_list in paths for p in ([path_or_list] if isinstance(path_or_list, str)
                                                              else path_or_list)})
    assert parts and all(p.startswith("data/") for p in parts)
    for part in parts:
        fields = pq.read_schema(path / part)
        assert fields.metadata is None or b"afford" not in fields.metadata, part
        for column in feature_columns:
            assert columns.field_metadata(fields.field(column)) == {
                "unit": schema.units[column], "description": schema.descriptions[column]}, (part, column)
    if protocol == "ridge2009":
        assert columns.field_metadata(pq.read_schema(path / parts[0]).field("object_area"))["unit"] == "px²"
