"""Small feature tables for the core tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from afford_data.schemas import TableSchema
from afford_data.tables import FeatureTable, read_table, write_table

TOY = TableSchema(
    protocol="toy",
    factors={"object": pa.string(), "pose": pa.int32(), "seed": pa.uint64()},
    labels={"affordance": pa.string()},
    views={"object": ("size", "mass"), "effect": ("dx", "dy", "speed")},
    units={"object_size": "m", "object_mass": "kg", "effect_dx": "m", "effect_dy": "m", "effect_speed": "m/s"},
)
OBJECTS = ("ball", "box", "can", "cup", "pen")
PROVENANCE = {"converter": "toy", "sources": {"trial-00000.mcap": "0" * 64}}


def toy_rows(n: int = 40, seed: int = 0) -> list[dict]:
    """``n`` rows of the toy schema, in a shuffled order; object cycles through OBJECTS."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in rng.permutation(n):
        i = int(i)
        row = {
            "sample_id": f"toy/s0/{i:05d}", "protocol": "toy", "session": "s0", "trial_index": i,
            "object": OBJECTS[i % len(OBJECTS)], "pose": i % 3, "seed": 1000 + i,
            "affordance": "roll" if i % len(OBJECTS) < 2 else "slide",
        }
        for view in TOY.views:
            for column in TOY.view_columns(view):
                row[column] = float(rng.normal())
        rows.append(row)
    return rows


def toy_table(directory: Path, n: int = 40, seed: int = 0, name: str = "toy.parquet") -> FeatureTable:
    """Write and read back a toy table in ``directory``."""
    path = directory / name
    write_table(toy_rows(n, seed), path, TOY, provenance=PROVENANCE)
    return read_table(path)
