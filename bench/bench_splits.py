"""Loading a published split into numpy (read_table + load_split + Split.arrays) against reading the same
Parquet file with pyarrow alone (read + the view's columns as one float64 array).

Two synthetic ridge2009-shaped datasets, measured side by side in one run: paper-sized (160 pushes,
leave-one-object-out, 8 folds) and large (4000 rows, 10-fold × 10 repeats). Prints the ratios and writes
``bench/results/splits.json``. Run: ``python bench/bench_splits.py``.
"""

from __future__ import annotations

import json
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from afford_data import datasets
from afford_data.schemas import RIDGE2009
from afford_data.splits import Split, leave_one_group_out, load_split, repeated_kfold
from afford_data.tables import read_table, write_table

RESULTS = Path(__file__).resolve().parent / "results" / "splits.json"
OBJECTS = ("ball", "cylinder", "toy_car", "bottle", "box", "book", "sponge", "mug")
REPEATS = 15


def synthetic_rows(n: int, seed: int = 0) -> list[dict]:
    rng = np.random.default_rng(seed)
    columns = [c for view in RIDGE2009.views for c in RIDGE2009.view_columns(view)]
    values = rng.normal(size=(n, len(columns)))
    return [
        {"sample_id": f"ridge2009/s0/{i:05d}", "protocol": "ridge2009", "session": "s0", "trial_index": i,
         "object": OBJECTS[i % len(OBJECTS)], "push_index": i // len(OBJECTS), "seed": i,
         "affordance": "roll" if i % len(OBJECTS) < 4 else "slide",
         **dict(zip(columns, map(float, values[i]), strict=True))}
        for i in range(n)
    ]


def median_seconds(fn: Callable[[], object]) -> float:
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def measure(root: Path, label: str, n: int, make_split: Callable) -> dict:
    source = root / f"{label}.parquet"
    write_table(synthetic_rows(n), source, RIDGE2009, provenance={"bench": "bench_splits"})
    split: Split = make_split(read_table(source))
    directory = datasets.publish(source, "ridge2009", label, root / "datasets", [split])
    table_path, split_path = directory / "features.parquet", directory / "splits" / f"{split.name}.json"
    columns = RIDGE2009.view_columns("object")

    def afford_one_fold() -> None:
        table = read_table(table_path)
        load_split(split_path, table).arrays(table, 0, "object", label="affordance")

    def afford_every_fold() -> None:
        table = read_table(table_path)
        loaded = load_split(split_path, table)
        for fold in loaded.folds:
            loaded.arrays(table, fold, "object", label="affordance")

    def pyarrow_alone() -> None:
        table = pq.read_table(table_path, columns=[*columns, "affordance"])
        np.column_stack([table.column(c).to_numpy() for c in columns])
        table.column("affordance").to_numpy()

    baseline = median_seconds(pyarrow_alone)
    one = median_seconds(afford_one_fold)
    every = median_seconds(afford_every_fold)
    return {
        "rows": n, "folds": len(split.folds), "split": split.name,
        "manifest_bytes": split_path.stat().st_size, "table_bytes": table_path.stat().st_size,
        "pyarrow_alone_s": baseline, "load_split_one_fold_s": one, "load_split_every_fold_s": every,
        "ratio_one_fold": one / baseline, "ratio_every_fold": every / baseline,
    }


def main() -> None:
    with tempfile.TemporaryDirectory() as directory:
        root = Path(directory)
        cases = {
            "paper-sized": measure(root, "paper", 160, lambda t: leave_one_group_out(t, "object")),
            "large": measure(root, "large", 4000, lambda t: repeated_kfold(t, 10, 10, seed=0)),
        }
    result = {
        "benchmark": "load a published split into numpy vs pyarrow read of the same Parquet file",
        "repeats": REPEATS, "statistic": "median wall time",
        "python": platform.python_version(), "pyarrow": pa.__version__, "numpy": np.__version__,
        "cases": cases,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    for name, case in cases.items():
        print(f"{name}: {case['rows']} rows, {case['folds']} folds ({case['manifest_bytes'] / 1e6:.2f} MB manifest): "
              f"pyarrow alone {case['pyarrow_alone_s'] * 1e3:.2f} ms; read_table + load_split + arrays "
              f"{case['load_split_one_fold_s'] * 1e3:.2f} ms for one fold (×{case['ratio_one_fold']:.1f}), "
              f"{case['load_split_every_fold_s'] * 1e3:.2f} ms for every fold (×{case['ratio_every_fold']:.1f})")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
