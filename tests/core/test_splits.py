"""Split generators, manifests, refusal of changed tables, and training-only normalisation."""

from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from afford_data.errors import InputError, ValidationFailed
from afford_data.provenance import sha256_file
from afford_data.splits import (
    Fold,
    NormalisationStats,
    Samples,
    Split,
    leave_one_group_out,
    load_split,
    manifest_bytes,
    per_group_fraction,
    random_train_sizes,
    read_split,
    repeated_kfold,
    save_split,
)
from afford_data.tables import FeatureTable, write_table

from .helpers import OBJECTS, PROVENANCE, TOY, toy_rows, toy_table


@pytest.fixture
def table(tmp_path: Path) -> FeatureTable:
    return toy_table(tmp_path)


def assert_partitions(split: Split, table: FeatureTable) -> None:
    """Every fold: train and test disjoint, both non-empty, together exactly the table's rows."""
    everything = set(table.sample_ids)
    for fold in split.folds:
        assert fold.train and fold.test
        assert not set(fold.train) & set(fold.test)
        assert set(fold.train) | set(fold.test) == everything
        assert len(set(fold.train)) == len(fold.train) and len(set(fold.test)) == len(fold.test)
        assert list(fold.train) == sorted(fold.train) and list(fold.test) == sorted(fold.test)
    assert split.table_sha256 == table.sha256 and split.protocol == "toy"


def group_of(table: FeatureTable, column: str) -> dict[str, str]:
    return dict(zip(table.sample_ids, table.column(column), strict=True))


def test_leave_one_group_out_tests_exactly_one_group_per_fold(table: FeatureTable) -> None:
    split = leave_one_group_out(table, "object")
    assert_partitions(split, table)
    groups = group_of(table, "object")
    assert [f.name for f in split.folds] == [f"object={o}" for o in sorted(OBJECTS)]
    tested = []
    for fold in split.folds:
        (held_out,) = {groups[s] for s in fold.test}
        assert held_out not in {groups[s] for s in fold.train}
        assert len(fold.test) == sum(1 for g in groups.values() if g == held_out)
        tested.append(held_out)
    assert sorted(tested) == sorted(OBJECTS)
    assert split.name == "leave-one-object-out" and split.seed is None


def test_repeated_kfold_each_repeat_tests_every_row_once(table: FeatureTable) -> None:
    split = repeated_kfold(table, n_splits=4, n_repeats=3, seed=7)
    assert_partitions(split, table)
    assert len(split.folds) == 12 and split.folds[5].name == "r01-k01"
    repeats = [split.folds[i:i + 4] for i in range(0, 12, 4)]
    for folds in repeats:
        tested = [s for fold in folds for s in fold.test]
        assert sorted(tested) == sorted(table.sample_ids)
    assert repeats[0][0].test != repeats[1][0].test
    assert repeated_kfold(table, 4, 3, seed=7) == split
    assert repeated_kfold(table, 4, 3, seed=8) != split


def test_repeated_kfold_respects_groups_and_stratifies(table: FeatureTable) -> None:
    groups = group_of(table, "pose")
    grouped = repeated_kfold(table, 3, 2, seed=1, group_column="pose")
    assert_partitions(grouped, table)
    for fold in grouped.folds:
        assert not {groups[s] for s in fold.train} & {groups[s] for s in fold.test}
    labels = group_of(table, "affordance")
    stratified = repeated_kfold(table, 4, 2, seed=1, stratify_column="affordance")
    assert_partitions(stratified, table)
    for fold in stratified.folds:
        assert Counter(labels[s] for s in fold.test) == {"roll": 4, "slide": 6}
    both = repeated_kfold(table, 2, 2, seed=1, group_column="object", stratify_column="affordance")
    objects = group_of(table, "object")
    for fold in both.folds:
        assert not {objects[s] for s in fold.train} & {objects[s] for s in fold.test}


def test_random_train_sizes_draws_counts_and_fractions(table: FeatureTable) -> None:
    split = random_train_sizes(table, [5, 0.5], n_repeats=3, seed=3)
    assert_partitions(split, table)
    assert [len(f.train) for f in split.folds] == [5, 5, 5, 20, 20, 20]
    assert [f.name for f in split.folds[:2]] == ["n5-r00", "n5-r01"]
    assert len({f.train for f in split.folds}) == 6
    labels = group_of(table, "affordance")
    stratified = random_train_sizes(table, [10], n_repeats=2, seed=3, stratify_column="affordance")
    for fold in stratified.folds:
        assert Counter(labels[s] for s in fold.train) == {"roll": 4, "slide": 6}
    with pytest.raises(ValueError, match="train size 40 gives 40 training rows of 40"):
        random_train_sizes(table, [40], 1, seed=0)


def test_per_group_fraction_takes_the_fraction_of_each_group(table: FeatureTable) -> None:
    split = per_group_fraction(table, "object", 0.75, seed=2, n_repeats=2)
    assert_partitions(split, table)
    objects = group_of(table, "object")
    for fold in split.folds:
        assert Counter(objects[s] for s in fold.train) == dict.fromkeys(OBJECTS, 6)
        assert Counter(objects[s] for s in fold.test) == dict.fromkeys(OBJECTS, 2)
    assert split.folds[0] != split.folds[1]
    with pytest.raises(ValueError, match=r"fraction must be in \(0, 1\)"):
        per_group_fraction(table, "object", 1.0, seed=0)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(4, 60), n_groups=st.integers(2, 6), seed=st.integers(0, 2**32 - 1))
def test_generators_partition_arbitrary_samples(n: int, n_groups: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    ids = np.array([f"id{i}" for i in rng.permutation(n)], dtype=object)
    groups = np.arange(n) % n_groups
    samples = Samples(ids, {"g": groups}, table_sha256="a" * 64, protocol="toy")
    every = set(ids)
    group = dict(zip(ids, groups, strict=True))
    splits = [
        leave_one_group_out(samples, "g"),
        repeated_kfold(samples, 2, 2, seed),
        repeated_kfold(samples, 2, 1, seed, group_column="g"),
        random_train_sizes(samples, [1, 0.5], 2, seed),
    ]
    if n > n_groups:
        splits.append(per_group_fraction(samples, "g", 0.5, seed))
    else:  # every group has one row, which trains: the generated split's checks refuse the empty test set
        with pytest.raises(ValidationFailed, match="generated split g-fraction refused: fold r00: empty test set"):
            per_group_fraction(samples, "g", 0.5, seed)
    for split in splits:
        for fold in split.folds:
            assert set(fold.train).isdisjoint(fold.test)
            assert set(fold.train) | set(fold.test) == every
    for fold in splits[0].folds:
        assert len({group[s] for s in fold.test}) == 1
    for fold in splits[2].folds:
        assert {group[s] for s in fold.train}.isdisjoint(group[s] for s in fold.test)


ident = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=10)
json_scalars = st.none() | st.booleans() | st.integers(-(2**53), 2**53) | st.floats(allow_nan=False,
                                                                                    allow_infinity=False) | ident
json_values = st.recursive(json_scalars, lambda inner: st.lists(inner, max_size=3)
                           | st.dictionaries(ident, inner, max_size=3), max_leaves=8)
folds = st.builds(lambda name, train, test: Fold(name, tuple(sorted(train)), tuple(sorted(test - train))),
                  ident, st.frozensets(ident, max_size=8), st.frozensets(ident, max_size=8))
splits = st.builds(
    Split, name=st.from_regex(r"[a-z0-9][a-z0-9._-]{0,15}", fullmatch=True), protocol=ident,
    table_sha256=st.from_regex(r"[0-9a-f]{64}", fullmatch=True), generator=ident,
    params=st.dictionaries(ident, json_values, max_size=4), seed=st.none() | st.integers(0, 2**63),
    folds=st.lists(folds, max_size=4).map(tuple), provenance=st.dictionaries(ident, json_values, max_size=4),
)


@settings(max_examples=60, deadline=None)
@given(split=splits)
def test_manifest_round_trip_and_bytes_are_deterministic(split: Split) -> None:
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "s.json"
        digest = save_split(split, path)
        assert digest == sha256_file(path)
        loaded = read_split(path)
        assert loaded == split
        assert manifest_bytes(loaded) == path.read_bytes()


def test_manifest_layout(table: FeatureTable, tmp_path: Path) -> None:
    split = leave_one_group_out(table, "object")
    path = tmp_path / "splits" / f"{split.name}.json"
    save_split(split, path)
    first = path.read_bytes()
    save_split(leave_one_group_out(table, "object"), path)
    assert path.read_bytes() == first
    data = __import__("json").loads(first)
    assert list(data) == ["format", "name", "protocol", "table_sha256", "generator", "params", "seed",
                          "folds", "provenance"]
    assert data["format"] == "afford-split/1" and data["table_sha256"] == table.sha256
    assert set(data["folds"][0]) == {"name", "train", "test"}
    assert load_split(path, table) == split
    assert load_split(path, table.path) == split


def test_split_on_a_changed_table_is_refused(table: FeatureTable, tmp_path: Path) -> None:
    split = repeated_kfold(table, 4, 1, seed=0)
    save_split(split, tmp_path / "s.json")
    rows = toy_rows(40)
    rows[0]["effect_dx"] += 1e-9
    changed = tmp_path / "changed.parquet"
    write_table(rows, changed, TOY, provenance=PROVENANCE)
    with pytest.raises(ValidationFailed) as caught:
        load_split(tmp_path / "s.json", changed)
    message = str(caught.value)
    assert "\n" not in message
    assert f"split expects {table.sha256}, table has {sha256_file(changed)}" in message


def test_split_naming_missing_sample_ids_is_refused(tmp_path: Path) -> None:
    big = toy_table(tmp_path, n=40, name="big.parquet")
    small = toy_table(tmp_path, n=30, name="small.parquet")
    split = repeated_kfold(big, 4, 1, seed=0)
    save_split(Split(**{**split.__dict__, "table_sha256": small.sha256}), tmp_path / "s.json")
    with pytest.raises(ValidationFailed, match="10 sample_ids not in the table, first 'toy/s0/00030'"):
        load_split(tmp_path / "s.json", small)


def test_unreadable_manifests_are_input_errors(tmp_path: Path, table: FeatureTable) -> None:
    path = tmp_path / "s.json"
    path.write_text("{not json")
    with pytest.raises(InputError, match="not a split manifest"):
        load_split(path, table)
    path.write_text('{"format": "afford-split/0"}')
    with pytest.raises(InputError, match="format is 'afford-split/0'"):
        read_split(path)
    with pytest.raises(InputError, match="cannot read"):
        read_split(tmp_path / "missing.json")


def test_arrays_follow_the_fold(table: FeatureTable) -> None:
    split = leave_one_group_out(table, "object")
    X_train, X_test, y_train, y_test = split.arrays(table, "object=ball", "effect", label="affordance")
    assert X_train.shape == (32, 3) and X_test.shape == (8, 3)
    assert set(y_test) == {"roll"} and len(y_train) == 32
    np.testing.assert_array_equal(X_test, table.view("effect", split.fold(0).test))
    assert split.arrays(table, 0, "object").y_train is None


def test_normalisation_uses_training_data_only(table: FeatureTable) -> None:
    split = leave_one_group_out(table, "object")
    fold = split.fold("object=ball")
    X_train_raw = table.view("effect", fold.train)
    X_test_raw = table.view("effect", fold.test)
    X_test_raw[0] = X_train_raw.max(axis=0) + 10.0  # the test part reaches far outside the training range
    stats = NormalisationStats.fit(X_train_raw, method="range")
    X_train = stats.transform(X_train_raw)
    X_test = stats.transform(X_test_raw)
    np.testing.assert_allclose(X_train.min(axis=0), 0.0)
    np.testing.assert_allclose(X_train.max(axis=0), 1.0)
    assert (X_test[0] > 1.0).all()
    normalised = split.arrays(table, fold, "effect", normalise="range")
    np.testing.assert_allclose(normalised.X_train.max(axis=0), 1.0)
    np.testing.assert_allclose(normalised.X_test, NormalisationStats.fit(
        table.view("effect", fold.train)).transform(table.view("effect", fold.test)))

    zscore = NormalisationStats.fit(X_train_raw, method="zscore")
    np.testing.assert_allclose(zscore.transform(X_train_raw).mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(zscore.transform(X_train_raw).std(axis=0), 1.0)
    assert np.abs(zscore.transform(X_test_raw)[0]).max() > 3.0


def test_constant_and_nan_columns_do_not_divide_by_zero() -> None:
    X = np.array([[1.0, 5.0, np.nan], [3.0, 5.0, np.nan], [np.nan, 5.0, np.nan]])
    for method in ("range", "zscore"):
        stats = NormalisationStats.fit(X, method=method)
        out = stats.transform(np.array([[2.0, 5.0, 1.0], [2.0, 7.0, 2.0]]))
        assert np.isfinite(out).all()
        np.testing.assert_array_equal(out[0, 1], 0.0)
    np.testing.assert_allclose(NormalisationStats.fit(X).transform(X[:2])[:, 0], [0.0, 1.0])
    with pytest.raises(ValueError, match="method must be"):
        NormalisationStats.fit(X, method="minmax")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"X must have shape \(n, 3\)"):
        NormalisationStats.fit(X).transform(X[:, :2])


def test_generators_name_bad_columns(table: FeatureTable) -> None:
    with pytest.raises(ValueError, match="at least 2 values of 'session'"):
        leave_one_group_out(table, "session")
    with pytest.raises(ValueError, match="no column 'colour' to split by; columns: session, trial_index, object"):
        repeated_kfold(table, 2, 1, seed=0, stratify_column="colour")


def test_a_generated_split_of_a_table_with_a_repeated_sample_id_is_refused() -> None:
    """The generators run the fold checks a loaded manifest gets: a repeated id never trains and tests."""
    ids = np.array(["a", "b", "c", "d", "a"], dtype=object)
    samples = Samples(ids, {"g": np.array([0, 1, 0, 1, 1])}, table_sha256="a" * 64, protocol="toy")
    with pytest.raises(ValidationFailed, match="generated split leave-one-g-out refused: fold g=0: 1 sample_ids "
                                               "in both train and test"):
        leave_one_group_out(samples, "g")
