"""Publishing a dataset version, checking it against its data card and loading it back."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import afford_data
from afford_data import cli, dataset_card, datasets, pipeline
from afford_data.errors import AffordError, InputError, ProtocolUnavailable, ValidationFailed
from afford_data.provenance import sha256_file
from afford_data.schemas import RIDGE2009
from afford_data.splits import NormalisationStats, leave_one_group_out, repeated_kfold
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


def splits_of(table_path: Path) -> list:
    table = read_table(table_path)
    return [leave_one_group_out(table, "object"), repeated_kfold(table, 4, 2, seed=0, stratify_column="affordance")]


@pytest.fixture
def published(tmp_path: Path) -> tuple[Path, Path]:
    table_path = tmp_path / "ridge2009.parquet"
    write_table(ridge_rows(), table_path, RIDGE2009, provenance={"converter": "ridge2009", "sources": {}})
    root = tmp_path / "datasets"
    directory = datasets.publish(table_path, "ridge2009", "v1", root, splits_of(table_path),
                                 {"commands": COMMANDS, "seed": 0})
    return table_path, directory


def test_publish_writes_the_layout_and_load_gives_table_and_split(published: tuple[Path, Path]) -> None:
    table_path, directory = published
    assert directory == table_path.parent / "datasets" / "ridge2009" / "v1"
    files = sorted(str(p.relative_to(directory)) for p in directory.rglob("*") if p.is_file())
    assert [f for f in files if not f.startswith("data/")] == [
        "README.md", "features.parquet", "splits/kfold4x2.json", "splits/leave-one-object-out.json",
        "stats.json", "stats/kfold4x2.json", "stats/leave-one-object-out.json"]
    assert [f for f in files if f.startswith("data/leave-one-object-out/")] == [
        f"data/leave-one-object-out/part-00{i}.parquet" for i in range(4)]
    assert (directory / "features.parquet").read_bytes() == table_path.read_bytes()
    table, split = datasets.load("ridge2009", "leave-one-object-out", root=directory.parent.parent)
    assert table.sha256 == sha256_file(table_path)
    assert len(split.folds) == 4 and split.table_sha256 == table.sha256
    assert not list(directory.parent.glob(".*"))


def test_data_card_front_matter_is_a_hugging_face_card_listing_every_sha256(published: tuple[Path, Path]) -> None:
    _, directory = published
    meta = dataset_card.read_front_matter(directory / "README.md")
    assert meta["license"] == "apache-2.0" and meta["size_categories"] == ["n<1K"]
    assert "tabular-classification" in meta["task_categories"] and "ridge2009" in meta["tags"]
    configs = {c["config_name"]: c for c in meta["configs"]}
    assert configs["default"]["default"] is True
    assert configs["default"]["data_files"] == [{"split": "train", "path": "features.parquet"}]
    fold0 = configs["leave-one-object-out-fold-0"]["data_files"]
    assert fold0[1] == {"split": "test", "path": "data/leave-one-object-out/part-000.parquet"}
    assert not any(str(p).startswith("splits/") for c in meta["configs"] for e in c["data_files"]
                   for p in ([e["path"]] if isinstance(e["path"], str) else e["path"]))
    features = meta["dataset_info"][0]["features"]
    assert {"name": "seed", "dtype": "uint64"} in features and {"name": "object_area", "dtype": "float64"} in features
    files = meta["afford"]["files"]
    assert set(files) == {str(p.relative_to(directory)) for p in directory.rglob("*")
                          if p.is_file() and p.name != "README.md"}
    assert all(sha256_file(directory / name) == digest for name, digest in files.items())
    assert meta["afford"]["commands"] == COMMANDS and meta["afford"]["notes"] == {"seed": 0}


def test_data_card_body_lists_hashes_units_balance_configs_commands_and_the_paper(
        published: tuple[Path, Path]) -> None:
    table_path, directory = published
    card = (directory / "README.md").read_text()
    assert "\n# ridge2009 v1\n\nArm pushes 8 household objects;" in card
    assert f"| `features.parquet` | `{sha256_file(table_path)}` |" in card
    assert f"| `splits/kfold4x2.json` | `{sha256_file(directory / 'splits/kfold4x2.json')}` |" in card
    assert "| `effect_mean_velocity_x` | view `effect` | double | m/s |" in card
    assert "| `object_area` | view `object` | double | px² |" in card
    assert "| `affordance` | label | string |" in card
    assert "| roll | 16 | 0.500 |" in card and "| slide | 16 | 0.500 |" in card
    assert "| `leave-one-object-out-fold-1` | `object=book` | 24 | 8 |" in card
    assert '"converter": "ridge2009"' in card
    assert "```sh\n" + "\n".join(COMMANDS) + "\n```" in card
    assert "- **seed**: 0" in card
    logo = '| `leave-one-object-out` | leave_one_group_out | `{"group_column": "object"}` | – | 4 | 24 | 8 |'
    assert logo in card
    assert "Unsupervised Learning of Basic Object Affordances from Object Properties" in card
    assert "papers/" not in card and "DESIGN.md" not in card and "§" not in card


def test_stats_cover_the_table_and_each_folds_training_rows_as_the_learners_normalise(
        published: tuple[Path, Path]) -> None:
    _, directory = published
    table, split = datasets.load("ridge2009", "leave-one-object-out", root=directory.parent.parent)
    whole = json.loads((directory / "stats.json").read_text())
    area = table.column("object_area")
    assert whole["object_area"]["mean"] == [pytest.approx(area.mean())]
    assert whole["object_area"]["q50"] == [pytest.approx(np.median(area))]
    assert whole["object_area"]["count"] == [32] and "seed" not in whole and "sample_id" not in whole
    assert set(whole["push_index"]) == {"count", "mean", "std", "min", "max", "q01", "q10", "q50", "q90", "q99"}
    per_fold = json.loads((directory / "stats" / "leave-one-object-out.json").read_text())
    assert per_fold["columns"] == table.views
    fold = split.folds[2]
    X = split.arrays(table, fold, "object").X_train
    view = per_fold["folds"][fold.name]["object"]
    assert view["count"] == [len(fold.train)] * X.shape[1]
    for method, (offset_key, scale_key) in (("zscore", ("mean", "std")), ("range", ("min", "max"))):
        fitted = NormalisationStats.fit(X, method=method)
        offset, second = np.array(view[offset_key]), np.array(view[scale_key])
        scale = second if method == "zscore" else second - offset
        np.testing.assert_allclose(offset, fitted.offset)
        np.testing.assert_allclose(np.where(scale > 0, scale, 1.0), fitted.scale)


def test_an_identical_republish_is_a_no_op_whatever_the_path_or_commands(published: tuple[Path, Path],
                                                                         tmp_path: Path) -> None:
    table_path, directory = published
    root = directory.parent.parent
    before = {p: p.read_bytes() for p in directory.rglob("*") if p.is_file()}
    elsewhere = tmp_path / "copy" / "same.parquet"
    elsewhere.parent.mkdir()
    shutil.copyfile(table_path, elsewhere)
    again = datasets.publish(elsewhere, "ridge2009", "v1", root, splits_of(elsewhere),
                             {"commands": [*COMMANDS, "afford publish same.parquet"], "note": "other"})
    assert again == directory
    assert {p: p.read_bytes() for p in directory.rglob("*") if p.is_file()} == before
    assert datasets.versions("ridge2009", root) == ["v1"]


def test_a_published_version_never_changes(published: tuple[Path, Path], tmp_path: Path) -> None:
    table_path, directory = published
    root = directory.parent.parent
    before = (directory / "README.md").read_bytes()
    with pytest.raises(AffordError, match="already published with another table or other splits"):
        datasets.publish(table_path, "ridge2009", "v1", root, splits_of(table_path)[:1], {"commands": COMMANDS})
    other = tmp_path / "other.parquet"
    write_table(ridge_rows(24), other, RIDGE2009, provenance={})
    with pytest.raises(AffordError, match="already published with another table or other splits"):
        datasets.publish(other, "ridge2009", "v1", root, splits_of(other))
    assert (directory / "splits" / "kfold4x2.json").exists()
    assert (directory / "README.md").read_bytes() == before
    assert not list(directory.parent.glob(".*"))
    assert datasets.versions("ridge2009", root) == ["v1"]


def test_an_edited_manifest_is_refused_by_load_and_doctor(published: tuple[Path, Path]) -> None:
    _, directory = published
    root = directory.parent.parent
    path = directory / "splits" / "leave-one-object-out.json"
    manifest = json.loads(path.read_text())
    fold = manifest["folds"][0]
    moved, fold["test"] = fold["test"][:4], fold["test"][4:]  # test ids leak into training
    fold["train"] = sorted(fold["train"] + moved)
    path.write_text(json.dumps(manifest))
    with pytest.raises(ValidationFailed, match=r"splits/leave-one-object-out.json has sha256 .* the data card says"):
        datasets.load("ridge2009", "leave-one-object-out", root=root)
    with pytest.raises(ValidationFailed, match="edited"):
        datasets.verify_published(directory)
    failed = [c for c in pipeline.doctor(directory) if not c.ok]
    assert [c.name for c in failed] == ["data card sha256s"]


def test_an_unlisted_manifest_or_a_missing_card_is_refused(published: tuple[Path, Path]) -> None:
    _, directory = published
    shutil.copyfile(directory / "splits" / "kfold4x2.json", directory / "splits" / "extra.json")
    assert datasets.published_problems(directory) == ["split manifests not in the data card: splits/extra.json"]
    (directory / "splits" / "extra.json").unlink()
    (directory / "README.md").unlink()
    with pytest.raises(ValidationFailed, match="no data card"):
        datasets.load("ridge2009", "kfold4x2", root=directory.parent.parent)


def test_load_refuses_names_that_are_not_plain_file_names(published: tuple[Path, Path], tmp_path: Path) -> None:
    _, directory = published
    root = directory.parent.parent
    outside = tmp_path / "outside.json"
    shutil.copyfile(directory / "splits" / "kfold4x2.json", outside)
    with pytest.raises(InputError, match=r"split '\.\./\.\./\.\./outside' must match"):
        datasets.load("ridge2009", "../../../outside", root=root)
    with pytest.raises(InputError, match=r"version '\.\./ridge2009/v1' must match"):
        datasets.load("ridge2009", "kfold4x2", version="../ridge2009/v1", root=root)
    with pytest.raises(InputError, match="must match"):
        datasets.load("ridge2009", "kfold4x2", version="/abs", root=root)


def test_refresh_regenerates_the_card_and_migrates_the_old_layout(published: tuple[Path, Path]) -> None:
    _, directory = published
    identity = {p: p.read_bytes() for p in [directory / "features.parquet", *directory.glob("splits/*")]}
    card = (directory / "README.md").read_bytes()
    stats = (directory / "stats.json").read_bytes()
    datasets.refresh(directory)
    assert (directory / "README.md").read_bytes() == card and (directory / "stats.json").read_bytes() == stats
    # the older layout: a DATACARD.md listing the table and the manifests, and its commands
    rows = "".join(f"| `{p.relative_to(directory)}` | `{sha256_file(p)}` |\n" for p in identity)
    legacy = f"# ridge2009 v1\n\n## Files\n\n{rows}\n## Producing commands\n\n```sh\n{COMMANDS[0]}\n```\n"
    for name in ("README.md", "stats.json"):
        (directory / name).unlink()
    shutil.rmtree(directory / "data")
    shutil.rmtree(directory / "stats")
    (directory / "DATACARD.md").write_text(legacy)
    assert [c.ok for c in datasets.check_published(directory)] == [True, False]
    datasets.refresh(directory)
    assert not (directory / "DATACARD.md").exists()
    assert {p: p.read_bytes() for p in identity} == identity
    assert dataset_card.read_front_matter(directory / "README.md")["afford"]["commands"] == [COMMANDS[0]]
    assert all(c.ok for c in datasets.check_published(directory))


def test_refresh_refuses_a_version_whose_manifest_was_edited(published: tuple[Path, Path]) -> None:
    _, directory = published
    path = directory / "splits" / "kfold4x2.json"
    path.write_bytes(path.read_bytes().replace(b'"seed": 0', b'"seed": 1'))
    before = (directory / "README.md").read_bytes()
    with pytest.raises(ValidationFailed, match=r"kfold4x2\.json has sha256"):
        datasets.refresh(directory)
    assert (directory / "README.md").read_bytes() == before


def test_written_tables_and_data_parts_carry_unit_and_description_in_each_field(published: tuple[Path, Path]) -> None:
    table_path, _ = published
    schema = pq.read_schema(table_path)
    assert schema.field("object_area").metadata == {b"unit": "px²".encode(),
                                                    b"description": b"pixels of the intensity segmentation"}
    assert schema.field("effect_mean_velocity_x").metadata[b"unit"] == b"m/s"
    assert schema.field("sample_id").metadata[b"description"].startswith(b"unique id of the trial")
    assert read_table(table_path).units["object_area"] == "px²"
    _, directory = published
    part = pq.read_schema(directory / "data" / "leave-one-object-out" / "part-000.parquet")
    assert [part.field(name).metadata for name in part.names] == [schema.field(name).metadata for name in part.names]
    assert b"afford" not in (part.metadata or {})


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


def test_default_roots_read_the_packaged_datasets_and_publish_under_out(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("AFFORD_DATASETS", raising=False)
    assert datasets.default_root() == Path(afford_data.__file__).resolve().parent.parent / "datasets"
    assert Path("out/datasets") == datasets.PUBLISH_ROOT


def test_cli_publish_defaults_to_out_datasets_and_accepts_an_identical_republish(
        published: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    table_path, _ = published
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    args = ["publish", str(table_path), "--protocol", "ridge2009", "--version", "v2"]
    assert cli.main(args) == 0
    assert capsys.readouterr().out == "published out/datasets/ridge2009/v2\n"
    assert all(check.ok for check in pipeline.doctor(work / "out" / "datasets" / "ridge2009" / "v2"))
    assert cli.main([*args, "--command", "afford convert s0 --protocol ridge2009 --out t.parquet"]) == 0
    assert capsys.readouterr().out == "already published (same table and splits): out/datasets/ridge2009/v2\n"
    assert cli.main([*args, "--root", str(tmp_path / "elsewhere")]) == 0
    assert (tmp_path / "elsewhere" / "ridge2009" / "v2" / "README.md").is_file()


def test_versions_sort_by_number_so_the_last_is_the_latest(tmp_path: Path) -> None:
    for version in ("v10", "v2", "v1", "v2.1"):
        (tmp_path / "ridge2009" / version).mkdir(parents=True)
        (tmp_path / "ridge2009" / version / "features.parquet").write_bytes(b"")
    (tmp_path / "ridge2009" / "v3").mkdir()  # no table: not a published version
    assert datasets.versions("ridge2009", tmp_path) == ["v1", "v2", "v2.1", "v10"]
