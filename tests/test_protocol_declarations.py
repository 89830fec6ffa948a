"""What a protocol declares in its own modules, found through the registry: its published splits (the
packaged manifests are what they compute from the packaged tables), its quick reproduction options and its
online experiment; publish refuses a protocol without splits."""

from __future__ import annotations

from pathlib import Path

import pytest

import learners.ridge2009
from afford_data import closed_loop, pipeline, registry
from afford_data.errors import InputError
from afford_data.splits import manifest_bytes
from afford_data.tables import read_table

ROOT = Path(__file__).resolve().parent.parent / "datasets"
VERSIONS = sorted(ROOT.glob("*/v1"))


@pytest.mark.parametrize("version", VERSIONS, ids=[version.parent.name for version in VERSIONS])
def test_packaged_manifests_are_what_the_protocols_published_splits_compute(version: Path) -> None:
    table = read_table(version / "features.parquet")
    splits = registry.module(version.parent.name, "learners").published_splits(table)
    computed = {f"{split.name}.json": manifest_bytes(split) for split in splits}
    assert computed == {path.name: path.read_bytes() for path in sorted((version / "splits").glob("*.json"))}


def test_publish_refuses_a_protocol_whose_learner_declares_no_splits(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delattr(learners.ridge2009, "published_splits")
    with pytest.raises(InputError, match=r"^protocol 'ridge2009' has no published splits defined; protocols with "
                                         r"splits: .*mar2015"):
        pipeline.publish(ROOT / "ridge2009" / "v1" / "features.parquet", "ridge2009", "v1", datasets_root=tmp_path)
    assert not list(tmp_path.iterdir())


def test_quick_reproduction_options_and_online_experiments_are_declared_where_a_protocol_has_them() -> None:
    assert registry.module("mar2015", "recorder").QUICK_REPRODUCTION == {"trials_per_pose": 3}
    assert not hasattr(registry.module("ridge2009", "recorder"), "QUICK_REPRODUCTION")
    assert closed_loop.has_online_experiment("mar2015") and not closed_loop.has_online_experiment("ridge2009")
    assert closed_loop.has_online_experiment("hermans2011") and not closed_loop.has_online_experiment("ridge2013")
    assert closed_loop.online_metrics("mar2015") == {"goal_accuracy", "mean_abs_error"}
    assert closed_loop.online_metrics("ridge2009") == set()
    with pytest.raises(InputError, match=r"ridge2009.*no online experiment"):
        closed_loop.run_online_experiment("ridge2009", ROOT / "ridge2009" / "v1", Path("unused"))


def test_reproduce_refuses_a_protocol_without_splits_before_recording(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delattr(learners.ridge2009, "published_splits")
    with pytest.raises(InputError, match="has no published splits defined"):
        pipeline.reproduce("ridge2009", tmp_path / "out", quick=True)
    assert not (tmp_path / "out").exists()
