"""The published datasets: sound, loadable without project code, and reaching the issue's figures."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from afford_data import dataset_card, datasets, pipeline
from afford_data.errors import ValidationFailed
from afford_data.splits import load_split

ROOT = Path(__file__).resolve().parent.parent / "datasets"
RIDGE2009 = ROOT / "ridge2009" / "v1"


def test_ridge2009_v1_passes_doctor() -> None:
    checks = pipeline.doctor(RIDGE2009)
    assert checks and all(check.ok for check in checks), [c for c in checks if not c.ok]


def test_ridge2009_v1_is_a_full_default_session() -> None:
    table, split = datasets.load("ridge2009", "leave-one-object-out", root=ROOT)
    frame = pd.read_parquet(RIDGE2009 / "features.parquet")
    assert len(frame) == 160
    assert frame.groupby("object").size().to_dict() == {name: 20 for name in frame["object"].unique()}
    assert frame["object"].nunique() == 8
    assert frame["affordance"].value_counts().to_dict() == {"roll": 80, "slide": 80}
    assert len(split.folds) == 8
    assert table.view("object").shape == (160, 12) and table.view("effect").shape == (160, 12)


def test_ridge2009_v1_split_refuses_a_changed_table(tmp_path: Path) -> None:
    copy = tmp_path / "features.parquet"
    original = pq.read_table(RIDGE2009 / "features.parquet")
    column = original.schema.get_field_index("effect_distance")
    nudged = pc.add(original.column(column), 1e-9)
    pq.write_table(original.set_column(column, original.schema.field(column), nudged), copy)
    with pytest.raises(ValidationFailed, match="sha256"):
        load_split(RIDGE2009 / "splits" / "leave-one-object-out.json", copy)


def test_ridge2009_v1_reaches_the_issue_figures(tmp_path: Path) -> None:
    results = pipeline.learn("ridge2009", tmp_path, dataset=RIDGE2009, seed=0)
    metrics = results["metrics"]
    assert metrics["recognition"]["mean"] >= 0.98
    assert metrics["prediction_ground_truth"]["mean"] >= 0.85
    assert metrics["prediction_clusters"]["paper"] == pytest.approx(0.9156)
    assert json.loads((tmp_path / "results.json").read_text())["protocol"] == "ridge2009"


MAR2015 = ROOT / "mar2015" / "v1"


def test_mar2015_v1_passes_doctor_and_holds_every_tool_pose() -> None:
    checks = pipeline.doctor(MAR2015)
    assert checks and all(check.ok for check in checks), [c for c in checks if not c.ok]
    frame = pd.read_parquet(MAR2015 / "features.parquet")
    assert frame.groupby("tool_pose").size().to_dict() == {name: 20 for name in frame["tool_pose"].unique()}
    assert frame["tool_pose"].nunique() == 21
    _, prediction = datasets.load("mar2015", "prediction", root=ROOT)
    assert [(len(f.train), len(f.test)) for f in prediction.folds] == [(315, 105)]
    _, loo = datasets.load("mar2015", "leave-one-tool-pose-out", root=ROOT)
    assert len(loo.folds) == 21


@pytest.mark.parametrize("version", [RIDGE2009, MAR2015], ids=["ridge2009", "mar2015"])
def test_packaged_versions_are_what_refresh_writes_from_their_unchanged_tables(version: Path, tmp_path: Path) -> None:
    copy = tmp_path / version.parent.name / version.name
    shutil.copytree(version, copy)
    datasets.refresh(copy)
    assert _files(copy) == _files(version)
    card = (version / "README.md").read_text()
    assert "DATACARD.md" not in card and "papers/" not in card and "DESIGN.md" not in card and "§" not in card
    assert dataset_card.CITATIONS[version.parent.name] in card


def test_mar2015_v1_card_cites_the_paper_with_its_doi() -> None:
    assert "doi.org/10.1109/ICRA.2015.7139640" in (MAR2015 / "README.md").read_text()


def _edited_copy(tmp_path: Path) -> Path:
    """A copy of ridge2009 v1 whose manifest moves 10 test ids of every fold into its training set."""
    copy = tmp_path / "ridge2009" / "v1"
    shutil.copytree(RIDGE2009, copy)
    path = copy / "splits" / "leave-one-object-out.json"
    manifest = json.loads(path.read_text())
    for fold in manifest["folds"]:
        fold["train"], fold["test"] = sorted(fold["train"] + fold["test"][:10]), fold["test"][10:]
    path.write_text(json.dumps(manifest))
    return copy


def test_an_edited_ridge2009_v1_manifest_is_refused_by_doctor_and_load(tmp_path: Path) -> None:
    copy = _edited_copy(tmp_path)
    failed = [check.name for check in pipeline.doctor(copy) if not check.ok]
    assert failed == ["data card sha256s"]
    with pytest.raises(ValidationFailed, match=r"leave-one-object-out\.json has sha256"):
        datasets.load("ridge2009", "leave-one-object-out", root=tmp_path)


def test_an_edited_ridge2009_v1_manifest_is_refused_by_learn(tmp_path: Path) -> None:
    copy = _edited_copy(tmp_path)
    with pytest.raises(ValidationFailed, match=r"leave-one-object-out\.json has sha256"):
        pipeline.learn("ridge2009", tmp_path / "report", dataset=copy, quick=True)


def _files(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}
