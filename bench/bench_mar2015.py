"""mar2015 benchmarks, measured side by side in one run (also written to bench/results/mar2015.json).

* features: milliseconds per tool view for the 75 contour features of the oriented, cropped tool blob
  (``contour_features``) and for the whole per-view pipeline (``tool_view_features``: seeded segmentation,
  orientation normalisation, crop, features), against OpenCV's contour extraction alone
  (``cv2.findContours`` on the same cropped masks) — the ratio says what the 75 features cost on top of
  finding the contour; the Zhang–Suen skeleton and the wavelet encoder are timed on their own too.
  Views: a stick, a hook and a rake at 12 orientations each, 520 × 520 RGB, tool on a plain background.
* categories: seconds for the paper's category discovery (1000 rounds of k-means with 10 replicates
  for each K = 2 … 11, both Davies–Bouldin variants) on 567 affordance vectors (21 tool-poses × 27
  trials, the paper's simulated data size), with 1 and 2 threads; against a round of
  ``sklearn.cluster.KMeans(K, n_init=10)`` per K, timed for a few rounds and scaled to 1000. BLAS and
  OpenMP are held to one thread per worker; wall and CPU seconds are both reported (on a shared machine
  the CPU time is the steadier measure) with the load average around the measurement.

Times are medians of interleaved repeats (features) or single runs (categories, which take seconds).

Usage: ``python bench/bench_mar2015.py [--quick]`` (``--quick``: 100 rounds instead of 1000).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import sklearn
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_limits

from converters.contour_features import contour_features, tool_end_mask, tool_view_features, zhang_suen
from converters.contour_features.features import interior_image, largest_contour
from converters.contour_features.signatures import wavelet_encode
from learners.mar2015_categories import CategoryDiscovery

RESULTS = Path(__file__).resolve().parent / "results" / "mar2015.json"
SHAFT = np.array([[-6, 20], [6, 20], [6, -200], [-6, -200]])
HEADS = {
    "stick": [],
    "hook": [np.array([[-6, -200], [50, -200], [50, -186], [-6, -186]]),
             np.array([[36, -200], [50, -200], [50, -160], [36, -160]])],
    "rake": [np.array([[-45, -200], [45, -200], [45, -188], [-45, -188]])],
}
ANGLES = tuple(range(0, 360, 30))
REPEATS = 7
SKLEARN_ROUNDS = 5


def render(kind: str, angle_deg: float, size: int = 520) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An RGB view of ``kind`` turned by ``angle_deg`` about the hand, with tooltip and hand pixels."""
    a = np.radians(angle_deg)
    rotation = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    hand = np.array([size / 2, size / 2])
    image = np.empty((size, size, 3), np.uint8)
    image[:] = (205, 210, 215)
    for polygon in [SHAFT, *HEADS[kind]]:
        cv2.fillPoly(image, [np.round(polygon @ rotation.T + hand).astype(np.int32)], (40, 90, 150))
    cv2.circle(image, tuple(int(v) for v in hand), 22, (220, 170, 140), -1)
    return image, np.array([0.0, -200.0]) @ rotation.T + hand, hand


def effects(seed: int = 0) -> np.ndarray:
    """567 affordance vectors: 21 tool-poses × 27 trials around three prototype effects (left, centre,
    right approach), each tool-pose with its own strength, with tracking noise."""
    rng = np.random.default_rng(seed)
    offsets = np.arange(-5, 6)
    prototypes = [0.2 * np.exp(-((offsets - c) / 2.5) ** 2) for c in (-4, 0, 4)]
    rows = [np.clip(prototypes[i % 3] * rng.uniform(0.5, 1.2) + rng.normal(0, 0.03, (27, 11)), 0, None)
            for i in range(21)]
    return np.vstack(rows)


def _median_ms(function: Any, items: list[Any]) -> float:
    """Median over REPEATS passes of the mean time per item, in ms."""
    passes = []
    for _ in range(REPEATS):
        started = time.perf_counter()
        for item in items:
            function(item)
        passes.append((time.perf_counter() - started) / len(items))
    return 1e3 * float(np.median(passes))


def bench_features() -> dict[str, Any]:
    views = [render(kind, angle) for kind in HEADS for angle in ANGLES]
    masks = [tool_end_mask(np.any(image != (205, 210, 215), axis=2) & ~np.all(image == (220, 170, 140), axis=2),
                           tip, hand) for image, tip, hand in views]
    crops = [interior_image(largest_contour(mask))[0] for mask in masks]
    signals = [np.random.default_rng(i).uniform(20, 80, 1024) for i in range(len(views))]

    def find(mask: np.ndarray) -> Any:
        return cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)

    timings = {
        "findContours": lambda: _median_ms(find, masks),
        "contour_features": lambda: _median_ms(contour_features, masks),
        "tool_view_features": lambda: _median_ms(lambda v: tool_view_features(*v), views),
        "zhang_suen": lambda: _median_ms(zhang_suen, crops),
        "wavelet_encode": lambda: _median_ms(wavelet_encode, signals),
    }
    ms = {name: run() for name, run in timings.items()}
    return {
        "views": len(views), "image": "520x520 rgb8", "crop_px_mean": float(np.mean([m.size for m in masks])),
        "ms_per_view": ms,
        "ratio_features_to_findContours": ms["contour_features"] / ms["findContours"],
        "ratio_pipeline_to_findContours": ms["tool_view_features"] / ms["findContours"],
    }


def _timed(function: Any) -> tuple[dict[str, float], Any]:
    """Wall and CPU seconds of ``function()``, and its value."""
    wall, cpu = time.perf_counter(), time.process_time()
    value = function()
    return {"wall": time.perf_counter() - wall, "cpu": time.process_time() - cpu}, value


def bench_categories(n_rounds: int) -> dict[str, Any]:
    Y = effects()

    def ours(threads: int) -> CategoryDiscovery:
        return CategoryDiscovery(k_range=(2, 11), n_rounds=n_rounds, n_init=10, n_jobs=threads, random_state=0).fit(Y)

    def sklearn_rounds() -> None:
        for k in range(2, 12):
            for r in range(SKLEARN_ROUNDS):
                KMeans(k, n_init=10, random_state=r).fit(Y)

    load_before = os.getloadavg()
    with threadpool_limits(1):  # one BLAS/OpenMP thread each: the comparison is per core
        one, discovery = _timed(lambda: ours(1))
        two, _ = _timed(lambda: ours(2))
        reference, _ = _timed(sklearn_rounds)
    scaled = {key: value / SKLEARN_ROUNDS * n_rounds for key, value in reference.items()}
    return {
        "samples": list(Y.shape), "k_range": [2, 11], "n_rounds": n_rounds, "n_init": 10,
        "seconds": {"threads_1": one, "threads_2": two},
        "sklearn_kmeans_seconds_scaled": scaled, "sklearn_rounds_timed": SKLEARN_ROUNDS,
        "speedup_vs_sklearn_cpu": scaled["cpu"] / one["cpu"],
        "load_average_before_after": [load_before, os.getloadavg()],
        "k_best": discovery.n_clusters_,
        "winner_counts": {v: c.tolist() for v, c in discovery.winner_counts_.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 category-discovery rounds instead of 1000")
    args = parser.parse_args()
    features = bench_features()
    print(f"{'per tool view':<24} {'ms':>8}")
    for name, value in features["ms_per_view"].items():
        print(f"{name:<24} {value:8.3f}")
    print(f"contour_features / findContours = {features['ratio_features_to_findContours']:.1f}×, "
          f"whole view / findContours = {features['ratio_pipeline_to_findContours']:.1f}×")
    categories = bench_categories(100 if args.quick else 1000)
    seconds, scaled = categories["seconds"], categories["sklearn_kmeans_seconds_scaled"]
    print(f"category discovery, {categories['n_rounds']} rounds × K 2…11 × 10 replicates on 567 vectors "
          f"(wall / CPU s): 1 thread {seconds['threads_1']['wall']:.1f} / {seconds['threads_1']['cpu']:.1f}, "
          f"2 threads {seconds['threads_2']['wall']:.1f} / {seconds['threads_2']['cpu']:.1f}; "
          f"sklearn KMeans(n_init=10) per round, scaled: {scaled['wall']:.1f} / {scaled['cpu']:.1f} "
          f"({categories['speedup_vs_sklearn_cpu']:.2f}× the CPU time of ours); K_best = {categories['k_best']}")
    results = {
        "machine": {"python": platform.python_version(), "platform": platform.platform(), "cpus": os.cpu_count(),
                    "load_average": os.getloadavg(), "numpy": np.__version__, "opencv": cv2.__version__,
                    "scikit-learn": sklearn.__version__},
        "features": features, "categories": categories,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
