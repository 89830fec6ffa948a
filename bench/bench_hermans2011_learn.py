"""The full hermans2011 experiment (``learners.hermans2011.learn``, every published fold) on 2 workers against 1.

A synthetic images table as the converter writes it (``HERMANS2011_IMAGES``): six categories, each its own outline
and surface texture on a noisy floor, JPEG-encoded, with its decoding's LAB histogram and labels. Each run starts
from an empty descriptor cache, so it extracts every picture's descriptors once and fits each fold's texton and SIFT
vocabularies on that fold's training images, as a run on a recording does. The two runs' ``results.json`` must
be the same bytes. Prints the speed-up beside the load average (the machine may be shared) and the cost per fold,
writes bench/results/hermans2011_learn.json; exits 1 when 2 workers are not at least 1.7× faster.

The multichannel χ² kernel assembly against a naive per-pair loop is ``bench/bench_kernels.py`` (the
hermans2011 fold: 260 × 115 images, channels 256 / 432 / 512).

    .venv/bin/python bench/bench_hermans2011_learn.py [--per-category 6] [--resolution 128x80]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import sklearn

import afford_data.provenance
from afford_data.schemas import HERMANS2011_IMAGES
from afford_data.tables import write_table
from converters.hermans2011 import decode_jpeg, encode_jpeg, lab_histogram
from learners import hermans2011

RESULTS = Path(__file__).resolve().parent / "results" / "hermans2011_learn.json"
TARGET_SPEEDUP = 1.7
KINDS = {  # outline, texture, shape, material, affordances that hold
    "ball": ("disc", "smooth", "spherical", "rubber", ("pushable", "rollable", "graspable", "liftable", "carryable")),
    "book": ("slab", "stripes", "2d_boxy", "paper", ("pushable", "graspable", "liftable", "carryable", "dragable")),
    "box": ("block", "grain", "3d_boxy", "wood", ("pushable", "dragable")),
    "container": ("tall", "smooth", "cylindrical", "ceramic", ("pushable", "graspable", "liftable", "carryable")),
    "shoe": ("oval", "checks", "3d_boxy", "cloth", ("pushable", "graspable", "dragable")),
    "towel": ("flat", "weave", "2d_boxy", "cloth", ("dragable", "traversable")),
}
COLOURS = {"blue": (40, 70, 200), "red": (200, 40, 40), "yellow": (230, 210, 40), "green": (40, 160, 60),
           "white": (240, 240, 240), "black": (20, 20, 20)}


def picture(category: str, colour: tuple[int, int, int], rng: np.random.Generator, height: int,
            width: int) -> np.ndarray:
    """One object of ``category`` on a noisy floor, jittered in place and size."""
    outline, texture = KINDS[category][:2]
    rows, cols = np.mgrid[0:height, 0:width].astype(np.float64)
    y, x = (rows / height - 0.5 - rng.uniform(-0.05, 0.05)), (cols / width - 0.5 - rng.uniform(-0.05, 0.05))
    s = rng.uniform(0.85, 1.15)
    half = {"disc": None, "oval": None, "slab": (0.2, 0.3), "block": (0.3, 0.25), "tall": (0.4, 0.12),
            "flat": (0.1, 0.4)}[outline]
    if half is None:
        squash = 1.0 if outline == "disc" else 0.45  # an oval lies wide
        mask = (y / 0.3) ** 2 + (x * squash / 0.3 / (height / width)) ** 2 < s * s
    else:
        mask = (np.abs(y) < half[0] * s) & (np.abs(x) < half[1] * s)
    shade = {"smooth": 1.1 - 0.5 * np.hypot(y, x) / 0.4, "stripes": 0.65 + 0.35 * (np.floor(rows / 2) % 2),
             "grain": 0.8 + 0.2 * np.sin(cols / 1.5 + 3 * np.sin(rows / 9)),
             "checks": 0.7 + 0.3 * ((np.floor(rows / 4) + np.floor(cols / 4)) % 2),
             "weave": 0.7 + 0.3 * ((np.floor(rows / 2) + np.floor(cols / 2)) % 2)}[texture]
    image = np.clip(rng.normal(110, 12, (height, width, 3)), 0, 255)
    body = np.asarray(colour, dtype=np.float64) * shade[..., None] + rng.normal(0, 6, (height, width, 3))
    image[mask] = np.clip(body[mask], 0, 255)
    return image.astype(np.uint8)


def images_table(per_category: int, height: int, width: int, seed: int = 0) -> pa.Table:
    """``per_category`` pictures of each category (3 instances each), the converter's columns."""
    rng = np.random.default_rng(seed)
    names = [*hermans2011.ATTRIBUTES, *hermans2011.AFFORDANCES]
    rows: list[dict] = []
    for category, (_, _, shape, material, holds) in KINDS.items():
        for i, views in enumerate(np.array_split(np.arange(per_category), 3)):
            colour = list(COLOURS)[rng.integers(len(COLOURS))]
            labels = dict.fromkeys(names, False) | {f"shape_{shape}": True, f"material_{material}": True,
                                                    f"colour_{colour}": True, **dict.fromkeys(holds, True)}
            labels |= {name: float(rng.uniform(2, 30)) for name in ("height_cm", "width_cm")}
            labels["weight_kg"] = float(rng.uniform(0.05, 1.5))
            for view in range(len(views)):
                pixels = picture(category, COLOURS[colour], rng, height, width)
                n = len(rows)
                rows.append({"sample_id": f"bench/{n:05d}", "protocol": "hermans2011", "session": "bench",
                             "trial_index": n, "category": category, "instance": f"{category}_{i:02d}",
                             "image": f"images/{category}_{i:02d}_v{view}.jpg", "view": view,
                             "image_jpeg": (jpeg := encode_jpeg(pixels)), **labels,
                             **dict(zip(HERMANS2011_IMAGES.view_columns("colour"), lab_histogram(decode_jpeg(jpeg)),
                                        strict=True))})
    return pa.Table.from_pylist(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-category", type=int, default=6, help="pictures per category (default 6: 36)")
    parser.add_argument("--resolution", default="128x80", help="WxH of the pictures (default 128x80)")
    args = parser.parse_args()
    width, height = (int(v) for v in args.resolution.split("x"))
    afford_data.provenance.git_revision = lambda directory: {"revision": "0" * 40, "dirty": False}
    hermans2011._figures = lambda directory, results: {}  # the figures are not what is timed
    seconds, outputs, load = {}, {}, {}
    with tempfile.TemporaryDirectory(prefix="bench-hermans2011-") as scratch:
        table = Path(scratch) / "features.parquet"
        write_table(images_table(args.per_category, height, width), table, HERMANS2011_IMAGES,
                    provenance={"generator": "bench/bench_hermans2011_learn.py"})
        for workers in (1, 2):
            out = Path(scratch) / f"workers-{workers}"
            load[workers] = os.getloadavg()[0]
            started = time.perf_counter()
            results = hermans2011.learn(out, table=table, workers=workers)
            seconds[workers] = time.perf_counter() - started
            outputs[workers] = (out / "results.json").read_bytes()
    n_folds = len(results["folds"]["learning_curve"]) + len(results["folds"]["novel_category"])
    speedup = seconds[1] / seconds[2]
    identical = outputs[1] == outputs[2]
    met = bool(speedup >= TARGET_SPEEDUP and identical)
    report = {
        "table": {"images": 6 * args.per_category, "resolution": [width, height], "folds": n_folds},
        "seconds": {str(w): s for w, s in seconds.items()}, "seconds_per_fold_1_worker": seconds[1] / n_folds,
        "speedup": speedup, "results_identical": identical,
        "load_average_1min_at_start": {str(w): v for w, v in load.items()}, "cpus": os.cpu_count(),
        "target": {"speedup": TARGET_SPEEDUP}, "target_met": met,
        "vocabulary": results["provenance"]["vocabulary"],
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "numpy": np.__version__, "scikit-learn": sklearn.__version__},
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=2) + "\n")
    print(f"hermans2011 learn, {6 * args.per_category} images {width}×{height}, {n_folds} folds: 1 worker "
          f"{seconds[1]:.1f} s ({seconds[1] / n_folds:.2f} s a fold, extraction included), 2 workers "
          f"{seconds[2]:.1f} s, speed-up {speedup:.2f}× (load average {load[1]:.1f} / {load[2]:.1f} on "
          f"{os.cpu_count()} CPUs); results.json {'identical' if identical else 'DIFFERENT'}")
    print(f"target ≥ {TARGET_SPEEDUP:g}× with identical results: {'met' if met else 'NOT met'}; wrote {RESULTS}")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
