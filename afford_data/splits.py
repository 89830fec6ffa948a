"""Published splits: folds as lists of sample_ids, bound to the sha256 of the table they refer to.

A manifest is JSON (``afford-split/1``). Generators build splits from a FeatureTable (or a ``Samples``
of ids and columns) with scikit-learn's splitters (imported by the generators only: reading a manifest,
as ``afford info`` does, needs no scikit-learn) and seeded numpy generators; ``load_split`` refuses a
manifest whose table changed; ``NormalisationStats`` computes statistics from the training part only.
"""

from __future__ import annotations

import json
import math
import os
import re
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

from afford_data.errors import InputError, ValidationFailed
from afford_data.provenance import write_atomic
from afford_data.tables import FeatureTable, read_table

FORMAT = "afford-split/1"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._=+-]*")
_KEYS = ("format", "name", "protocol", "table_sha256", "generator", "params", "seed", "folds", "provenance")

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class Fold:
    """One train/test partition, as sorted tuples of sample_ids."""

    name: str
    train: tuple[str, ...]
    test: tuple[str, ...]


@dataclass(frozen=True)
class Split:
    """A named set of folds over one table (identified by its sha256), with how it was generated."""

    name: str
    protocol: str
    table_sha256: str
    generator: str
    params: dict[str, Any]
    seed: int | None
    folds: tuple[Fold, ...]
    provenance: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not _NAME.fullmatch(self.name):
            raise ValueError(f"split name {self.name!r} must match {_NAME.pattern} (it names a file)")

    def fold(self, key: int | str | Fold) -> Fold:
        """A fold by position, by name, or the fold itself."""
        if isinstance(key, Fold):
            return key
        if isinstance(key, int):
            return self.folds[key]
        for fold in self.folds:
            if fold.name == key:
                return fold
        raise KeyError(f"split {self.name} has no fold {key!r}")

    def arrays(
        self,
        table: FeatureTable,
        fold: int | str | Fold,
        view: str,
        *,
        label: str | None = None,
        normalise: Literal["range", "zscore"] | None = None,
    ) -> FoldArrays:
        """Feature view ``view`` (and column ``label``) of one fold's training and test rows.

        With ``normalise``, both parts are transformed with statistics fitted on the training part only.
        """
        fold = self.fold(fold)
        X_train, X_test = table.view(view, fold.train), table.view(view, fold.test)
        if normalise is not None:
            stats = NormalisationStats.fit(X_train, method=normalise)
            X_train, X_test = stats.transform(X_train), stats.transform(X_test)
        if label is None:
            return FoldArrays(X_train, X_test, None, None)
        return FoldArrays(X_train, X_test, table.column(label, fold.train), table.column(label, fold.test))

    def to_dict(self) -> dict[str, Any]:
        """The manifest as a JSON-ready dict, keys in manifest order."""
        return {
            "format": FORMAT,
            "name": self.name,
            "protocol": self.protocol,
            "table_sha256": self.table_sha256,
            "generator": self.generator,
            "params": self.params,
            "seed": self.seed,
            "folds": [{"name": f.name, "train": list(f.train), "test": list(f.test)} for f in self.folds],
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Split:
        """A Split from a manifest dict; ValueError (one line) when keys or fold entries are missing."""
        if data.get("format") != FORMAT:
            raise ValueError(f"format is {data.get('format')!r}, expected {FORMAT!r}")
        missing = [key for key in _KEYS if key not in data]
        if missing:
            raise ValueError(f"missing keys {', '.join(missing)}")
        try:
            folds = tuple(Fold(f["name"], tuple(f["train"]), tuple(f["test"])) for f in data["folds"])
        except (KeyError, TypeError) as error:
            raise ValueError(f"malformed fold entry ({type(error).__name__}: {error})") from None
        return cls(
            name=data["name"], protocol=data["protocol"], table_sha256=data["table_sha256"],
            generator=data["generator"], params=dict(data["params"]), seed=data["seed"], folds=folds,
            provenance=dict(data["provenance"]),
        )


class FoldArrays(NamedTuple):
    """One fold's arrays; ``y_*`` are None when no label column was asked for."""

    X_train: np.ndarray
    X_test: np.ndarray
    y_train: np.ndarray | None
    y_test: np.ndarray | None


@dataclass(frozen=True)
class Samples:
    """What a split generator needs from a table: sample_ids, the columns it groups or stratifies by,
    and the table's sha256 and protocol (empty when the ids do not come from a written table)."""

    sample_ids: np.ndarray
    columns: Mapping[str, np.ndarray]
    table_sha256: str = ""
    protocol: str = ""

    @classmethod
    def of(cls, table: FeatureTable | Samples) -> Samples:
        """``table`` as Samples (its session, trial_index, factor and label columns)."""
        if isinstance(table, Samples):
            return table
        names = ["session", "trial_index", *table.factors, *table.labels]
        return cls(table.sample_ids, {name: table.column(name) for name in names}, table.sha256, table.protocol)

    def column(self, name: str) -> np.ndarray:
        """Column ``name``; ValueError names the columns there are."""
        if name not in self.columns:
            raise ValueError(f"no column {name!r} to split by; columns: {', '.join(self.columns) or 'none'}")
        return np.asarray(self.columns[name])


@dataclass(frozen=True)
class NormalisationStats:
    """Per-column ``offset`` and ``scale`` fitted on training data: ``transform(X) = (X - offset) / scale``.

    ``range`` maps the training data to [0, 1]; ``zscore`` to mean 0, std 1 (population std). Constant
    (or all-NaN) columns get scale 1, so they map to 0 rather than dividing by zero. NaNs are ignored.
    """

    method: Literal["range", "zscore"]
    offset: np.ndarray
    scale: np.ndarray

    @classmethod
    def fit(cls, X_train: np.ndarray, method: Literal["range", "zscore"] = "range") -> NormalisationStats:
        """Statistics of ``X_train`` (n, d), which must be the training part only."""
        X = np.asarray(X_train, dtype=np.float64)
        if X.ndim != 2 or X.shape[0] == 0:
            raise ValueError(f"X_train must be a non-empty 2-D array, got shape {X.shape}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns; handled below
            if method == "range":
                offset, scale = np.nanmin(X, axis=0), np.nanmax(X, axis=0) - np.nanmin(X, axis=0)
            elif method == "zscore":
                offset, scale = np.nanmean(X, axis=0), np.nanstd(X, axis=0)
            else:
                raise ValueError(f"method must be 'range' or 'zscore', got {method!r}")
        offset = np.where(np.isfinite(offset), offset, 0.0)
        scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
        return cls(method, offset, scale)

    def transform(self, X: np.ndarray) -> np.ndarray:
        """``X`` normalised with the training statistics (test values may fall outside the range)."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.offset.shape[0]:
            raise ValueError(f"X must have shape (n, {self.offset.shape[0]}), got {X.shape}")
        return (X - self.offset) / self.scale


def leave_one_group_out(table: FeatureTable | Samples, group_column: str, *, name: str | None = None) -> Split:
    """One fold per value of ``group_column``: that group is the test set, every other row trains."""
    from sklearn.model_selection import LeaveOneGroupOut  # scikit-learn only where a split is generated

    samples = Samples.of(table)
    groups = samples.column(group_column)
    if len(np.unique(groups)) < 2:
        raise ValueError(f"leave-one-group-out needs at least 2 values of {group_column!r}")
    folds = [
        _fold(f"{group_column}={groups[test[0]]}", samples.sample_ids, train, test)
        for train, test in LeaveOneGroupOut().split(samples.sample_ids, groups=groups)
    ]
    return _split(samples, name or f"leave-one-{group_column}-out", "leave_one_group_out",
                  {"group_column": group_column}, None, folds)


def leave_one_group_out_subsampled(table: FeatureTable | Samples, group_column: str, train_size: int,
                                   n_repeats: int, seed: int, *, name: str | None = None) -> Split:
    """For each value of ``group_column`` and each of ``n_repeats`` seeded draws: that group is the test set and
    ``train_size`` rows drawn from the other groups train (all of them when they are fewer). Folds are named
    ``<group_column>=<value>-r<repeat>``."""
    if train_size < 1 or n_repeats < 1:
        raise ValueError(f"train_size and n_repeats must be positive, got {train_size} and {n_repeats}")
    samples = Samples.of(table)
    groups = samples.column(group_column)
    values = np.unique(groups)
    if len(values) < 2:
        raise ValueError(f"leave-one-group-out needs at least 2 values of {group_column!r}")
    folds = []
    for value, group_seed in zip(values, _child_seeds(seed, len(values)), strict=True):
        test, others = np.flatnonzero(groups == value), np.flatnonzero(groups != value)
        rng = np.random.default_rng(group_seed)
        folds += [_fold(f"{group_column}={value}-r{repeat:02d}", samples.sample_ids,
                        rng.permutation(others)[:train_size], test) for repeat in range(n_repeats)]
    params = {"group_column": group_column, "train_size": train_size, "n_repeats": n_repeats}
    return _split(samples, name or f"leave-one-{group_column}-out", "leave_one_group_out_subsampled", params, seed,
                  folds)


def repeated_kfold(
    table: FeatureTable | Samples,
    n_splits: int,
    n_repeats: int,
    seed: int,
    *,
    group_column: str | None = None,
    stratify_column: str | None = None,
    name: str | None = None,
) -> Split:
    """k-fold cross-validation repeated ``n_repeats`` times, each repeat a new seeded shuffle.

    ``group_column`` keeps each group within one fold; ``stratify_column`` balances its classes.
    Folds are named ``r<repeat>-k<fold>``.
    """
    from sklearn.model_selection import RepeatedKFold, RepeatedStratifiedKFold

    samples = Samples.of(table)
    ids = samples.sample_ids
    groups = samples.column(group_column) if group_column else None
    classes = samples.column(stratify_column) if stratify_column else None
    if groups is None:
        splitter = (RepeatedStratifiedKFold if classes is not None else RepeatedKFold)(
            n_splits=n_splits, n_repeats=n_repeats, random_state=seed)
        partitions = splitter.split(ids, classes)
    else:
        partitions = _grouped_repeats(ids, groups, classes, n_splits, n_repeats, seed)
    folds = [
        _fold(f"r{i // n_splits:02d}-k{i % n_splits:02d}", ids, train, test)
        for i, (train, test) in enumerate(partitions)
    ]
    params = {"n_splits": n_splits, "n_repeats": n_repeats, "group_column": group_column,
              "stratify_column": stratify_column}
    return _split(samples, name or f"kfold{n_splits}x{n_repeats}", "repeated_kfold", params, seed, folds)


def repeated_permutation_kfold(table: FeatureTable | Samples, n_splits: int, n_repeats: int, seed: int, *,
                               name: str | None = None) -> Split:
    """k-fold cross-validation as Ridge's ``KFoldCVEvaluator`` draws it: each repeat a new seeded random
    permutation cut into ``n_splits`` contiguous folds of ⌊n/k⌋ rows, the last fold taking the remainder
    (``repeated_kfold`` spreads the remainder over the first folds). Folds are named ``r<repeat>-k<fold>``."""
    samples = Samples.of(table)
    ids = samples.sample_ids
    size = len(ids) // n_splits
    if n_splits < 2 or size < 1:
        raise ValueError(f"{n_splits}-fold cross-validation needs n_splits ≥ 2 and at least {n_splits} rows")
    folds = []
    for repeat, repeat_seed in enumerate(_child_seeds(seed, n_repeats)):
        order = np.random.default_rng(repeat_seed).permutation(len(ids))
        for k in range(n_splits):
            test = order[k * size: (k + 1) * size if k < n_splits - 1 else len(ids)]
            folds.append(_fold(f"r{repeat:02d}-k{k:02d}", ids, np.setdiff1d(order, test), test))
    return _split(samples, name or f"kfold{n_splits}x{n_repeats}", "repeated_permutation_kfold",
                  {"n_splits": n_splits, "n_repeats": n_repeats}, seed, folds)


def random_train_sizes(
    table: FeatureTable | Samples,
    train_sizes: Sequence[int | float],
    n_repeats: int,
    seed: int,
    *,
    stratify_column: str | None = None,
    name: str | None = None,
) -> Split:
    """For each training-set size (a count, or a fraction in (0, 1)), ``n_repeats`` random draws;
    the rest of the rows is the test set. Folds are named ``n<size>-r<repeat>``."""
    from sklearn.model_selection import ShuffleSplit, StratifiedShuffleSplit

    samples = Samples.of(table)
    ids = samples.sample_ids
    classes = samples.column(stratify_column) if stratify_column else None
    seeds = _child_seeds(seed, len(train_sizes))
    folds = []
    for size, size_seed in zip(train_sizes, seeds, strict=True):
        n_train = _train_count(size, len(ids))
        splitter = (StratifiedShuffleSplit if classes is not None else ShuffleSplit)(
            n_splits=n_repeats, train_size=n_train, test_size=len(ids) - n_train, random_state=size_seed)
        folds += [
            _fold(f"n{n_train}-r{repeat:02d}", ids, train, test)
            for repeat, (train, test) in enumerate(splitter.split(ids, classes))
        ]
    params = {"train_sizes": list(train_sizes), "n_repeats": n_repeats, "stratify_column": stratify_column}
    return _split(samples, name or "train-sizes", "random_train_sizes", params, seed, folds)


def per_group_fraction(
    table: FeatureTable | Samples,
    group_column: str,
    fraction: float,
    seed: int,
    *,
    n_repeats: int = 1,
    name: str | None = None,
) -> Split:
    """Within every group of ``group_column``, ``round(fraction · size)`` random rows train, the rest test
    (e.g. 3/4 of each tool-pose's trials). Folds are named ``r<repeat>``."""
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction must be in (0, 1), got {fraction}")
    samples = Samples.of(table)
    ids = samples.sample_ids
    groups = samples.column(group_column)
    rng = np.random.default_rng(seed)
    members = [np.flatnonzero(groups == value) for value in np.unique(groups)]
    folds = []
    for repeat in range(n_repeats):
        train_parts = []
        for rows in members:
            n_train = math.floor(fraction * len(rows) + 0.5)
            train_parts.append(rng.permutation(rows)[:n_train])
        train = np.concatenate(train_parts)
        test = np.setdiff1d(np.arange(len(ids)), train)
        folds.append(_fold(f"r{repeat:02d}", ids, train, test))
    params = {"group_column": group_column, "fraction": fraction, "n_repeats": n_repeats}
    return _split(samples, name or f"{group_column}-fraction", "per_group_fraction", params, seed, folds)


def save_split(split: Split, path: PathLike) -> str:
    """Write ``split`` as deterministic JSON at ``path``, atomically; return the file's sha256."""
    return write_atomic(path, manifest_bytes(split))


def manifest_bytes(split: Split) -> bytes:
    """The manifest's exact bytes: one key per line in manifest order, one fold per line, nested objects
    sorted by key, UTF-8, final newline."""
    data = split.to_dict()
    data["params"] = _sorted(data["params"])
    data["provenance"] = _sorted(data["provenance"])
    folds = ",\n".join(f"  {_json(fold)}" for fold in data.pop("folds"))
    entries = [f" {_json(key)}: {_json(value)}" for key, value in data.items()]
    entries.insert(_KEYS.index("folds"), f' "folds": [\n{folds}\n ]' if folds else ' "folds": []')
    return ("{\n" + ",\n".join(entries) + "\n}\n").encode()


def read_split(path: PathLike) -> Split:
    """Parse the manifest at ``path`` without checking it against a table; InputError when unreadable."""
    path = Path(path)
    try:
        data = json.loads(path.read_bytes())
        return Split.from_dict(data)
    except OSError as error:
        raise InputError(f"{path}: cannot read ({error.strerror or error})") from None
    except (ValueError, TypeError, AttributeError) as error:
        raise InputError(f"{path}: not a split manifest ({' '.join(str(error).split())})") from None


def split_problems(split: Split, table: FeatureTable | None = None) -> list[str]:
    """What is wrong with ``split``: overlapping or empty folds, and, given ``table``, a changed table
    hash or sample_ids the table lacks. Empty when sound."""
    problems = fold_problems(split)
    if table is None:
        return problems
    if table.sha256 != split.table_sha256:
        problems.append(f"table sha256 mismatch: split expects {split.table_sha256}, table has {table.sha256}")
    missing = missing_sample_ids(split, table)
    if missing:
        problems.append(f"{len(missing)} sample_ids not in the table, first {missing[0]!r}")
    return problems


def fold_problems(split: Split) -> list[str]:
    """Folds that are empty on one side, repeat a sample_id, or share sample_ids between train and test."""
    problems = [] if split.folds else ["no folds"]
    for fold in split.folds:
        train, test = set(fold.train), set(fold.test)
        if not train or not test:
            problems.append(f"fold {fold.name}: empty {'test' if not test else 'train'} set")
        if len(train) != len(fold.train) or len(test) != len(fold.test):
            problems.append(f"fold {fold.name}: repeated sample_ids")
        if not train.isdisjoint(test):
            problems.append(f"fold {fold.name}: {len(train & test)} sample_ids in both train and test")
    return problems


def missing_sample_ids(split: Split, table: FeatureTable) -> list[str]:
    """The sample_ids ``split`` names that ``table`` lacks, sorted."""
    known = set(table.sample_ids)
    lacking = [f for f in split.folds if not (known.issuperset(f.train) and known.issuperset(f.test))]
    return sorted({sid for fold in lacking for sid in (*fold.train, *fold.test)} - known)


def load_split(path: PathLike, table: FeatureTable | PathLike) -> Split:
    """Read the manifest at ``path`` and check it against ``table`` (a FeatureTable or its path).

    Raises ValidationFailed (one line) when the table's sha256 differs from the manifest's or the manifest
    names sample_ids the table lacks.
    """
    split = read_split(path)
    table = table if isinstance(table, FeatureTable) else read_table(table)
    problems = split_problems(split, table)
    if problems:
        raise ValidationFailed(f"split {Path(path).name} refused: {'; '.join(problems)}")
    return split


def _split(samples: Samples, name: str, generator: str, params: dict[str, Any], seed: int | None,
           folds: list[Fold]) -> Split:
    """The generated split, refused (ValidationFailed) by the same fold checks as a loaded manifest."""
    split = Split(name=name, protocol=samples.protocol, table_sha256=samples.table_sha256,
                  generator=generator, params=params, seed=seed, folds=tuple(folds))
    problems = fold_problems(split)
    if problems:
        shown = "; ".join(problems[:3]) + (f"; … ({len(problems)} problems in all)" if len(problems) > 3 else "")
        raise ValidationFailed(f"generated split {name} refused: {shown}")
    return split


def _fold(name: str, ids: np.ndarray, train: np.ndarray, test: np.ndarray) -> Fold:
    return Fold(name, tuple(sorted(str(s) for s in ids[train])), tuple(sorted(str(s) for s in ids[test])))


def _grouped_repeats(ids: np.ndarray, groups: np.ndarray, classes: np.ndarray | None, n_splits: int,
                     n_repeats: int, seed: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    from sklearn.model_selection import GroupKFold, StratifiedGroupKFold

    for repeat_seed in _child_seeds(seed, n_repeats):
        if classes is None:
            splitter = GroupKFold(n_splits=n_splits, shuffle=True, random_state=repeat_seed)
        else:
            splitter = StratifiedGroupKFold(n_splits=n_splits, shuffle=True, random_state=repeat_seed)
        yield from splitter.split(ids, classes, groups)


def _child_seeds(seed: int, count: int) -> list[int]:
    """Independent 32-bit seeds derived from ``seed`` (numpy SeedSequence)."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(seed).spawn(count)]


def _train_count(size: int | float, n: int) -> int:
    count = math.floor(size * n + 0.5) if isinstance(size, float) else int(size)
    if not 0 < count < n:
        raise ValueError(f"train size {size} gives {count} training rows of {n}; need 1 to {n - 1}")
    return count


def _json(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, allow_nan=False)


def _sorted(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(key): _sorted(value[key]) for key in sorted(value, key=str)}
    if isinstance(value, list | tuple):
        return [_sorted(item) for item in value]
    return value
