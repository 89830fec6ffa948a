"""Multichannel χ² kernel assembly (learners.kernels) against a naive per-pair loop, on the paper's fold size.

One Hermans 2011 fold: 260 training and 115 test images, three L1-normalised histogram channels (texton 256,
colour 432, SIFT 512 bins, a quarter of the bins empty). Both compute the channel weights from the training
pairs and then the training Gram and the test × train kernel; the naive loop takes one pair and one channel at
a time (numpy within the pair), as the paper's equations read. Times are the best of several runs (one run of
the naive loop); the two results must agree to 1e-9. Prints the speed-up and writes
bench/results/kernels.json; exits 1 when the vectorised assembly is not at least 10× faster.

    .venv/bin/python bench/bench_kernels.py
"""

from __future__ import annotations

import json
import platform
import sys
import time
from itertools import pairwise
from pathlib import Path

import numpy as np
import sklearn

from learners.kernels import MultichannelChi2Kernel

RESULTS = Path(__file__).resolve().parent / "results" / "kernels.json"
TARGET_SPEEDUP = 10.0
CHANNELS = (256, 432, 512)
N_TRAIN, N_TEST = 260, 115
RUNS = {"vectorised": 5, "naive": 1}  # the naive loop takes ~100× longer


def histograms(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    parts = []
    for size in CHANNELS:
        H = rng.dirichlet(np.full(size, 0.5), size=n)
        H[rng.uniform(size=H.shape) < 0.25] = 0.0
        parts.append(H / H.sum(axis=1, keepdims=True))
    return np.hstack(parts)


def naive(train: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights from every distinct training pair, then both kernels, one pair and one channel at a time."""
    bounds = np.cumsum([0, *CHANNELS])

    def chi2(x: np.ndarray, y: np.ndarray) -> float:
        total, mask = x + y, (x + y) > 0
        return 0.5 * float(np.sum((x[mask] - y[mask]) ** 2 / total[mask]))

    channels = list(pairwise(bounds))
    weights = []
    for lo, hi in channels:
        pairs = [chi2(train[i, lo:hi], train[j, lo:hi]) for i in range(len(train)) for j in range(len(train))
                 if i != j]
        weights.append(1.0 / np.mean(pairs))

    def kernel(X: np.ndarray) -> np.ndarray:
        out = np.empty((len(X), len(train)))
        for i, x in enumerate(X):
            for j, t in enumerate(train):
                out[i, j] = np.exp(-sum(w * chi2(x[lo:hi], t[lo:hi]) for w, (lo, hi) in zip(weights, channels,
                                                                                           strict=True)))
        return out

    return kernel(train), kernel(test)


def vectorised(train: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    kernel = MultichannelChi2Kernel(CHANNELS)
    return kernel.fit_transform(train), kernel.transform(test)


def main() -> int:
    train, test = histograms(N_TRAIN, 0), histograms(N_TEST, 1)
    times: dict[str, list[float]] = {name: [] for name in RUNS}
    outputs = {}
    for name, run in (("vectorised", vectorised), ("naive", naive)):
        for _ in range(RUNS[name]):
            started = time.perf_counter()
            outputs[name] = run(train, test)
            times[name].append(time.perf_counter() - started)
    difference = max(float(np.abs(a - b).max()) for a, b in zip(outputs["vectorised"], outputs["naive"], strict=True))
    best = {name: min(values) for name, values in times.items()}
    speedup = best["naive"] / best["vectorised"]
    met = bool(speedup >= TARGET_SPEEDUP and difference < 1e-9)
    results = {
        "fold": {"n_train": N_TRAIN, "n_test": N_TEST, "channels": list(CHANNELS)},
        "seconds_best": best, "seconds_all": times, "speedup": speedup, "max_abs_difference": difference,
        "target": {"speedup": TARGET_SPEEDUP, "max_abs_difference": 1e-9}, "target_met": met,
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "numpy": np.__version__, "scikit-learn": sklearn.__version__},
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"χ² kernel, {N_TRAIN} train × {N_TEST} test, channels {CHANNELS}: vectorised {best['vectorised']:.3f} s, "
          f"naive per-pair {best['naive']:.2f} s, speed-up {speedup:.0f}×, max |Δ| {difference:.1e}")
    print(f"target ≥ {TARGET_SPEEDUP:g}× and agreement to 1e-9: {'met' if met else 'NOT met'}; wrote {RESULTS}")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
