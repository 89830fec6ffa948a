"""Per-column statistics of a published table, in the shape LeRobot's ``stats.json`` has.

``table_stats`` covers the whole table (every numeric column but the identity ones, with quantiles);
``training_stats`` covers each fold's training rows of a split, per feature view as vectors (a LeRobot
feature of shape ``(d,)``), with what ``splits.NormalisationStats`` fits: min and max (``range``), mean and
population std (``zscore``). NaNs are left out of every statistic, as the learners leave them out;
``count`` is the number of values used. A column's statistic in ``table_stats`` is a one-element list, as
LeRobot stores a feature of shape ``(1,)``.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pyarrow as pa

from afford_data.schemas import IDENTITY_COLUMNS
from afford_data.tables import FeatureTable

FORMAT = "afford-stats/1"
NOT_QUANTITIES = frozenset({*IDENTITY_COLUMNS, "seed"})
QUANTILES: dict[str, float] = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}


def column_stats(values: np.ndarray, *, quantiles: bool = True) -> dict[str, list[Any]]:
    """count, mean, std (population), min, max and, with ``quantiles``, q01 … q99 of ``values``;
    NaNs are left out; a column with no values has nulls."""
    values = np.asarray(values, dtype=np.float64)
    values = values[~np.isnan(values)]
    names = ["mean", "std", "min", "max", *(QUANTILES if quantiles else ())]
    if values.size == 0:
        return {"count": [0], **{name: [None] for name in names}}
    stats = {"count": [int(values.size)], "mean": [float(values.mean())], "std": [float(values.std())],
             "min": [float(values.min())], "max": [float(values.max())]}
    if quantiles:
        points = np.quantile(values, list(QUANTILES.values()))
        stats |= {name: [float(point)] for name, point in zip(QUANTILES, points, strict=True)}
    return stats


def numeric_columns(table: FeatureTable) -> list[str]:
    """The integer and floating-point columns that hold quantities, in table order: not the identity
    columns, nor ``seed`` (a random number naming the trial's draw)."""
    return [f.name for f in table.table.schema
            if f.name not in NOT_QUANTITIES and (pa.types.is_integer(f.type) or pa.types.is_floating(f.type))]


def table_stats(table: FeatureTable) -> dict[str, dict[str, list[Any]]]:
    """Column → statistics over every row of ``table``."""
    return {name: column_stats(table.column(name)) for name in numeric_columns(table)}


def training_stats(table: FeatureTable, folds: Any) -> dict[str, Any]:
    """Each feature view's columns, and per fold and view the statistics of the fold's training rows as
    vectors in column order (what ``NormalisationStats.fit`` on ``Split.arrays``' ``X_train`` computes).

    ``folds`` are ``splits.Fold`` objects (anything with ``name`` and ``train`` sample_ids).
    """
    per_fold = {}
    for fold in folds:
        per_fold[fold.name] = {}
        for view in table.views:
            X = table.view(view, fold.train)
            columns = [column_stats(X[:, j], quantiles=False) for j in range(X.shape[1])]
            per_fold[fold.name][view] = {key: [c[key][0] for c in columns] for key in ("count", "mean", "std", "min",
                                                                                         "max")}
    return {"columns": dict(table.views), "folds": per_fold}


def stats_bytes(stats: dict[str, Any]) -> bytes:
    """Deterministic JSON, one column's statistics per line (nested mappings indented), final newline."""
    return (_lines(stats, 0) + "\n").encode()


def _lines(mapping: dict[str, Any], depth: int) -> str:
    pad = " " * (depth + 1)
    entries = []
    for key, value in mapping.items():
        nested = isinstance(value, dict) and any(isinstance(v, dict) for v in value.values())
        text = _lines(value, depth + 1) if nested else json.dumps(value, ensure_ascii=False, allow_nan=False)
        entries.append(f"{pad}{json.dumps(key, ensure_ascii=False)}: {text}")
    return "{\n" + ",\n".join(entries) + "\n" + " " * depth + "}" if entries else "{}"
